"""Numba kernel of one communication fault on one transfer (the bit arithmetic of eq. 23-25).

The bit errors are hil_faults' counter-based randomness (``profile.uniform01``): bit ``i`` of the
transfer (bit ``i % 8`` of byte ``i // 8``) flips when ``U(key, t_ns, lane i) < p``, with U the
SplitMix64 hash of (key, t, lane) scaled to [0, 1); the hash is hil_faults' own compiled
``profile.mix64`` (inlined here), stepped lane by lane in one loop over the selected bits, so the bits
are those of ``profile.uniform01`` (pinned by the tests) without array passes per transfer.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hil_faults.models.profile import mix64

__all__ = ['MODE_CODES', 'apply_fault_bits']

MODE_CODES = {'noise': 0, 'open': 1, 'short': 2}

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)  # the lane step of hil_faults' hash_u64
_S11 = np.uint64(11)


@njit(cache=True)
def apply_fault_bits(out, mask, data, start, stop, bit_mask, mode, key, t_ns, threshold):
    """Apply one fault in place to ``out[start:stop]`` (uint8), on the bits of ``bit_mask``, and set
    ``mask[start:stop]`` to the bits that now differ from the clean ``data``.

    mode 0 noise: each selected bit flips when its uniform number ``U = (h >> 11) 2**-53`` is below
    p, i.e. when ``h >> 11 < threshold = ceil(p 2**53)`` (exact: U is a multiple of 2**-53);
    1 open (AND 0); 2 short (OR 1). ``key`` is the fault's stream key as int64 (the uint64 bit
    pattern), ``t_ns`` the transfer time.
    """
    if mode == 1:
        inv = ~bit_mask & 0xFF
        for j in range(start, stop):
            out[j] &= inv
    elif mode == 2:
        for j in range(start, stop):
            out[j] |= bit_mask
    else:
        thr = np.uint64(threshold)
        # lane i (bit i % 8 of byte i // 8) hashes kt + (i + 1) * golden: step the sum lane by lane
        z = mix64(np.uint64(t_ns) ^ np.uint64(key)) + np.uint64(8 * start + 1) * _GOLDEN
        for j in range(start, stop):
            flips = 0
            for b in range(8):
                if bit_mask & (1 << b) and (mix64(z) >> _S11) < thr:
                    flips |= 1 << b
                z += _GOLDEN
            out[j] ^= flips
    for j in range(start, stop):
        mask[j] = out[j] ^ data[j]
