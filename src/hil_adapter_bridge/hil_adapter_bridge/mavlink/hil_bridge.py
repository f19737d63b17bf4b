"""The MAVLink HIL output of the bridge: faulted samples in, HIL_SENSOR / HIL_GPS out, controls back.

One :class:`MavlinkHil` per PX4 instance. Sensors map onto HIL_SENSOR ids as PX4's simulator_mavlink
reads them: id ``i`` carries IMU ``imus[i]`` (up to 3), magnetometer ``mags[i]`` (up to 2) and
barometer ``baros[i]`` (up to 2); GNSS ``gnss[i]`` goes out as HIL_GPS id ``i`` (up to 3). Chunks of
the first IMU drive the steps: the chunk that reaches the next point of the sim-time grid
``k / rate_hz`` (every chunk with ``rate_hz`` 0) is one step: one HIL_SENSOR per id, id 0 first (id 0 advances PX4's lockstep
clock), all stamped with the grid point (with ``rate_hz`` 0: the chunk's newest sample time). A step at sim time 0 is not sent (PX4's
clock cannot start at 0): the first HIL_SENSOR has the first step time after 0. The chip content of
the whole step interval (e.g. 1 kHz physics, 8 kHz FIFO content) is averaged into the one sample PX4
gets per step (PX4 SITL treats each HIL_SENSOR as one integrated 250 Hz IMU sample).

With ``use_chips`` (default) the samples go into the chip emulators and come back through PX4's
driver loops (``px4_drivers``), so communication faults and quantisation act as on the board and
``fields_updated`` carries a group only when PX4's driver produced a sample for it in that step;
without, the values pass straight (mean of the chunks, latest mag/baro since the last step). GNSS
solutions become HIL_GPS at once (through the NAV-PVT bytes with ``use_chips``); an epoch without a
fix (NaN lat/lon) goes out as a receiver without fix reports it (``ubx.receiver_report``): fix_type
1 (no fix), the last fix's position (0 before the first), eph/epv 65535.

From PX4: HIL_ACTUATOR_CONTROLS are returned by ``poll``/``handle``; every COMMAND_LONG gets a
COMMAND_ACK (ACCEPTED for SET_MESSAGE_INTERVAL of HIL_STATE_QUATERNION, DENIED for one with unusable
parameters, UNSUPPORTED for any other command). MAV_CMD_INJECT_FAILURE (420, PX4's ``failure``
command, QGC, MAVSDK) is planned with ``hil_faults.models.px4_failure`` on the served instances and
handed to ``inject_failure(plan, done)`` (the bridge node: the fault injector's services); its ACK is
sent when ``done(result, reason)`` is called, from any thread, with a STATUSTEXT carrying the reason
of a refusal (as PX4 does); without ``inject_failure`` it is UNSUPPORTED. Ground truth (HIL_STATE_QUATERNION) is sent on the
sim-time grid of the interval PX4 asked for (``k * interval``, at the first truth at or after each
grid point), independent of the physics step. The server object does the sockets; this class holds
no clock (time comes with the samples).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_adapter_bridge.buses import I2cBus, SpiBus
from hil_adapter_bridge.chips import Icm20689, Ist8310, Ms5611
from hil_adapter_bridge.chips.ubx import GnssSolution, ReceiverReport
from hil_adapter_bridge.errors import BridgeError
from hil_adapter_bridge.link.commfaults import CommFaults, split_target
from hil_adapter_bridge.link.samples import BaroSample, ImuChunk, MagSample
from hil_adapter_bridge.mavlink.px4 import (
    FIELDS_ACCEL,
    FIELDS_BARO,
    FIELDS_GYRO,
    FIELDS_MAG,
    GAUSS_PER_T,
    HPA_PER_PA,
    HilActuatorControls,
    HilGps,
    HilSensor,
    hil_gps_from_fix,
    pressure_altitude_m,
)
from hil_adapter_bridge.mavlink.px4_drivers import (
    Px4Icm20689Driver,
    Px4Ist8310Driver,
    Px4Ms5611Driver,
    Px4UbxGps,
)
from hil_adapter_bridge.mavlink.server import HilServer
from hil_faults.models import px4_failure

__all__ = ["MAX_BAROS", "MAX_GPS", "MAX_IMUS", "MAX_MAGS", "MavlinkHil", "MavlinkStats"]

MAX_IMUS, MAX_MAGS, MAX_BAROS, MAX_GPS = 3, 2, 2, 3  # PX4 simulator_mavlink's instance counts
MSG_ID_HIL_STATE_QUATERNION = 115
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_UNSUPPORTED = 0, 2, 3


def _instance(target: str) -> int:
    return split_target(target)[1]


def _names(value: str | Sequence[str] | None, what: str, limit: int) -> list[str]:
    names = [] if value is None else [value] if isinstance(value, str) else [str(v) for v in value]
    if len(names) > limit:
        raise BridgeError(f"mavlink {what}: {len(names)} instances {names} not allowed "
                          f"(allowed: at most {limit}, PX4 simulator_mavlink's count)")
    if len(set(names)) != len(names):
        raise BridgeError(f"mavlink {what}: {names} names an instance twice")
    return names


@dataclass
class MavlinkStats:
    steps: int = 0
    sensors_sent: int = 0
    gps_sent: int = 0
    gps_dropped: int = 0
    controls: int = 0
    late_samples: int = 0
    skipped_steps: int = 0
    bad_messages: int = 0
    commands: int = 0
    commands_unsupported: int = 0
    failures_injected: int = 0
    failures_refused: int = 0
    truth_sent: int = 0


@dataclass
class _SensorId:
    """What one HIL_SENSOR id carries: an IMU, a magnetometer and a barometer (any may be absent)."""

    sid: int
    imu: str | None
    mag: str | None
    baro: str | None
    icm: Px4Icm20689Driver | None = None
    ist: Px4Ist8310Driver | None = None
    ms: Px4Ms5611Driver | None = None
    chips: dict[str, Any] = field(default_factory=dict)
    gyro_acc: list[NDArray[np.float64]] = field(default_factory=list)
    accel_acc: list[NDArray[np.float64]] = field(default_factory=list)
    pending_mag: list[MagSample] = field(default_factory=list)
    pending_baro: list[BaroSample] = field(default_factory=list)
    accel_last: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    gyro_last: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    mag_last: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    p_last_pa: float = 101325.0
    t_last_degc: float = 20.0


class MavlinkHil:
    """HIL_SENSOR / HIL_GPS producer and HIL_ACTUATOR_CONTROLS consumer for one PX4 (see module doc)."""

    def __init__(self, server: HilServer | None, faults: CommFaults, *, imu: str | Sequence[str] = "imu0",
                 mag: str | Sequence[str] | None = "mag0", baro: str | Sequence[str] | None = "baro0",
                 gnss: str | Sequence[str] | None = "gnss0", use_chips: bool = True, rate_hz: float = 0.0,
                 utc_start: datetime | None = None, n_channels: int = 16, motors: Sequence[str] | None = None,
                 inject_failure: Callable[[px4_failure.Plan, Callable[[int, str], None]], None] | None = None
                 ) -> None:
        if rate_hz < 0.0 or not np.isfinite(rate_hz):
            raise BridgeError(f"mavlink rate_hz = {rate_hz} not allowed (allowed: 0 = every IMU chunk, or > 0 Hz)")
        imus = _names(imu, "imus", MAX_IMUS)
        if not imus:
            raise BridgeError("mavlink imus: at least one IMU is needed (its chunks drive the steps)")
        mags, baros = _names(mag, "mags", MAX_MAGS), _names(baro, "baros", MAX_BAROS)
        self.gnss = _names(gnss, "gnss", MAX_GPS)
        self.server, self.faults = server, faults
        self.imus, self.mags, self.baros = imus, mags, baros
        self.use_chips, self.rate_hz = use_chips, rate_hz
        self._period_ns = int(round(1e9 / rate_hz)) if rate_hz > 0.0 else 0  # the step grid; 0 = every chunk
        self.utc_start = utc_start or datetime.fromisoformat("2025-01-01T00:00:00+00:00")
        self.n_channels = n_channels
        self.inject_failure = inject_failure
        self.failure_instances: dict[str, list[str]] = {"imu": imus, "mag": mags, "baro": baros, "gnss": self.gnss}
        if motors is not None:
            self.failure_instances["motor"] = list(motors)
        self.stats = MavlinkStats()
        self.gt_interval_ns: int | None = None
        self._gt_next_ns = 0
        self._last_step_ns: int | None = None
        self._grid_next_ns: int | None = None
        self._last_usec = 0
        n_ids = max(len(imus), len(mags), len(baros))
        self.ids = [_SensorId(i, imus[i] if i < len(imus) else None, mags[i] if i < len(mags) else None,
                              baros[i] if i < len(baros) else None) for i in range(n_ids)]
        self._by_imu = {s.imu: s for s in self.ids if s.imu}
        self._by_mag = {s.mag: s for s in self.ids if s.mag}
        self._by_baro = {s.baro: s for s in self.ids if s.baro}
        self._started = False
        self._gps = {g: Px4UbxGps(faults, g, self.utc_start) for g in self.gnss} if use_chips else {}
        self._receivers = {g: ReceiverReport() for g in self.gnss}  # without the chips: the receiver's report

    # ------------------------------------------------------------------ drivers
    def _start(self, t_ns: int) -> None:
        """The Pixhawk sensor buses per id: ICM-20689 on SPI (8 MHz), IST8310 on I2C (400 kHz), MS5611
        on SPI (20 MHz), each bus with the shared fault injector; PX4's drivers start at ``t_ns``."""
        inj = self.faults.injector
        for s in self.ids:
            if s.imu:
                s.chips["imu"] = Icm20689()
                bus = SpiBus(3, 8e6, inj)
                bus.attach(0, s.chips["imu"], "icm20689", _instance(s.imu), s.imu)
                s.icm = Px4Icm20689Driver(bus, 0, t_ns)
            if s.mag:
                s.chips["mag"] = Ist8310()
                i2c = I2cBus(400e3, inj)
                i2c.attach(0x0E, s.chips["mag"], "ist8310", _instance(s.mag), s.mag)
                s.ist = Px4Ist8310Driver(i2c, 0x0E, t_ns)
            if s.baro:
                s.chips["baro"] = Ms5611()
                bus = SpiBus(3, 20e6, inj)
                bus.attach(0, s.chips["baro"], "ms5611", _instance(s.baro), s.baro)
                s.ms = Px4Ms5611Driver(bus, 0, t_ns)
        self._started = True
        for s in self.ids:  # samples that came before the first IMU chunk
            mags, baros = s.pending_mag, s.pending_baro
            s.pending_mag, s.pending_baro = [], []
            for m in mags:
                self.on_mag(m, s.mag)
            for b in baros:
                self.on_baro(b, s.baro)

    def driver_counters(self) -> dict[str, dict[str, int]]:
        out = {}
        for s in self.ids:
            for name, d in ((s.imu, s.icm), (s.mag, s.ist), (s.baro, s.ms)):
                if name and d is not None:
                    out[name] = d.counters.as_dict()
        for name, g in self._gps.items():
            out[name] = g.counters.as_dict()
        return out

    # ------------------------------------------------------------------ inputs
    def on_mag(self, s: MagSample, name: str | None = None) -> None:
        sid = self._by_mag.get(name or (self.mags[0] if self.mags else ""))
        if sid is None:
            return
        if self.use_chips and self._started:
            try:
                sid.chips["mag"].push_sample(s.t_ns, s.mag_frd_t, s.temp_degc)
            except BridgeError:
                self.stats.late_samples += 1
        else:
            sid.pending_mag.append(s)

    def on_baro(self, s: BaroSample, name: str | None = None) -> None:
        sid = self._by_baro.get(name or (self.baros[0] if self.baros else ""))
        if sid is None:
            return
        if self.use_chips and self._started:
            try:
                sid.chips["baro"].push_sample(s.t_ns, s.pressure_pa, s.temp_degc)
            except BridgeError:
                self.stats.late_samples += 1
        else:
            sid.pending_baro.append(s)

    def on_imu(self, chunk: ImuChunk, name: str | None = None) -> list[HilSensor] | None:
        """Feed one chunk of IMU ``name`` (default: the first); a chunk of the first IMU that ends a
        step returns the HIL_SENSORs sent for it (id 0 first), otherwise None."""
        sid = self._by_imu.get(name or self.imus[0])
        if sid is None:
            return None
        if self.use_chips:
            if not self._started:
                self._start(chunk.t0_ns)
            try:
                sid.chips["imu"].push_samples(chunk.t0_ns, chunk.gyro_frd_radps, chunk.accel_frd_mps2,
                                              chunk.temp_degc, chunk.gyro_dt_ns, chunk.accel_dt_ns)
            except BridgeError:
                self.stats.late_samples += 1
                return None
        else:
            sid.gyro_acc.append(chunk.gyro_frd_radps)
            sid.accel_acc.append(chunk.accel_frd_mps2)
        if sid.sid != 0 or not self._is_step(chunk.last_t_ns):
            return None
        if self._period_ns:  # stamped with the grid point (the physics step), not a chip sample's time
            return self.step(chunk.last_t_ns // self._period_ns * self._period_ns)
        return self.step(chunk.last_t_ns)

    def _is_step(self, t_ns: int) -> bool:
        """A step on the sim-time grid ``k / rate_hz``: the first chunk that reaches the next grid point
        (so HIL_SENSOR times coincide with physics steps and PX4's answers with the states)."""
        period = self._period_ns
        if not period:
            return True
        if self._last_step_ns is None:  # the first grid point at or after the first chunk
            if self._grid_next_ns is None:
                self._grid_next_ns = max(-(-int(t_ns) // period) * period, period)  # never 0
            return int(t_ns) >= self._grid_next_ns
        return int(t_ns) >= (self._last_step_ns // period + 1) * period

    def _measure(self, s: _SensorId, t_ns: int) -> int:
        """Run the id's drivers (or take the passed values) up to ``t_ns``; the fields updated."""
        fields = 0
        gyro = accel = None
        if self.use_chips:
            if s.icm is not None:
                gyro, accel = s.icm.run_until(t_ns).mean()
            mags = s.ist.run_until(t_ns) if s.ist is not None else []
            baros = s.ms.run_until(t_ns) if s.ms is not None else []
            if mags:
                s.mag_last = mags[-1][1]
                fields |= FIELDS_MAG
            if baros:
                s.p_last_pa, s.t_last_degc = baros[-1][1], baros[-1][2]
                fields |= FIELDS_BARO
        else:
            if s.gyro_acc:
                gyro = np.vstack(s.gyro_acc).mean(axis=0)
                accel = np.vstack(s.accel_acc).mean(axis=0)
                s.gyro_acc, s.accel_acc = [], []
            if s.pending_mag:
                s.mag_last = np.asarray(s.pending_mag[-1].mag_frd_t, dtype=float) * GAUSS_PER_T
                s.pending_mag = []
                fields |= FIELDS_MAG
            if s.pending_baro:
                b = s.pending_baro[-1]
                s.p_last_pa, s.t_last_degc = float(b.pressure_pa), float(b.temp_degc)
                s.pending_baro = []
                fields |= FIELDS_BARO
        if gyro is not None:
            s.gyro_last = gyro
            fields |= FIELDS_GYRO
        if accel is not None:
            s.accel_last = accel
            fields |= FIELDS_ACCEL
        return fields

    def step(self, t_ns: int) -> list[HilSensor] | None:
        """Build and send the HIL_SENSORs (id 0 first) for sim time ``t_ns`` from what the drivers
        produced; None when the time is not after the previous step's (or is 0)."""
        usec = int(t_ns) // 1000
        if usec <= self._last_usec:
            if usec > 0 or self._last_step_ns is not None:
                self.stats.skipped_steps += 1
            return None
        if self.use_chips and not self._started:
            self._start(int(t_ns))
        self._last_usec = usec
        self._last_step_ns = int(t_ns)
        out = []
        for s in self.ids:
            fields = self._measure(s, int(t_ns))
            msg = HilSensor(usec, s.accel_last, s.gyro_last, s.mag_last, s.p_last_pa * HPA_PER_PA,
                            pressure_altitude_m(s.p_last_pa), s.t_last_degc, fields, s.sid)
            if self.server is not None:
                self.server.send_hil_sensor(msg)
            self.stats.sensors_sent += 1
            out.append(msg)
        self.stats.steps += 1
        return out

    def on_gnss(self, sol: GnssSolution, name: str | None = None) -> HilGps | None:
        """Send one HIL_GPS (id = the receiver's index) for a solution (None when the faulted NAV-PVT
        frame was lost, or the receiver is not served)."""
        name = name or (self.gnss[0] if self.gnss else "")
        if name not in self.gnss:
            return None
        gps_id = self.gnss.index(name)
        g = self._gps.get(name)
        if g is not None:
            pvt = g.decode(sol)
            if pvt is None:
                self.stats.gps_dropped += 1
                return None
            fix = pvt.fix_type if pvt.gnss_fix_ok else 0
            msg = hil_gps_from_fix(sol.t_ns, pvt.lat_deg, pvt.lon_deg, pvt.hmsl_m, pvt.vel_ned_mps, pvt.h_acc_m,
                                   pvt.v_acc_m, min(fix, 3), pvt.num_sv, gps_id)
        else:
            sol = self._receivers[name].report(sol)
            msg = hil_gps_from_fix(sol.t_ns, sol.lat_deg, sol.lon_deg, sol.hmsl_m, sol.vel_ned_mps, sol.h_acc_m,
                                   sol.v_acc_m, min(int(sol.fix_type), 3) if sol.fix_ok else 0, sol.num_sv, gps_id)
        if self.server is not None:
            self.server.send_hil_gps(msg)
        self.stats.gps_sent += 1
        return msg

    def on_truth(self, t_ns: int, quat_wxyz: Any, omega_frd_radps: Any, lat_deg: float, lon_deg: float,
                 alt_m: float, vel_ned_mps: Any, specific_force_frd_mps2: Any) -> bool:
        """Send HIL_STATE_QUATERNION when PX4 asked for it and the next point of its interval's
        sim-time grid has been reached."""
        if self.server is None or self.gt_interval_ns is None or t_ns < self._gt_next_ns:
            return False
        self._gt_next_ns = (int(t_ns) // self.gt_interval_ns + 1) * self.gt_interval_ns
        self.stats.truth_sent += 1
        return self.server.send_hil_state_quaternion(int(t_ns) // 1000, tuple(quat_wxyz), tuple(omega_frd_radps),
                                                     lat_deg, lon_deg, alt_m, tuple(vel_ned_mps),
                                                     tuple(specific_force_frd_mps2))

    # ------------------------------------------------------------------ from PX4
    def _failure_done(self, m: Any, result: int, reason: str) -> None:
        """The ACK of one MAV_CMD_INJECT_FAILURE, and a STATUSTEXT with the reason of a refusal."""
        if result == px4_failure.RESULT_ACCEPTED:
            self.stats.failures_injected += 1
        else:
            self.stats.failures_refused += 1
        if self.server is None:
            return
        if result != px4_failure.RESULT_ACCEPTED and reason:
            self.server.send_statustext(f"failure: {reason}")
        self.server.send_command_ack(int(m.command), result, m.get_srcSystem(), m.get_srcComponent())

    def _inject_failure(self, m: Any) -> int | None:
        """MAV_CMD_INJECT_FAILURE: a refusal at once, else None (``inject_failure`` answers later)."""
        p = px4_failure.plan(float(m.param1), float(m.param2), float(m.param3), self.failure_instances)
        if p.result == px4_failure.RESULT_ACCEPTED and self.inject_failure is None:
            p = px4_failure.Plan(px4_failure.RESULT_UNSUPPORTED, "no fault injector connected to this bridge")
        if p.result != px4_failure.RESULT_ACCEPTED:
            self._failure_done(m, p.result, p.reason)
            return None
        assert self.inject_failure is not None
        self.inject_failure(p, lambda result, reason: self._failure_done(m, result, reason))
        return None

    def _command(self, m: Any) -> int | None:
        """The MAV_RESULT of one COMMAND_LONG (SET_MESSAGE_INTERVAL for HIL_STATE_QUATERNION handled);
        None when the ACK was or will be sent by the command's own handler (INJECT_FAILURE)."""
        if int(m.command) == px4_failure.MAV_CMD_INJECT_FAILURE:
            return self._inject_failure(m)
        if int(m.command) != MAV_CMD_SET_MESSAGE_INTERVAL:
            return MAV_RESULT_UNSUPPORTED
        p1, p2 = float(m.param1), float(m.param2)
        if not (math.isfinite(p1) and math.isfinite(p2)):
            return MAV_RESULT_DENIED
        if int(p1) != MSG_ID_HIL_STATE_QUATERNION:
            return MAV_RESULT_UNSUPPORTED
        # interval [us]: > 0 sets it (at most 10 s), -1 stops, 0 = default (off here)
        self.gt_interval_ns = int(min(p2, 1e7) * 1000) if p2 > 0 else None
        self._gt_next_ns = 0
        return MAV_RESULT_ACCEPTED

    def handle(self, msgs: list[object]) -> list[HilActuatorControls]:
        """Interpret messages from PX4: actuator controls out, every command acknowledged."""
        out = []
        for m in msgs:
            kind = m.get_type()  # type: ignore[attr-defined]
            try:
                if kind == "HIL_ACTUATOR_CONTROLS":
                    out.append(HilActuatorControls.from_fields(m.time_usec, m.controls, m.mode,  # type: ignore[attr-defined]
                                                               m.flags, self.n_channels))  # type: ignore[attr-defined]
                elif kind == "COMMAND_LONG":
                    self.stats.commands += 1
                    try:
                        result = self._command(m)
                    except (TypeError, ValueError, OverflowError):
                        result = MAV_RESULT_DENIED
                    if result is None:
                        continue
                    if result == MAV_RESULT_UNSUPPORTED:
                        self.stats.commands_unsupported += 1
                    if self.server is not None:
                        self.server.send_command_ack(int(m.command), result,  # type: ignore[attr-defined]
                                                     m.get_srcSystem(), m.get_srcComponent())  # type: ignore[attr-defined]
            except (TypeError, ValueError, OverflowError):
                self.stats.bad_messages += 1
        self.stats.controls += len(out)
        return out

    def poll(self, timeout_s: float = 0.0) -> list[HilActuatorControls]:
        if self.server is None:
            return []
        return self.handle(self.server.poll(timeout_s))
