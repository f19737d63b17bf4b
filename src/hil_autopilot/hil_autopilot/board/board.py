"""Pixhawk-class board support: the autopilot reads its sensors through driver code on buses.

:class:`Board` holds one ``hil_drivers`` loop per sensor instance (ICM-20689 on SPI, IST8310 on I2C,
MS5611 on SPI, u-blox on a UART) and :meth:`Board.run_until` runs them on their own sim-time grids
up to ``t_ns``, then hands what they decoded to the :class:`ReferenceAutopilot` exactly as the
message path hands it sensor messages (``push_imu`` / ``push_mag`` / ``push_baro`` / ``push_gnss``,
FRD, SI, gauss), so the estimator, the selector and the failsafes see what the drivers let through:

- IMU: one FIFO read every ``imu_period_ns`` (default 1 ms, the message path's 1 kHz IMU rate); the
  read's gyro and accel records are averaged into one sample stamped at the read. A read with no
  record (FIFO empty, overflow reset, chip reset downtime) gives no sample: the estimator's own IMU
  timeout and the selector's failover act on the gap.
- magnetometer every 20 ms (only a set DRDY gives a sample), barometer every 10 ms (D2, D1, D1, D1;
  a zero ADC word or a bad PROM CRC gives none), GNSS: the UART is read at each call, at the last IMU
  read time, and the newest NAV-PVT with a valid checksum is one epoch stamped then (``fix_type`` 0
  unless gnssFixOK).

PX4's reactions are the drivers' (drop the sample, count the error, reset the chip); the board adds
the sensor timeout: an instance that delivered nothing for its :class:`SensorTimeouts` time is
reported (``sensor_timeout``), and again when it delivers (``sensor_recovered``); every chip reset
is reported (``driver_reset``). These records are :class:`~hil_autopilot.models.events.Event` s
(``drain_events``), so they go where the autopilot's own decisions go; :meth:`Board.counters`
gives the drivers' perf counters per instance. Motor outputs: :func:`pwm_us` (1000-2000 us).

Pure: buses and time come in as arguments; no clock, no random numbers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_autopilot.errors import AutopilotError
from hil_autopilot.models.autopilot import ReferenceAutopilot
from hil_autopilot.models.events import Event
from hil_drivers.icm20689 import Px4Icm20689Driver
from hil_drivers.ist8310 import Px4Ist8310Driver
from hil_drivers.loop import DriverCounters
from hil_drivers.ms5611 import Px4Ms5611Driver
from hil_drivers.ports import I2cPort, SpiPort, UartPort
from hil_drivers.ubx import Px4UbxGpsDriver

__all__ = ["BOARD_EVENT_KINDS", "Board", "I2cDevice", "SensorTimeouts", "SpiDevice", "pwm_us"]

BOARD_EVENT_KINDS = ("driver_reset", "sensor_timeout", "sensor_recovered")
PWM_MIN_US, PWM_MAX_US = 1000.0, 2000.0


@dataclass(frozen=True)
class SpiDevice:
    """A chip on an SPI bus: the port, its chip select, the PX4 board rotation (0..15)."""

    port: SpiPort
    cs: int
    rotation: int = 0


@dataclass(frozen=True)
class I2cDevice:
    """A chip on an I2C bus: the port, its 7-bit address, the PX4 board rotation (0..15)."""

    port: I2cPort
    address: int
    rotation: int = 0


@dataclass(frozen=True)
class SensorTimeouts:
    """How long an instance may deliver nothing before the board reports it timed out [ns]."""

    imu_ns: int = 20_000_000
    mag_ns: int = 300_000_000
    baro_ns: int = 300_000_000
    gnss_ns: int = 1_500_000_000


def pwm_us(controls: ArrayLike) -> NDArray[np.float64]:
    """Normalised motor commands (0..1) as PWM pulse widths [us]: 1000 + 1000 u, clipped to 1000..2000."""
    u = np.asarray(controls, dtype=np.float64)
    return np.clip(PWM_MIN_US + (PWM_MAX_US - PWM_MIN_US) * np.nan_to_num(u), PWM_MIN_US, PWM_MAX_US)


class _Watch:
    """One instance's timeout watch and reset count (what the board reports about it)."""

    def __init__(self, name: str, kind: str, instance: int, timeout_ns: int, t0_ns: int) -> None:
        self.name, self.kind, self.instance, self.timeout_ns = name, kind, instance, int(timeout_ns)
        self.last_ns = int(t0_ns)
        self.timed_out = False
        self.resets = 0
        self.delivered = 0


class Board:
    """The reference autopilot's board: drivers over buses -> autopilot inputs (see the module doc).

    ``imus``/``mags``/``baros``/``gnss``: one device (or UART port) per instance, in the autopilot's
    instance order; ``names``: optional ``{kind: [name per instance]}`` for the reports (default
    ``imu0``, ``imu1``, ...). Drivers start at ``t0_ns``.
    """

    def __init__(self, ap: ReferenceAutopilot, *, imus: Sequence[SpiDevice], mags: Sequence[I2cDevice] = (),
                 baros: Sequence[SpiDevice] = (), gnss: Sequence[UartPort] = (), t0_ns: int = 0,
                 imu_period_ns: int = 1_000_000, timeouts: SensorTimeouts | None = None,
                 names: Mapping[str, Sequence[str]] | None = None) -> None:
        counts = {"imu": (len(imus), ap.n_imu), "mag": (len(mags), ap.n_mag), "baro": (len(baros), ap.n_baro),
                  "gnss": (len(gnss), ap.n_gnss)}
        for kind, (have, want) in counts.items():
            if have != want:
                raise AutopilotError(f"board {kind}s: {have} devices for {want} autopilot instances; allowed: "
                                     f"one device per instance")
        if imu_period_ns <= 0:
            raise AutopilotError(f"board imu_period_ns: {imu_period_ns} not allowed (allowed: > 0 ns)")
        to = timeouts or SensorTimeouts()
        t0 = int(t0_ns)
        self.ap = ap
        self.imu_period_ns = int(imu_period_ns)
        self._imu = [Px4Icm20689Driver(d.port, d.cs, t0, rotation=d.rotation) for d in imus]
        self._mag = [Px4Ist8310Driver(d.port, d.address, t0, rotation=d.rotation) for d in mags]
        self._baro = [Px4Ms5611Driver(d.port, d.cs, t0) for d in baros]
        self._gnss_ports = list(gnss)
        self._gnss = [Px4UbxGpsDriver() for _ in gnss]
        names = names or {}

        def name(kind: str, i: int) -> str:
            given = names.get(kind)
            return str(given[i]) if given is not None and i < len(given) else f"{kind}{i}"

        timeout = {"imu": to.imu_ns, "mag": to.mag_ns, "baro": to.baro_ns, "gnss": to.gnss_ns}
        self._watch = {kind: [_Watch(name(kind, i), kind, i, timeout[kind], t0) for i in range(n)]
                       for kind, (n, _) in counts.items()}
        counted: list[tuple[str, list[DriverCounters]]] = [
            ("imu", [d.counters for d in self._imu]), ("mag", [d.counters for d in self._mag]),
            ("baro", [d.counters for d in self._baro]), ("gnss", [d.counters for d in self._gnss])]
        self._counted = [(self._watch[kind][i], c) for kind, cs in counted for i, c in enumerate(cs)]
        self._t_imu = (t0 // self.imu_period_ns) * self.imu_period_ns
        self._t_ns = t0
        self._events: list[Event] = []

    # ------------------------------------------------------------------ the drivers' loops
    def run_until(self, t_ns: int) -> None:
        """Run every driver up to ``t_ns`` (the chips must hold their physical samples up to then) and
        push what they decoded into the autopilot."""
        t_ns = int(t_ns)
        if t_ns <= self._t_ns:
            return
        ap, period = self.ap, self.imu_period_ns
        t = self._t_imu + period
        watch = self._watch["imu"]
        while t <= t_ns:  # one FIFO read per IMU period, each its own sample
            for i, drv in enumerate(self._imu):
                g, a = drv.run_until(t).mean()
                if g is not None and a is not None:
                    ap.push_imu(i, t, g, a)
                    self._delivered("imu", i, t)
                else:
                    if drv.counters.resets > watch[i].resets:
                        self._reset(watch[i], drv.counters.resets, t)
                    self._gap(watch[i], t)
            t += period
        self._t_imu = t - period
        for i, mdrv in enumerate(self._mag):
            for tm, field_gauss in mdrv.run_until(t_ns):
                ap.push_mag(i, tm, field_gauss)
                self._delivered("mag", i, tm)
        for i, bdrv in enumerate(self._baro):
            for tb, p_pa, temp_degc in bdrv.run_until(t_ns):
                ap.push_baro(i, tb, p_pa, temp_degc)
                self._delivered("baro", i, tb)
        t_read = self._t_imu  # the board's clock: the last IMU read (GNSS reads, timeouts, reports)
        for i, (port, gdrv) in enumerate(zip(self._gnss_ports, self._gnss, strict=True)):
            pvt = gdrv.read(port.host_read(t_read))
            if pvt is not None:
                fix = pvt.fix_type if pvt.gnss_fix_ok else 0
                ap.push_gnss(i, t_read, fix, pvt.lat_deg, pvt.lon_deg, pvt.height_m, pvt.vel_ned_mps, pvt.h_acc_m,
                             pvt.v_acc_m, pvt.s_acc_mps, pvt.num_sv)
                self._delivered("gnss", i, t_read)
        self._t_ns = t_ns
        self._check(t_read)

    def _delivered(self, kind: str, i: int, t_ns: int) -> None:
        w = self._watch[kind][i]
        w.last_ns = t_ns
        w.delivered += 1
        if w.timed_out:
            w.timed_out = False
            self._events.append(Event(t_ns, "sensor_recovered", f"{w.name}: the driver delivers again", i, 0.0))

    def _reset(self, w: _Watch, resets: int, t_ns: int) -> None:
        if not w.timed_out:  # the resets of an instance that timed out are in its counters
            self._events.append(Event(t_ns, "driver_reset", f"{w.name}: register read-back mismatch, chip reset "
                                      f"and reconfigured", w.instance, float(resets)))
        w.resets = resets

    def _check(self, t_ns: int) -> None:
        for w, c in self._counted:
            if c.resets > w.resets:
                self._reset(w, c.resets, t_ns)
            self._gap(w, t_ns)

    def _gap(self, w: _Watch, t_ns: int) -> None:
        gap = t_ns - w.last_ns
        if not w.timed_out and gap > w.timeout_ns:
            w.timed_out = True
            self._events.append(Event(w.last_ns + w.timeout_ns, "sensor_timeout",
                                      f"{w.name}: no sample from the driver for {w.timeout_ns * 1e-6:g} ms",
                                      w.instance, gap * 1e-9))

    # ------------------------------------------------------------------ reports
    def drain_events(self) -> list[Event]:
        """The board's events since the last drain (driver resets, sensor timeouts and recoveries)."""
        out, self._events = self._events, []
        return out

    def counters(self) -> dict[str, dict[str, int]]:
        """The drivers' perf counters per instance name, with the samples each delivered."""
        return {w.name: {**c.as_dict(), "delivered": w.delivered} for w, c in self._counted}
