"""Magnetometer model (FPGA paper eq. 13): the WMM field rotated to body, hard and soft iron.

``MagModel.measure(truth, t_ns, rng) -> MagSample`` at sample times on the chip's grid
(``rate_hz``, 50 Hz for the IST8310 as PX4 polls it). The Earth field ``truth.mag_field_ned_t``
(hil_dynamics' WMM) is rotated into the body FRD frame, ``m_b = R_ned_frd^T m_ned``, then
``u_m = C_m S m_b + b_m + e_m`` (eq. 13): ``C_m`` the scale factor/misalignment matrix, ``S`` the
soft-iron matrix, ``b_m`` hard iron (fixed bias) + turn-on + temperature bias, ``e_m`` noise, then
saturation and the chip LSB. The die temperature (first-order lag to ambient) feeds the
temperature coefficients; it is not published.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_dynamics.models.frames import quat_conj, quat_rotate
from hil_faults.models.fault import FaultCase
from hil_sensors.models.chain import DieTemperature, Labels, MeasurementChain, attach_faults
from hil_sensors.models.config import MagConfig
from hil_sensors.models.grid import UniformGrid, truth_fields
from hil_sensors.models.stream import StreamBinder

__all__ = ["MagModel", "MagSample"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class MagSample:
    """N magnetometer samples: ``clean``/``faulted`` ``(N, 3)`` [T], sensor FRD axes."""

    t_ns: NDArray[np.int64]
    clean: FloatArray
    faulted: FloatArray
    valid: NDArray[np.bool_]
    labels: Labels
    die_temp_degc: FloatArray

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @classmethod
    def concat(cls, parts: Sequence[MagSample]) -> MagSample:
        return cls(*(np.concatenate([getattr(p, n) for p in parts]) for n in ("t_ns", "clean", "faulted", "valid")),  # type: ignore[call-arg, arg-type]
                   Labels.concat([p.labels for p in parts]), np.concatenate([p.die_temp_degc for p in parts]))


class MagModel:
    """One magnetometer instance; see the module docstring."""

    def __init__(self, cfg: MagConfig, instance: str = "mag0", faults: Sequence[FaultCase] = ()) -> None:
        self.cfg = cfg
        self.instance = instance
        self.rate_hz = cfg.rate_hz
        self._grid = UniformGrid(cfg.rate_hz, f"MagModel({instance})")
        self.period_ns = self._grid.period_ns
        self._faults: list[FaultCase] = list(faults)
        self._binder = StreamBinder(f"MagModel({instance})")
        self._chain: MeasurementChain | None = None
        self._die: DieTemperature | None = None

    def set_faults(self, faults: Sequence[FaultCase]) -> None:
        self._faults = list(faults)
        if self._chain is not None:
            attach_faults(self._chain, self._faults, self.instance)

    @property
    def variance_t2(self) -> FloatArray:
        """Per-axis variance of a sample [T^2] (for sensor_msgs/MagneticField covariances)."""
        return self.cfg.mag.white_variance(self.rate_hz)

    def measure(self, truth: Any, t_ns: ArrayLike, rng: np.random.Generator) -> MagSample:
        if self._binder.bind(rng):
            c_rng, d_rng = rng.spawn(2)
            self._chain = MeasurementChain(self.cfg.mag, self.rate_hz, c_rng)
            self._die = DieTemperature(self.cfg.temperature, d_rng)
            self.set_faults(self._faults)
        assert self._chain is not None and self._die is not None
        t = self._grid.check(t_ns)
        tr = truth_fields(truth, t, ("quat_wxyz", "mag_field_ned_t", "ambient_temp_degc"))
        field_frd = quat_rotate(quat_conj(tr["quat_wxyz"]), tr["mag_field_ned_t"])
        die = self._die.true(tr["ambient_temp_degc"], t)
        out = self._chain.run(field_frd, t, die)
        return MagSample(t, out.clean, out.faulted, out.valid, out.labels, die)
