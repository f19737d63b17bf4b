"""Performance credibility index of a simulated trace against a measured one (FPGA paper eq. 28).

For each axis i, with the performance parameter p (the root mean square error sigma of a trace),
the experimental value p_e = sigma_e, the simulated p_s = sigma_s, the error e_p = |sigma_e - sigma_s|
and the threshold eps_p = threshold_fraction x |p_e| (the paper: about 10 %):

    eta_p^i = 0.75 eps_p^i / sqrt((0.75 eps_p^i)^2 + (e_p^i)^2)                    (eq. 28)

The overall index is the mean over the axes; the simulation is credible when it reaches the
passing mark (the paper: eta >= 0.6). ``sigma`` is the RMS deviation of a trace about its own mean
by default (``performance='rms_dev'``: for an accelerometer at rest this is the paper's few mm/s^2
scale, Table 2); ``'rms'`` uses the plain RMS. The traces may have different lengths and rates: only
their performance parameters are compared. Table 2's printed inputs (e, eps to 1e-6) give 90.27 %,
93.46 %, 92.65 %, mean 92.13 % (the paper: 90.26 %, 93.46 %, 92.65 %, mean 92.1251 %, from unrounded
inputs; the x-axis difference is the rounding of e).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_campaigns.errors import CampaignError

__all__ = ["PERFORMANCE", "Credibility", "credibility", "credibility_index", "performance_parameter"]

PERFORMANCE = ("rms_dev", "rms")
FloatArray = NDArray[np.float64]


def credibility_index(error: ArrayLike, threshold: ArrayLike) -> FloatArray:
    """Eq. 28 per element: 0.75 eps / sqrt((0.75 eps)^2 + e^2); 1 when both are 0."""
    e = np.abs(np.asarray(error, dtype=np.float64))
    eps = np.abs(np.asarray(threshold, dtype=np.float64))
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(eps))):
        raise CampaignError("field 'error'/'threshold': must be finite", field="error")
    a = 0.75 * eps
    den = np.hypot(a, e)
    return np.where(den > 0.0, a / np.where(den > 0.0, den, 1.0), 1.0)


def performance_parameter(trace: ArrayLike, performance: str = "rms_dev") -> FloatArray:
    """Performance parameter per axis of a trace (N,) or (N, k): RMS about the mean, or RMS."""
    if performance not in PERFORMANCE:
        raise CampaignError(f"field 'performance': unknown {performance!r}; allowed: {', '.join(PERFORMANCE)}",
                         field="performance")
    x = np.asarray(trace, dtype=np.float64)
    x = x[:, None] if x.ndim == 1 else x
    if x.ndim != 2 or x.shape[0] < 2:
        raise CampaignError("field 'trace': must be (N,) or (N, k) with N >= 2", field="trace")
    if not np.all(np.isfinite(x)):
        raise CampaignError("field 'trace': must be finite (drop invalid samples first)", field="trace")
    if performance == "rms_dev":
        x = x - x.mean(axis=0)
    return np.sqrt(np.mean(x * x, axis=0))


@dataclass(frozen=True)
class Credibility:
    """Eq. 28 result per axis and overall."""

    sigma_sim: FloatArray  # (k,) simulated performance parameter
    sigma_meas: FloatArray  # (k,) measured (experimental) performance parameter
    error: FloatArray  # (k,) e_p = |sigma_e - sigma_s|
    threshold: FloatArray  # (k,) eps_p = fraction x |sigma_e|
    index: FloatArray  # (k,) eta_p per axis, 0..1
    mean: float  # mean over the axes
    pass_mark: float

    @property
    def passed(self) -> bool:
        return self.mean >= self.pass_mark


def credibility(simulated: ArrayLike, measured: ArrayLike, *, threshold_fraction: float = 0.1,
                pass_mark: float = 0.6, performance: str = "rms_dev") -> Credibility:
    """Credibility of a simulated trace (N, k) against a measured one (M, k), eq. 28 per axis."""
    if not 0.0 < threshold_fraction <= 1.0:
        raise CampaignError(f"field 'threshold_fraction': {threshold_fraction} out of range; allowed: (0, 1]",
                         field="threshold_fraction")
    if not 0.0 <= pass_mark <= 1.0:
        raise CampaignError(f"field 'pass_mark': {pass_mark} out of range; allowed: [0, 1]", field="pass_mark")
    s = performance_parameter(simulated, performance)
    m = performance_parameter(measured, performance)
    if s.shape != m.shape:
        raise CampaignError(f"field 'simulated': {s.size} axes but measured has {m.size}", field="simulated")
    err = np.abs(m - s)
    eps = threshold_fraction * np.abs(m)
    idx = credibility_index(err, eps)
    return Credibility(s, m, err, eps, idx, float(idx.mean()), pass_mark)
