"""Stochastic error sources of the pseudoranges, each a small stateful class vectorised over time.

Every process draws from the ``numpy.random.Generator`` passed to ``step`` (its own stream) and keeps
its last value, so consecutive batches continue one realisation and draw the same numbers as one
call over the whole span (the initial state is drawn before the first increments). Time steps come from the sample times (``dt_s``,
first entry measured from the previous batch; 0 on the very first sample, which then takes the
initial draw).

- ``ReceiverClock``: the two-state oscillator model (phase = bias [s], frequency = drift [s/s])
  driven by white frequency noise (``h0``) and random-walk frequency noise (``h_2``), the
  Allan-variance parameterisation of Brown & Hwang / van Dierendonck:
  ``S_f = h0 / 2``, ``S_g = 2 pi^2 h_2``, ``Q = [[S_f dt + S_g dt^3/3, S_g dt^2/2], [S_g dt^2/2, S_g dt]]``.
  Exact discretisation for any ``dt``; the recursion is a cumulative sum, vectorised.
- ``GaussMarkov``: first-order Gauss-Markov processes of any trailing shape (satellite clock
  residual, orbit error in radial/along/cross, multipath), exact for any ``dt``; constant-step
  batches run through ``scipy.signal.lfilter``.
- ``cn0_dbhz`` (elevation model), ``dll_sigma_m`` (coherent early-late DLL jitter, Kaplan & Hegarty),
  ``multipath_sigma_m`` (elevation dependent) are pure functions.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_sensors.models.gnss_constellation.timebase import C_MPS, L1_HZ

__all__ = [
    "CHIP_LENGTH_M",
    "GaussMarkov",
    "ReceiverClock",
    "cn0_dbhz",
    "dll_sigma_m",
    "doppler_sigma_mps",
    "multipath_sigma_m",
]

CHIP_LENGTH_M = C_MPS / 1.023e6  # C/A code chip, 293.05 m


class ReceiverClock:
    """Receiver clock bias [s] and drift [s/s]: the two-state oscillator model."""

    def __init__(self, h0: float, h_2: float, bias0_sigma_s: float, drift0_sigma_sps: float,
                 enabled: bool = True) -> None:
        self.s_f = h0 / 2.0
        self.s_g = 2.0 * np.pi**2 * h_2
        self.bias0_sigma_s = bias0_sigma_s
        self.drift0_sigma_sps = drift0_sigma_sps
        self.enabled = enabled
        self.state: NDArray[np.float64] | None = None  # [bias_s, drift_sps]

    def q_matrix(self, dt_s: float) -> NDArray[np.float64]:
        """Process covariance (s^2, s^2/s, s^2/s^2) over one step of ``dt_s``."""
        dt = float(dt_s)
        return np.array([[self.s_f * dt + self.s_g * dt**3 / 3.0, self.s_g * dt**2 / 2.0],
                         [self.s_g * dt**2 / 2.0, self.s_g * dt]])

    def step(self, dt_s: NDArray[np.float64], rng: np.random.Generator
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Bias ``(T,)`` [s] and drift ``(T,)`` [s/s] at the T sample times."""
        n = dt_s.shape[0]
        if not self.enabled:
            return np.zeros(n), np.zeros(n)
        if self.state is None:  # the initial draw comes first, so batching does not change the numbers
            self.state = np.array([self.bias0_sigma_s * rng.standard_normal(),
                                   self.drift0_sigma_sps * rng.standard_normal()])
        z = rng.standard_normal((n, 2))
        dt = np.asarray(dt_s, float)
        # Cholesky of Q(dt) per step, closed form for 2x2
        q11 = self.s_f * dt + self.s_g * dt**3 / 3.0
        q12 = self.s_g * dt**2 / 2.0
        q22 = self.s_g * dt
        l11 = np.sqrt(q11)
        l21 = np.divide(q12, l11, out=np.zeros_like(q12), where=l11 > 0)
        l22 = np.sqrt(np.maximum(q22 - l21**2, 0.0))
        w_b = l11 * z[:, 0]
        w_d = l21 * z[:, 0] + l22 * z[:, 1]
        drift = self.state[1] + np.cumsum(w_d)
        drift_prev = np.concatenate([[self.state[1]], drift[:-1]])
        bias = self.state[0] + np.cumsum(drift_prev * dt + w_b)
        self.state = np.array([bias[-1], drift[-1]])
        return bias, drift


class GaussMarkov:
    """First-order Gauss-Markov processes, stationary std ``sigma`` and correlation time ``tau_s``.

    ``shape``: trailing shape (e.g. ``(S,)`` or ``(S, 3)``); ``sigma`` broadcasts against it.
    ``tau_s = inf`` gives a random constant drawn once.
    """

    def __init__(self, shape: tuple[int, ...], sigma: ArrayLike, tau_s: float, enabled: bool = True) -> None:
        self.shape = shape
        self.sigma = np.broadcast_to(np.asarray(sigma, float), shape)
        self.tau_s = float(tau_s)
        self.enabled = enabled
        self.state: NDArray[np.float64] | None = None

    def step(self, dt_s: NDArray[np.float64], rng: np.random.Generator) -> NDArray[np.float64]:
        """Values ``(T,) + shape`` at the T sample times."""
        n = dt_s.shape[0]
        out_shape = (n,) + self.shape
        if not self.enabled:
            return np.zeros(out_shape)
        if self.state is None:  # initial draw first: batch-by-batch equals one call
            self.state = self.sigma * rng.standard_normal(self.shape)
        z = rng.standard_normal(out_shape)
        if not np.isfinite(self.tau_s):
            return np.broadcast_to(self.state, out_shape).copy()
        dt = np.asarray(dt_s, float)
        a = np.exp(-dt / self.tau_s)
        gain = np.sqrt(np.maximum(1.0 - a * a, 0.0))
        out = np.empty(out_shape)
        if n == 0:
            return out
        # the first step (often a different dt: batch join or the initial sample) by hand
        out[0] = a[0] * self.state + gain[0] * self.sigma * z[0]
        rest_dt = dt[1:]
        if rest_dt.size and np.allclose(rest_dt, rest_dt[0], rtol=1e-9, atol=0.0):
            from scipy.signal import lfilter  # imported on first use: scipy.signal takes seconds to load

            a1 = float(a[1])
            zi = (a1 * out[0])[None, ...]
            tail, _ = lfilter([float(gain[1])], [1.0, -a1], z[1:] * self.sigma, axis=0, zi=zi)
            out[1:] = tail
        else:
            for k in range(1, n):
                out[k] = a[k] * out[k - 1] + gain[k] * self.sigma * z[k]
        if n:
            self.state = out[-1].copy()
        return out


def cn0_dbhz(el_rad: ArrayLike, zenith_dbhz: float, horizon_dbhz: float) -> NDArray[np.float64]:
    """Carrier-to-noise density from elevation: linear in ``sin(el)`` between horizon and zenith."""
    s = np.clip(np.sin(np.asarray(el_rad, float)), 0.0, 1.0)
    return np.asarray(horizon_dbhz + (zenith_dbhz - horizon_dbhz) * s)


def dll_sigma_m(cn0: ArrayLike, bandwidth_hz: float, spacing_chips: float, integration_s: float) -> NDArray[np.float64]:
    """Code tracking jitter (1 sigma, m) of a coherent early-late DLL with thermal noise only."""
    c_n0 = 10.0 ** (np.asarray(cn0, float) / 10.0)
    d = spacing_chips
    var_chips = bandwidth_hz * d / (2.0 * c_n0) * (1.0 + 2.0 / (integration_s * c_n0 * (2.0 - d)))
    return np.asarray(np.sqrt(var_chips) * CHIP_LENGTH_M)


def multipath_sigma_m(el_rad: ArrayLike, zenith_m: float, low_m: float, scale_deg: float) -> NDArray[np.float64]:
    """Multipath 1-sigma: ``zenith_m + low_m * exp(-el / scale)`` (largest near the horizon)."""
    el_deg = np.degrees(np.clip(np.asarray(el_rad, float), 0.0, None))
    return np.asarray(zenith_m + low_m * np.exp(-el_deg / scale_deg))


def doppler_sigma_mps(cn0: ArrayLike, sigma_hz_at_ref: float, ref_dbhz: float) -> NDArray[np.float64]:
    """Range-rate noise (1 sigma, m/s): ``sigma_hz`` at the reference C/N0, scaling as 1/sqrt(C/N0)."""
    scale = 10.0 ** ((ref_dbhz - np.asarray(cn0, float)) / 20.0)
    return np.asarray(sigma_hz_at_ref * scale * C_MPS / L1_HZ)
