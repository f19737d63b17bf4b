"""Barometer model (FPGA paper eq. 14-15): ISA static pressure, wind disturbance, temperature.

``BaroModel.measure(truth, t_ns, rng) -> BaroSample`` at sample times on the chip's grid
(100 Hz). The true static pressure is ``truth.ambient_pressure_pa`` (hil_dynamics' ISA model plus
its weather offset). The wind disturbance of eq. 15 is the dynamic pressure of the air-relative
speed reaching the port: ``p_s' = p - k q``, ``q = 1/2 rho |v_air|^2`` with ``k`` the chip file's
``dynamic_pressure_coefficient``; in pressure-altitude terms this is exactly eq. 15
(:func:`wind_altitude_error_m`). Then the chain of eq. 14 (``u = p + b + e``: bias, Gauss-Markov
drift, temperature bias, white noise; conversion delay; range 10-1200 mbar; 0.01 mbar LSB). The die
temperature (first-order lag to ambient + self-heating) is published as the chip's temperature
reading through a one-axis chain (noise, 0.01 degC LSB, temperature faults).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_faults.models.fault import FaultCase
from hil_sensors.models.chain import DieTemperature, Labels, MeasurementChain, attach_faults
from hil_sensors.models.config import BaroConfig, ChainConfig
from hil_sensors.models.grid import UniformGrid, truth_fields
from hil_sensors.models.stream import StreamBinder

__all__ = ["EQ15_BETA_K_PER_M", "EQ15_P0_PA", "EQ15_R", "EQ15_T0_K", "BaroModel", "BaroSample",
           "pressure_altitude_m", "wind_altitude_error_m"]

FloatArray = NDArray[np.float64]

# Constants of FPGA paper eq. 15 (standard atmosphere, troposphere).
EQ15_T0_K = 288.15
EQ15_BETA_K_PER_M = -0.0065
EQ15_P0_PA = 101325.0
EQ15_R = 287.05287
EQ15_G = 9.80665


def pressure_altitude_m(p_pa: ArrayLike) -> FloatArray:
    """ISA pressure altitude of a static pressure: ``T0/beta ((p/P0)^(-beta R/g) - 1)``."""
    p = np.asarray(p_pa, dtype=float)
    return EQ15_T0_K / EQ15_BETA_K_PER_M * ((p / EQ15_P0_PA) ** (-EQ15_BETA_K_PER_M * EQ15_R / EQ15_G) - 1.0)


def wind_altitude_error_m(p_static_pa: ArrayLike, rho_kgpm3: ArrayLike, v_mps: ArrayLike) -> FloatArray:
    """Eq. 15: ``b_p = T0/beta [(p/P0)^(-beta R/g) - ((p - rho v^2 / 2)/P0)^(-beta R/g)]`` [m].

    The altitude error is the pressure altitude of ``p - q`` minus that of ``p`` with the sign of
    the paper's definition (negative: the disturbed reading is higher).
    """
    p = np.asarray(p_static_pa, dtype=float)
    q = 0.5 * np.asarray(rho_kgpm3, dtype=float) * np.asarray(v_mps, dtype=float) ** 2
    e = -EQ15_BETA_K_PER_M * EQ15_R / EQ15_G
    return EQ15_T0_K / EQ15_BETA_K_PER_M * ((p / EQ15_P0_PA) ** e - ((p - q) / EQ15_P0_PA) ** e)


@dataclass(frozen=True, eq=False)
class BaroSample:
    """N barometer samples: pressure ``(N,)`` [Pa] and temperature reading ``(N,)`` [degC]."""

    t_ns: NDArray[np.int64]
    pressure_pa_clean: FloatArray
    pressure_pa_faulted: FloatArray
    temp_degc_clean: FloatArray
    temp_degc_faulted: FloatArray
    valid: NDArray[np.bool_]
    labels: Labels

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @classmethod
    def concat(cls, parts: Sequence[BaroSample]) -> BaroSample:
        names = ("t_ns", "pressure_pa_clean", "pressure_pa_faulted", "temp_degc_clean", "temp_degc_faulted", "valid")
        return cls(*(np.concatenate([getattr(p, n) for p in parts]) for n in names),  # type: ignore[call-arg, arg-type]
                   Labels.concat([p.labels for p in parts]))


class BaroModel:
    """One barometer instance; see the module docstring."""

    def __init__(self, cfg: BaroConfig, instance: str = "baro0", faults: Sequence[FaultCase] = ()) -> None:
        self.cfg = cfg
        self.instance = instance
        self.rate_hz = cfg.rate_hz
        self._grid = UniformGrid(cfg.rate_hz, f"BaroModel({instance})")
        self.period_ns = self._grid.period_ns
        t = cfg.temperature
        self._temp_cfg = ChainConfig.ideal("temperature", 1, noise_density=(t.noise_degc / np.sqrt(cfg.rate_hz),),
                                           lsb=(t.lsb_degc,))
        self._faults: list[FaultCase] = list(faults)
        self._binder = StreamBinder(f"BaroModel({instance})")
        self._chain: MeasurementChain | None = None
        self._temp_chain: MeasurementChain | None = None
        self._die: DieTemperature | None = None

    def set_faults(self, faults: Sequence[FaultCase]) -> None:
        self._faults = list(faults)
        for chain in (self._chain, self._temp_chain):
            if chain is not None:
                attach_faults(chain, self._faults, self.instance)

    @property
    def variance_pa2(self) -> float:
        """Variance of a pressure sample [Pa^2] (for sensor_msgs/FluidPressure)."""
        return float(self.cfg.pressure.white_variance(self.rate_hz)[0])

    @property
    def temp_variance_degc2(self) -> float:
        t = self.cfg.temperature
        return t.noise_degc**2 + t.lsb_degc**2 / 12.0

    def static_pressure_pa(self, tr: Any) -> FloatArray:
        """Pressure at the port: ``p - k 1/2 rho |v_air|^2`` (eq. 15 wind disturbance) ``(N,)``."""
        k = self.cfg.dynamic_pressure_coefficient
        p = np.asarray(tr.ambient_pressure_pa, dtype=float)
        if k == 0.0:
            return p.copy()
        v2 = np.sum(np.asarray(tr.airspeed_frd_mps, dtype=float) ** 2, axis=1)
        return p - k * 0.5 * np.asarray(tr.air_density_kgpm3, dtype=float) * v2

    def measure(self, truth: Any, t_ns: ArrayLike, rng: np.random.Generator) -> BaroSample:
        if self._binder.bind(rng):
            p_rng, d_rng, t_rng = rng.spawn(3)
            self._chain = MeasurementChain(self.cfg.pressure, self.rate_hz, p_rng)
            self._die = DieTemperature(self.cfg.temperature, d_rng)
            self._temp_chain = MeasurementChain(self._temp_cfg, self.rate_hz, t_rng, input_is_temperature=True)
            self.set_faults(self._faults)
        assert self._chain is not None and self._die is not None and self._temp_chain is not None
        t = self._grid.check(t_ns)
        names = ["ambient_pressure_pa", "ambient_temp_degc"]
        if self.cfg.dynamic_pressure_coefficient != 0.0:
            names += ["airspeed_frd_mps", "air_density_kgpm3"]
        tr = SimpleNamespace(**truth_fields(truth, t, names))
        die = self._die.true(tr.ambient_temp_degc, t)
        p = self._chain.run(self.static_pressure_pa(tr)[:, None], t, die)
        temp = self._temp_chain.run(die[:, None], t)
        valid = p.valid
        return BaroSample(t, p.clean[:, 0], p.faulted[:, 0], temp.clean[:, 0],
                          np.where(temp.valid, temp.faulted[:, 0], np.nan), valid,
                          Labels.merge([p.labels, temp.labels]))
