"""Numba kernels of the chip sampling clocks (one call per transaction instead of ~25 numpy calls).

Pure functions of their arrays; compiled on first use and cached next to this module.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ['icm_sample_ticks']


@njit(cache=True)
def _q16(x: float) -> int:
    if x > 32767.0:
        return 32767
    if x < -32768.0:
        return -32768
    return int(np.rint(x))


@njit(cache=True)
def icm_sample_ticks(k0, n, period, accel_period, g_t, g_v, g_lo, g_hi, a_t, a_v, a_lo, a_hi,
                     mg, ma, offs, temp_raw, cols, out_bytes, last):
    """Raw samples of ``n`` ticks ``(k0 + i) * period`` (zero-order hold on the sample streams).

    g_t/g_v[g_lo:g_hi]: gyro times (int64) and FRD values; a_*: accel; ``mg``/``ma`` (3, 3) map a
    sample row to chip LSB (``row @ m``); ``offs`` (3,) accel offset [LSB]; ``temp_raw`` [LSB].
    Writes the FIFO bytes of the columns ``cols`` (0..6 = ax ay az t gx gy gz) big-endian into
    ``out_bytes`` and the raw values of the newest tick into ``last`` (7,). Returns the indices of
    the gyro and accel samples used for the newest tick (the streams can be trimmed to them).
    """
    jg = g_lo
    ja = a_lo
    raw = np.zeros(7, dtype=np.int64)
    nc = cols.shape[0]
    for i in range(n):
        t = (k0 + i) * period
        ta = t - t % accel_period
        while jg + 1 < g_hi and g_t[jg + 1] <= t:
            jg += 1
        while ja + 1 < a_hi and a_t[ja + 1] <= ta:
            ja += 1
        have_g = g_hi > g_lo and g_t[jg] <= t
        have_a = a_hi > a_lo and a_t[ja] <= ta
        for r in range(3):
            gs = 0.0
            acc = offs[r]
            for c in range(3):
                if have_g:
                    gs += g_v[jg, c] * mg[c, r]
                if have_a:
                    acc += a_v[ja, c] * ma[c, r]
            raw[4 + r] = _q16(gs)
            raw[r] = _q16(acc)
        raw[3] = _q16(temp_raw)
        base = i * nc * 2
        for k in range(nc):
            v = raw[cols[k]] & 0xFFFF
            out_bytes[base + 2 * k] = v >> 8
            out_bytes[base + 2 * k + 1] = v & 0xFF
    for r in range(7):
        last[r] = raw[r]
    return jg, ja
