"""The MAVLink HIL output of the bridge: faulted samples in, HIL_SENSOR / HIL_GPS out, controls back.

One :class:`MavlinkHil` per PX4 instance. IMU chunks drive the steps: each chunk (or every chunk
that completes ``1 / rate_hz`` of sim time) is one HIL_SENSOR with id ``sensor_id`` (id 0 advances
PX4's lockstep clock) stamped with the chunk's newest sample time. With ``use_chips`` (default) the
samples go into the chip emulators and come back through PX4's driver loops (``px4_drivers``), so
communication faults and quantisation act as on the board and ``fields_updated`` carries a group only
when PX4's driver produced a sample for it in that step; without, the values pass straight
(mean of the chunk, latest mag/baro since the last step). GNSS solutions become HIL_GPS at once
(through the NAV-PVT bytes with ``use_chips``). ``poll`` returns PX4's HIL_ACTUATOR_CONTROLS.
Ground truth (HIL_STATE_QUATERNION) is sent when PX4 asks for it with SET_MESSAGE_INTERVAL.
The server object does the sockets; this class holds no clock (time comes with the samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hil_adapter_bridge.buses import I2cBus, SpiBus
from hil_adapter_bridge.chips import Icm20689, Ist8310, Ms5611
from hil_adapter_bridge.chips.ubx import GnssSolution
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

__all__ = ["MavlinkHil", "MavlinkStats"]


def _instance(target: str) -> int:
    return split_target(target)[1]

MSG_ID_HIL_STATE_QUATERNION = 115
MAV_CMD_SET_MESSAGE_INTERVAL = 511


@dataclass
class MavlinkStats:
    steps: int = 0
    gps_sent: int = 0
    gps_dropped: int = 0
    controls: int = 0
    late_samples: int = 0
    skipped_steps: int = 0
    bad_messages: int = 0


class MavlinkHil:
    """HIL_SENSOR / HIL_GPS producer and HIL_ACTUATOR_CONTROLS consumer for one PX4 (see module doc)."""

    def __init__(self, server: HilServer | None, faults: CommFaults, *, imu: str = "imu0", mag: str = "mag0",
                 baro: str = "baro0", gnss: str = "gnss0", use_chips: bool = True, rate_hz: float = 0.0,
                 sensor_id: int = 0, utc_start: datetime | None = None, n_channels: int = 16) -> None:
        if rate_hz < 0.0 or not np.isfinite(rate_hz):
            raise BridgeError(f"mavlink rate_hz = {rate_hz} not allowed (allowed: 0 = every IMU chunk, or > 0 Hz)")
        self.server, self.faults = server, faults
        self.names = {"imu": imu, "mag": mag, "baro": baro, "gnss": gnss}
        self.use_chips, self.rate_hz, self.sensor_id = use_chips, rate_hz, sensor_id
        self.utc_start = utc_start or datetime.fromisoformat("2025-01-01T00:00:00+00:00")
        self.n_channels = n_channels
        self.stats = MavlinkStats()
        self.gt_interval_ns: int | None = None
        self._gt_next_ns = 0
        self._last_step_ns: int | None = None
        self._last_usec = -1
        self.chips: dict[str, Any] = {}
        self._icm: Px4Icm20689Driver | None = None
        self._ist: Px4Ist8310Driver | None = None
        self._ms: Px4Ms5611Driver | None = None
        self._gps = Px4UbxGps(faults, gnss, self.utc_start) if use_chips else None
        self._pending_mag: list[MagSample] = []
        self._pending_baro: list[BaroSample] = []
        self._gyro_acc: list[NDArray[np.float64]] = []
        self._accel_acc: list[NDArray[np.float64]] = []
        self._mag_g: NDArray[np.float64] | None = None
        self._baro: tuple[float, float] | None = None
        self._new_mag = self._new_baro = False
        self._accel_last = np.zeros(3)
        self._gyro_last = np.zeros(3)
        self._mag_last = np.zeros(3)
        self._p_last_pa = 101325.0
        self._t_last_degc = 20.0

    # ------------------------------------------------------------------ drivers
    def _start(self, t_ns: int) -> None:
        """The Pixhawk 4 sensor buses: ICM-20689 on SPI (8 MHz), IST8310 on I2C (400 kHz), MS5611 on
        SPI (20 MHz), each bus with the shared fault injector; PX4's drivers start at ``t_ns``."""
        inj, n = self.faults.injector, self.names
        self.chips = {"imu": Icm20689(), "mag": Ist8310(), "baro": Ms5611()}
        imu_bus, baro_bus = SpiBus(3, 8e6, inj), SpiBus(3, 20e6, inj)
        mag_bus = I2cBus(400e3, inj)
        imu_bus.attach(0, self.chips["imu"], "icm20689", _instance(n["imu"]), n["imu"])
        baro_bus.attach(0, self.chips["baro"], "ms5611", _instance(n["baro"]), n["baro"])
        mag_bus.attach(0x0E, self.chips["mag"], "ist8310", _instance(n["mag"]), n["mag"])
        self._icm = Px4Icm20689Driver(imu_bus, 0, t_ns)
        self._ist = Px4Ist8310Driver(mag_bus, 0x0E, t_ns)
        self._ms = Px4Ms5611Driver(baro_bus, 0, t_ns)

    def driver_counters(self) -> dict[str, dict[str, int]]:
        out = {}
        for key, d in (("imu", self._icm), ("mag", self._ist), ("baro", self._ms), ("gnss", self._gps)):
            if d is not None:
                out[self.names[key]] = d.counters.as_dict()
        return out

    # ------------------------------------------------------------------ inputs
    def on_mag(self, s: MagSample) -> None:
        if self.use_chips and self._ist is not None:
            try:
                self.chips["mag"].push_sample(s.t_ns, s.mag_frd_t, s.temp_degc)
            except BridgeError:
                self.stats.late_samples += 1
        else:
            self._pending_mag.append(s)

    def on_baro(self, s: BaroSample) -> None:
        if self.use_chips and self._ms is not None:
            try:
                self.chips["baro"].push_sample(s.t_ns, s.pressure_pa, s.temp_degc)
            except BridgeError:
                self.stats.late_samples += 1
        else:
            self._pending_baro.append(s)

    def on_imu(self, chunk: ImuChunk) -> HilSensor | None:
        """Feed one chunk; returns the HIL_SENSOR sent for it (None when this chunk is not a step)."""
        t_step = chunk.last_t_ns
        if self.use_chips:
            if self._icm is None:
                self._start(chunk.t0_ns)
                for ms in self._pending_mag:
                    self.on_mag(ms)
                for bs in self._pending_baro:
                    self.on_baro(bs)
                self._pending_mag, self._pending_baro = [], []
            assert self._icm is not None
            try:
                self.chips["imu"].push_samples(chunk.t0_ns, chunk.gyro_frd_radps, chunk.accel_frd_mps2,
                                               chunk.temp_degc, chunk.gyro_dt_ns, chunk.accel_dt_ns)
            except BridgeError:
                self.stats.late_samples += 1
                return None
        else:
            self._gyro_acc.append(chunk.gyro_frd_radps)
            self._accel_acc.append(chunk.accel_frd_mps2)
        if not self._is_step(t_step):
            return None
        return self.step(t_step)

    def _is_step(self, t_ns: int) -> bool:
        if self.rate_hz <= 0.0 or self._last_step_ns is None:
            return True
        period = 1e9 / self.rate_hz
        return (t_ns - self._last_step_ns) >= period * 0.999

    def step(self, t_ns: int) -> HilSensor | None:
        """Build and send the HIL_SENSOR for sim time ``t_ns`` from what the drivers produced."""
        usec = int(t_ns) // 1000
        if usec <= self._last_usec:
            self.stats.skipped_steps += 1
            return None
        self._last_usec = usec
        self._last_step_ns = int(t_ns)
        fields = 0
        gyro = accel = None
        if self.use_chips:
            assert self._icm is not None and self._ist is not None and self._ms is not None
            gyro, accel = self._icm.run_until(t_ns).mean()
            mags = self._ist.run_until(t_ns)
            baros = self._ms.run_until(t_ns)
            if mags:
                self._mag_last = mags[-1][1]
                fields |= FIELDS_MAG
            if baros:
                self._p_last_pa, self._t_last_degc = baros[-1][1], baros[-1][2]
                fields |= FIELDS_BARO
        else:
            if self._gyro_acc:
                gyro = np.vstack(self._gyro_acc).mean(axis=0)
                accel = np.vstack(self._accel_acc).mean(axis=0)
                self._gyro_acc, self._accel_acc = [], []
            if self._pending_mag:
                self._mag_last = np.asarray(self._pending_mag[-1].mag_frd_t, dtype=float) * GAUSS_PER_T
                self._pending_mag = []
                fields |= FIELDS_MAG
            if self._pending_baro:
                b = self._pending_baro[-1]
                self._p_last_pa, self._t_last_degc = float(b.pressure_pa), float(b.temp_degc)
                self._pending_baro = []
                fields |= FIELDS_BARO
        if gyro is not None:
            self._gyro_last = gyro
            fields |= FIELDS_GYRO
        if accel is not None:
            self._accel_last = accel
            fields |= FIELDS_ACCEL
        msg = HilSensor(usec, self._accel_last, self._gyro_last, self._mag_last, self._p_last_pa * HPA_PER_PA,
                        pressure_altitude_m(self._p_last_pa), self._t_last_degc, fields, self.sensor_id)
        if self.server is not None:
            self.server.send_hil_sensor(msg)
        self.stats.steps += 1
        return msg

    def on_gnss(self, sol: GnssSolution, gps_id: int = 0) -> HilGps | None:
        """Send one HIL_GPS for a solution (None when the faulted NAV-PVT frame was lost)."""
        if self._gps is not None:
            pvt = self._gps.decode(sol)
            if pvt is None:
                self.stats.gps_dropped += 1
                return None
            fix = pvt.fix_type if pvt.gnss_fix_ok else 0
            msg = hil_gps_from_fix(sol.t_ns, pvt.lat_deg, pvt.lon_deg, pvt.hmsl_m, pvt.vel_ned_mps, pvt.h_acc_m,
                                   pvt.v_acc_m, min(fix, 3), pvt.num_sv, gps_id)
        else:
            msg = hil_gps_from_fix(sol.t_ns, sol.lat_deg, sol.lon_deg, sol.hmsl_m, sol.vel_ned_mps, sol.h_acc_m,
                                   sol.v_acc_m, min(int(sol.fix_type), 3) if sol.fix_ok else 0, sol.num_sv, gps_id)
        if self.server is not None:
            self.server.send_hil_gps(msg)
        self.stats.gps_sent += 1
        return msg

    def on_truth(self, t_ns: int, quat_wxyz, omega_frd_radps, lat_deg: float, lon_deg: float, alt_m: float,
                 vel_ned_mps, specific_force_frd_mps2) -> bool:
        """Send HIL_STATE_QUATERNION when PX4 asked for it and its interval has passed."""
        if self.server is None or self.gt_interval_ns is None or t_ns < self._gt_next_ns:
            return False
        self._gt_next_ns = int(t_ns) + self.gt_interval_ns
        return self.server.send_hil_state_quaternion(int(t_ns) // 1000, tuple(quat_wxyz), tuple(omega_frd_radps),
                                                     lat_deg, lon_deg, alt_m, tuple(vel_ned_mps),
                                                     tuple(specific_force_frd_mps2))

    # ------------------------------------------------------------------ from PX4
    def handle(self, msgs: list[object]) -> list[HilActuatorControls]:
        """Interpret messages from PX4: actuator controls out, message-interval requests noted."""
        out = []
        for m in msgs:
            kind = m.get_type()  # type: ignore[attr-defined]
            try:
                if kind == "HIL_ACTUATOR_CONTROLS":
                    out.append(HilActuatorControls.from_fields(m.time_usec, m.controls, m.mode,  # type: ignore[attr-defined]
                                                               m.flags, self.n_channels))  # type: ignore[attr-defined]
                elif kind == "COMMAND_LONG" and int(m.command) == MAV_CMD_SET_MESSAGE_INTERVAL:  # type: ignore[attr-defined]
                    p1, p2 = float(m.param1), float(m.param2)  # type: ignore[attr-defined]
                    if math.isfinite(p1) and int(p1) == MSG_ID_HIL_STATE_QUATERNION and math.isfinite(p2):
                        # interval [us]: > 0 sets it (at most 10 s), -1 / 0 stop or default
                        self.gt_interval_ns = int(min(p2, 1e7) * 1000) if p2 > 0 else None
            except (TypeError, ValueError, OverflowError):
                self.stats.bad_messages += 1
        self.stats.controls += len(out)
        return out

    def poll(self, timeout_s: float = 0.0) -> list[HilActuatorControls]:
        if self.server is None:
            return []
        return self.handle(self.server.poll(timeout_s))
