"""Numba kernels of the chip hot paths: one compiled call per transaction or sample batch instead of
a dozen numpy calls (the cost of the emulator is Python call overhead, not arithmetic).

Pure functions of their arrays; compiled on first use and cached next to this module.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ['icm_sample_ticks', 'fill_uniform']


@njit(cache=True)
def _q16(x: float) -> int:
    if x > 32767.0:
        return 32767
    if x < -32768.0:
        return -32768
    return int(np.rint(x))


@njit(cache=True)
def fill_uniform(t_buf, v_buf, hi, t0, dt, v):
    """Write samples ``v`` (N, W) at ``t0 + i * dt`` into ``t_buf``/``v_buf`` from row ``hi``.

    Returns False (and writes nothing) when a value is not finite; the caller checked the capacity.
    """
    n, w = v.shape
    for i in range(n):
        for j in range(w):
            if not np.isfinite(v[i, j]):
                return False
    for i in range(n):
        t_buf[hi + i] = t0 + i * dt
        for j in range(w):
            v_buf[hi + i, j] = v[i, j]
    return True


@njit(cache=True)
def icm_sample_ticks(k0, n, period, accel_period, g_t, g_v, g_lo, g_hi, a_t, a_v, a_lo, a_hi,
                     scale, temp_raw, cols, out_bytes, data_regs):
    """Raw samples of ``n`` ticks ``(k0 + i) * period`` (zero-order hold on the sample streams).

    g_t/g_v[g_lo:g_hi]: gyro times (int64) and FRD values; a_*: accel; ``scale`` (7, 3): rows 0..2
    map a gyro row to chip LSB (``row @ scale[0:3]``), rows 3..5 an accel row, row 6 is the accel
    offset [LSB]; ``temp_raw`` [LSB]. Writes the FIFO bytes of the columns ``cols`` (0..6 = ax ay
    az t gx gy gz) big-endian into ``out_bytes`` and the 14 data-register bytes (ACCEL_XOUT_H ..
    GYRO_ZOUT_L) of the newest tick into ``data_regs``. Returns the indices of the gyro and accel
    samples used for the newest tick (the streams can be trimmed to them).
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
            acc = scale[6, r]
            for c in range(3):
                if have_g:
                    gs += g_v[jg, c] * scale[c, r]
                if have_a:
                    acc += a_v[ja, c] * scale[3 + c, r]
            raw[4 + r] = _q16(gs)
            raw[r] = _q16(acc)
        raw[3] = _q16(temp_raw)
        base = i * nc * 2
        for k in range(nc):
            v = raw[cols[k]] & 0xFFFF
            out_bytes[base + 2 * k] = v >> 8
            out_bytes[base + 2 * k + 1] = v & 0xFF
    for r in range(7):
        v = raw[r] & 0xFFFF
        data_regs[2 * r] = v >> 8
        data_regs[2 * r + 1] = v & 0xFF
    return jg, ja
