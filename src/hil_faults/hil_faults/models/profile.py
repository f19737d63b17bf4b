"""Time profile of a fault and its counter-based randomness.

A fault acts on the samples whose stamps ``t_ns`` satisfy ``onset_ns <= t_ns < end_ns``
(``end_ns = onset_ns + duration_ns``; duration 0 = permanent), all in integer nanoseconds so the
onset is sample-exact. Inside the window an intermittency schedule may switch it on and off:

- ``periodic``: on for ``duty * period_s`` at the start of every period counted from the onset;
- ``random``: a random telegraph signal with mean switching rate ``rate_hz``, on at the onset.
  Switch counts are Poisson per 1 s block and switch times uniform in the block, each block drawn
  from a generator keyed by ``(seed, block index)``; the state at ``t`` is the parity of switches
  since the onset, so it is a pure function of ``(seed, t)`` whatever the batching.

The magnitude profile ``envelope`` is 1 (step), a linear rise over ``profile_time_s`` (ramp) or
``sin(2 pi (t - t_s) / profile_time_s)`` (sine); the effective value of a mode with neutral value
``n`` is ``n + (magnitude - n) * envelope`` while active and ``n`` otherwise.

Per-sample random numbers (noise, garbage, bus bit errors, satellite choice) come from a SplitMix64
hash of ``(key, t_ns, lane)``: no generator state at all, so the live node and the offline run draw
the same numbers for the same stamps.
"""

from __future__ import annotations

import zlib
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from hil_faults.models.fault import FaultCase

__all__ = [
    "MAX_RATE_HZ",
    "NS_NEVER",
    "RANDOM_BLOCK_NS",
    "s_to_ns",
    "active_mask",
    "effective_value",
    "envelope",
    "hash_u64",
    "intermittency_mask",
    "mix64",
    "next_switch_ns",
    "periodic_ns",
    "stream_key",
    "uniform01",
    "standard_normal",
    "window_mask",
]

RANDOM_BLOCK_NS = 1_000_000_000  # block of the random intermittency schedule [ns]
_CHUNK_BLOCKS = 256  # blocks whose switch counts are drawn together

_U64 = np.uint64
_GOLDEN = _U64(0x9E3779B97F4A7C15)
_M1 = _U64(0xBF58476D1CE4E5B9)
_M2 = _U64(0x94D049BB133111EB)
_MASK64 = (1 << 64) - 1


MAX_RATE_HZ = 1.0e4  # largest random-intermittency switching rate [1/s] (FaultCase.validate refuses more)
NS_NEVER = 1 << 62  # fault.NS_NEVER (fault imports this module)


def s_to_ns(t_s: float) -> int:
    """Seconds -> ns clamped to +-NS_NEVER (NaN and inf included): never an OverflowError."""
    v = float(t_s) * 1e9
    if not v == v:  # NaN
        return NS_NEVER
    return int(round(min(max(v, -float(NS_NEVER)), float(NS_NEVER))))


def _as_t_ns(t_ns: ArrayLike) -> NDArray[np.int64]:
    return np.atleast_1d(np.asarray(t_ns, dtype=np.int64))


_S27, _S30, _S31 = _U64(27), _U64(30), _U64(31)


def _mix_value(z: np.uint64) -> np.uint64:
    """SplitMix64 finaliser of one uint64 (wrapping arithmetic)."""
    z = z + _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


def _hash_kernel(key: np.uint64, t: NDArray[np.int64], lane_ids: NDArray[np.uint64]) -> NDArray[np.uint64]:
    out = np.empty((t.shape[0], lane_ids.shape[0]), dtype=np.uint64)
    for i in range(t.shape[0]):
        kt = mix64(np.uint64(t[i]) ^ key)
        for j in range(lane_ids.shape[0]):
            out[i, j] = mix64(kt + (lane_ids[j] + _U64(1)) * _GOLDEN)
    return out


try:  # the one implementation of the hash: numba-compiled, also called by hil_adapter_bridge's bus kernel
    import numba

    mix64: Any = numba.njit(cache=True, inline="always")(_mix_value)
    """SplitMix64 of a uint64, compiled; inlined into the numba kernels that call it."""
    _hash_loop: Any = numba.njit(cache=True)(_hash_kernel)
except ImportError:  # pragma: no cover - numba is a project dependency
    def _mix_py(z: np.uint64) -> np.uint64:
        with np.errstate(over="ignore"):
            return _mix_value(np.uint64(z))

    mix64 = _mix_py
    _hash_loop = _hash_kernel


@lru_cache(maxsize=65536)
def stream_key(seed: int, *names: str | int) -> int:
    """A 64-bit key from a seed and names (mode, target, ...): distinct streams per fault use."""
    k = _U64(seed & _MASK64)
    for name in names:
        v = zlib.crc32(name.encode()) if isinstance(name, str) else int(name) & _MASK64
        k = mix64(k ^ _U64(v))
    return int(k)


def hash_u64(key: int, t_ns: ArrayLike, lanes: int | ArrayLike) -> NDArray[np.uint64]:
    """Hash of (key, t, lane): shape (N, L) for t_ns (N,) and ``lanes`` an int L or lane ids (L,):
    ``mix64(mix64(t ^ key) + (lane + 1) * golden)``."""
    lane_ids = (np.arange(int(lanes), dtype=np.uint64) if np.isscalar(lanes)  # type: ignore[arg-type]
                else np.asarray(lanes, np.uint64).reshape(-1))
    return _hash_loop(_U64(key & _MASK64), _as_t_ns(t_ns), lane_ids)


def uniform01(key: int, t_ns: ArrayLike, lanes: int | ArrayLike) -> NDArray[np.float64]:
    """Uniform numbers in [0, 1), shape (N, L), a pure function of (key, t_ns, lane)."""
    h = hash_u64(key, t_ns, lanes)
    return (h >> _U64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


def standard_normal(key: int, t_ns: ArrayLike, lanes: int) -> NDArray[np.float64]:
    """Standard normal numbers, shape (N, lanes), by Box-Muller on two hashed uniforms per lane."""
    u = uniform01(key, t_ns, 2 * lanes)
    u1 = 1.0 - u[:, 0::2]  # (0, 1]
    u2 = u[:, 1::2]
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


def window_mask(fault: FaultCase, t_ns: ArrayLike) -> NDArray[np.bool_]:
    """True where onset_ns <= t_ns < end_ns (end = never for a permanent fault)."""
    t = _as_t_ns(t_ns)
    m = t >= fault.onset_ns
    end = fault.end_ns
    if end is not None:
        m &= t < end
    return m


def _draw_counts(seed: int, rate_hz: float, chunk: int) -> NDArray[np.int64]:
    """The Poisson switch counts of the ``_CHUNK_BLOCKS`` blocks of one chunk (uncached: the one draw)."""
    rng = np.random.default_rng([seed & _MASK64, 0x7E1E, chunk])
    return rng.poisson(rate_hz * RANDOM_BLOCK_NS * 1e-9, _CHUNK_BLOCKS).astype(np.int64)


@lru_cache(maxsize=4096)
def _chunk_counts(seed: int, rate_hz: float, chunk: int) -> NDArray[np.int64]:
    counts = _draw_counts(seed, rate_hz, chunk)
    counts.setflags(write=False)
    return counts


_LAST_BLOCK = 20_000_000  # random-schedule blocks evaluated (2 x 1e7 s); later times keep the last state
_PREFIX: dict[tuple[int, float], list[int]] = {}  # (seed, rate) -> parity before chunk 0, 1, 2, ...
_PREFIX_MAX_KEYS = 256


def _chunk_prefix_parity(seed: int, rate_hz: float, chunk: int) -> int:
    """Parity of all switches in chunks before ``chunk`` (a loop, not recursion: any chunk index)."""
    key = (seed, rate_hz)
    pre = _PREFIX.get(key)
    if pre is None:
        if len(_PREFIX) >= _PREFIX_MAX_KEYS:
            _PREFIX.clear()
        pre = _PREFIX[key] = [0]
    while len(pre) <= chunk:
        n = int(_draw_counts(seed, rate_hz, len(pre) - 1).sum())  # not cached: each chunk is summed once
        pre.append((pre[-1] + n) & 1)
    return pre[chunk]


@lru_cache(maxsize=8192)
def _block_switches(seed: int, rate_hz: float, block: int) -> tuple[int, NDArray[np.int64]]:
    """(parity of switches before the block, sorted switch offsets inside the block [ns])."""
    chunk, i = divmod(block, _CHUNK_BLOCKS)
    counts = _chunk_counts(seed, rate_hz, chunk)
    parity = (_chunk_prefix_parity(seed, rate_hz, chunk) + int(counts[:i].sum())) & 1
    rng = np.random.default_rng([seed & _MASK64, 0x7E1F, block])
    offsets = np.sort(rng.integers(0, RANDOM_BLOCK_NS, int(counts[i]), dtype=np.int64))
    offsets.setflags(write=False)
    return parity, offsets


def periodic_ns(fault: FaultCase) -> tuple[int, int]:
    """``(period_ns, on_ns)`` of the periodic schedule, clamped so nothing overflows: the period in
    [1, NS_NEVER] ns, the duty in [0, 1] (NaN: 0, never on)."""
    period_ns = min(max(s_to_ns(fault.period_s), 1), NS_NEVER)
    duty = fault.duty if 0.0 <= fault.duty <= 1.0 else (1.0 if fault.duty > 1.0 else 0.0)
    return period_ns, int(round(duty * period_ns))


def _random_rate(fault: FaultCase) -> float:
    """The random schedule's switching rate; 0 (no switching) when out of range or NaN."""
    return fault.rate_hz if 0.0 <= fault.rate_hz <= MAX_RATE_HZ else 0.0


def next_switch_ns(fault: FaultCase, after_ns: int, scan_blocks: int = 64) -> int | None:
    """The earliest time > ``after_ns`` at which the intermittency schedule alone (window ignored, times
    before the onset as at the onset) may switch: the next periodic edge, the next random switch, or,
    with no random switch in ``scan_blocks`` blocks, the start of the block after them (a time to look
    again); None when it never switches again (no intermittency, always or never on, past the last
    evaluated random block). Never later than the true switch."""
    kind = fault.intermittency or "none"
    onset = fault.onset_ns
    dt = max(int(after_ns) - onset, 0)
    if kind == "periodic":
        period, on = periodic_ns(fault)
        if on <= 0 or on >= period:  # never or always on: no edges
            return None
        phase = dt % period
        return onset + dt - phase + (on if phase < on else period)
    rate = _random_rate(fault) if kind == "random" else 0.0
    if rate == 0.0:
        return None
    block, off = divmod(dt, RANDOM_BLOCK_NS)
    if block > _LAST_BLOCK:  # the schedule stopped switching (intermittency_mask)
        return None
    for b in range(block, block + scan_blocks):
        _, switches = _block_switches(int(fault.seed), float(rate), int(b))
        k = int(np.searchsorted(switches, off, side="right")) if b == block else 0
        if k < len(switches):
            return onset + b * RANDOM_BLOCK_NS + int(switches[k])
    return onset + (block + scan_blocks) * RANDOM_BLOCK_NS


def intermittency_mask(fault: FaultCase, t_ns: ArrayLike) -> NDArray[np.bool_]:
    """The on/off schedule alone (True = on); times before the onset count as on."""
    t = _as_t_ns(t_ns)
    kind = fault.intermittency or "none"
    if kind == "none":
        return np.ones(t.shape, dtype=bool)
    dt = np.maximum(t - fault.onset_ns, 0)
    if kind == "periodic":
        period_ns, on_ns = periodic_ns(fault)
        return (dt % period_ns) < on_ns
    out = np.ones(t.shape, dtype=bool)
    rate = _random_rate(fault)
    if rate == 0.0:
        return out
    blocks = dt // RANDOM_BLOCK_NS
    offs = dt - blocks * RANDOM_BLOCK_NS
    late = blocks > _LAST_BLOCK  # beyond twice the longest valid time: the schedule stops switching
    if late.any():
        blocks = np.where(late, _LAST_BLOCK, blocks)
        offs = np.where(late, RANDOM_BLOCK_NS - 1, offs)
    for b in np.unique(blocks):
        sel = blocks == b
        parity, switches = _block_switches(int(fault.seed), float(rate), int(b))
        n_before = np.searchsorted(switches, offs[sel], side="right")
        out[sel] = ((parity + n_before) & 1) == 0
    return out


def active_mask(fault: FaultCase, t_ns: ArrayLike) -> NDArray[np.bool_]:
    """True where the fault acts: inside the window and the intermittency schedule is on."""
    m = window_mask(fault, t_ns)
    if (fault.intermittency or "none") != "none" and m.any():
        m &= intermittency_mask(fault, t_ns)
    return m


def envelope(fault: FaultCase, t_ns: ArrayLike) -> NDArray[np.float64]:
    """Magnitude profile factor where active, 0 elsewhere: step 1, ramp 0..1, sine -1..1."""
    t = _as_t_ns(t_ns)
    act = active_mask(fault, t)
    since_s = (t - fault.onset_ns).astype(np.float64) * 1e-9
    prof = fault.profile or "step"
    if prof == "step" or not fault.profile_time_s > 0.0:
        env = np.ones(t.shape)
    elif prof == "ramp":
        env = np.clip(since_s / fault.profile_time_s, 0.0, 1.0)
    else:  # sine
        env = np.sin(2.0 * np.pi * since_s / fault.profile_time_s)
    return np.where(act, env, 0.0)


def effective_value(fault: FaultCase, t_ns: ArrayLike, neutral: float,
                    magnitude: float | None = None) -> NDArray[np.float64]:
    """neutral + (magnitude - neutral) * envelope: the mode's value per sample (neutral when off)."""
    mag = fault.magnitude if magnitude is None else magnitude
    return neutral + (mag - neutral) * envelope(fault, t_ns)
