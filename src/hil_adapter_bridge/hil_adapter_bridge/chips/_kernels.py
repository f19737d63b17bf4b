"""Numba kernels of the chip hot paths: one compiled call per transaction or sample batch instead of
a dozen numpy calls (the cost of the emulator is Python call overhead, not arithmetic).

Pure functions of their arrays; compiled on first use and cached next to this module.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ['icm_sample_ticks', 'push_pair']


@njit(cache=True)
def _q16(x: float) -> int:
    if x > 32767.0:
        return 32767
    if x < -32768.0:
        return -32768
    return int(np.rint(x))


@njit(cache=True)
def _all_finite(v):
    for x in v.flat:
        if not np.isfinite(x):
            return False
    return True


@njit(cache=True)
def _keep_before(t, lo, hi, t0):
    """End of the live rows of one stream that stay when a batch starts at ``t0``: a batch starting
    before the newest sample (a re-sent batch) replaces the samples at or after its start."""
    j = hi
    if hi > lo and t0 < t[hi - 1]:
        while j > lo and t[j - 1] >= t0:
            j -= 1
    return j


@njit(cache=True)
def push_pair(t, v, bounds, t0, g_dt, g, a_dt, a):
    """Queue a gyro batch ``g`` (N, 3) at ``t0 + i * g_dt`` in stream 0 and an accel batch ``a``
    (M, 3) at ``t0 + j * a_dt`` in stream 1 of a ``SampleStreams`` (``t``, ``v``, ``bounds``).

    Returns 0 when queued; 1 / 2 when a gyro / accel value is not finite, 3 when a batch does not
    fit (grow the streams and call again); nothing is changed unless 0 is returned.
    """
    if not _all_finite(g):
        return 1
    if not _all_finite(a):
        return 2
    cap = t.shape[1]
    rows = np.empty(2, dtype=np.int64)
    for s in range(2):
        n = g.shape[0] if s == 0 else a.shape[0]
        lo, hi = bounds[s, 0], bounds[s, 1]
        rows[s] = hi if n == 0 else _keep_before(t[s], lo, hi, t0)
        if rows[s] + n > cap:
            return 3
    for s in range(2):
        x = g if s == 0 else a
        dt = g_dt if s == 0 else a_dt
        row = rows[s]
        for i in range(x.shape[0]):
            t[s, row + i] = t0 + i * dt
            for c in range(3):
                v[s, row + i, c] = x[i, c]
        bounds[s, 1] = row + x.shape[0]
    return 0


@njit(cache=True)
def icm_sample_ticks(k0, n, period, accel_period, t, v, bounds, scale, temp_raw, cols, out_bytes, data_regs):
    """Raw samples of ``n`` ticks ``(k0 + i) * period`` (zero-order hold on the sample streams).

    ``t``/``v``/``bounds``: the ``SampleStreams`` of gyro (stream 0) and accel (stream 1) FRD
    samples; ``scale`` (7, 3): rows 0..2 map a gyro row to chip LSB (``row @ scale[0:3]``), rows
    3..5 an accel row, row 6 is the accel offset [LSB]; ``temp_raw`` [LSB]. Writes the FIFO bytes
    of the columns ``cols`` (0..6 = ax ay az t gx gy gz) big-endian into ``out_bytes`` and the 14
    data-register bytes (ACCEL_XOUT_H .. GYRO_ZOUT_L) of the newest tick into ``data_regs``, and
    drops the samples before the ones the newest tick used (the clock never goes back).
    """
    g_lo, g_hi, a_lo, a_hi = bounds[0, 0], bounds[0, 1], bounds[1, 0], bounds[1, 1]
    g_t, g_v, a_t, a_v = t[0], v[0], t[1], v[1]
    jg = g_lo
    ja = a_lo
    raw = np.zeros(7, dtype=np.int64)
    nc = cols.shape[0]
    for i in range(n):
        tk = (k0 + i) * period
        ta = tk - tk % accel_period
        while jg + 1 < g_hi and g_t[jg + 1] <= tk:
            jg += 1
        while ja + 1 < a_hi and a_t[ja + 1] <= ta:
            ja += 1
        have_g = g_hi > g_lo and g_t[jg] <= tk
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
            x = raw[cols[k]] & 0xFFFF
            out_bytes[base + 2 * k] = x >> 8
            out_bytes[base + 2 * k + 1] = x & 0xFF
    for r in range(7):
        x = raw[r] & 0xFFFF
        data_regs[2 * r] = x >> 8
        data_regs[2 * r + 1] = x & 0xFF
    bounds[0, 0] = jg
    bounds[1, 0] = ja
