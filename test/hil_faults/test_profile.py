"""Time profile: intermittency, magnitude profiles, counter-based randomness."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from hil_faults.models import profile
from hil_faults.models.fault import FaultCase

MS = 1_000_000


def fault(**kw: object) -> FaultCase:
    base = dict(target="imu0", mode="bias", magnitude=2.0, onset_s=1.0, duration_s=10.0, seed=3)
    base.update(kw)
    return FaultCase(**base)  # type: ignore[arg-type]


def test_periodic_intermittency_is_on_for_duty_of_each_period_from_onset():
    f = fault(intermittency="periodic", period_s=1.0, duty=0.25)
    t = np.arange(0, 12_000) * MS
    a = f.active(t)
    assert a[1000:1250].all() and not a[1250:2000].any() and a[2000:2250].all()
    assert a.sum() == 10 * 250


def test_random_intermittency_is_a_pure_function_of_seed_and_time():
    f = fault(intermittency="random", rate_hz=5.0, duration_s=60.0)
    t = np.arange(0, 61_000) * MS
    whole = f.active(t)
    parts = np.concatenate([f.active(t[i:i + 777]) for i in range(0, t.size, 777)])
    np.testing.assert_array_equal(whole, parts)
    np.testing.assert_array_equal(whole[::-1], f.active(t[::-1]))
    switches = np.count_nonzero(np.diff(whole[1000:61_000].astype(int)))
    assert 300 * 0.7 < switches < 300 * 1.3  # about rate_hz * 60 s
    assert whole[1000]  # on at the onset
    other = fault(intermittency="random", rate_hz=5.0, duration_s=60.0, seed=4).active(t)
    assert not np.array_equal(whole, other)


def test_ramp_and_sine_profiles():
    ramp = fault(profile="ramp", profile_time_s=2.0)
    t = np.array([0, 1000, 2000, 3000, 5000]) * MS
    np.testing.assert_allclose(ramp.value(t), [0.0, 0.0, 1.0, 2.0, 2.0])
    np.testing.assert_allclose(ramp.value(t, neutral=1.0), [1.0, 1.0, 1.5, 2.0, 2.0])
    sine = fault(profile="sine", profile_time_s=4.0)
    np.testing.assert_allclose(sine.envelope(np.array([1000, 2000, 3000, 4000]) * MS), [0, 1, 0, -1],
                               atol=1e-12)


def test_hashed_uniforms_depend_only_on_key_time_and_lane():
    t = np.arange(1000, dtype=np.int64) * 7 * MS
    u = profile.uniform01(11, t, 3)
    np.testing.assert_array_equal(u[500:], profile.uniform01(11, t[500:], 3))
    assert u.min() >= 0.0 and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 0.03
    assert not np.array_equal(u, profile.uniform01(12, t, 3))


def test_hashed_normals_have_unit_variance():
    z = profile.standard_normal(5, np.arange(200_000, dtype=np.int64), 1)[:, 0]
    assert abs(z.mean()) < 0.01 and z.std() == pytest.approx(1.0, abs=0.01)


def _splitmix_reference(z: int) -> int:
    """SplitMix64's finaliser in Python integers, from its definition (Steele et al. 2014)."""
    m = (1 << 64) - 1
    z = (z + 0x9E3779B97F4A7C15) & m
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & m
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & m
    return z ^ (z >> 31)


def test_the_compiled_hash_is_splitmix64_of_time_key_and_lane():
    key, t = 0xDEADBEEF12345678, np.array([0, 1, 125_000, 2**62 + 7], dtype=np.int64)
    h = profile.hash_u64(key, t, 3)
    m = (1 << 64) - 1
    for i, ti in enumerate(t.tolist()):
        kt = _splitmix_reference((ti & m) ^ key)
        assert [int(x) for x in h[i]] == [_splitmix_reference((kt + (lane + 1) * 0x9E3779B97F4A7C15) & m)
                                          for lane in range(3)]
    assert profile.stream_key(7, "noise") == _splitmix_reference(7 ^ zlib.crc32(b"noise"))


@pytest.mark.parametrize("kw", [dict(intermittency="periodic", period_s=0.3, duty=0.4),
                                dict(intermittency="random", rate_hz=4.0)])
def test_next_switch_is_the_next_change_of_the_intermittency_mask(kw):
    """Each returned time is a switch (the mask differs 1 ns before), and the mask is constant on a
    1 ms grid between two returned times: no switch is skipped."""
    f = fault(**kw)
    t = np.arange(0, 6_000) * MS  # from before the onset
    m = profile.intermittency_mask(f, t)
    after, n = 0, 0
    while after < int(t[-1]):
        nxt = profile.next_switch_ns(f, after)
        assert nxt is not None and nxt > after
        inside = (t > after) & (t < nxt)
        assert (m[inside] == profile.intermittency_mask(f, [after])[0]).all(), (after, nxt)
        if nxt < int(t[-1]):
            assert bool(profile.intermittency_mask(f, [nxt])[0]) != bool(profile.intermittency_mask(f, [nxt - 1])[0])
            n += 1
        after = nxt
    assert n >= 8


def test_periodic_ns_clamps_period_and_duty():
    assert profile.periodic_ns(fault(intermittency="periodic", period_s=0.3, duty=0.4)) == (300_000_000, 120_000_000)
    assert profile.periodic_ns(fault(intermittency="periodic", period_s=1e300, duty=2.0)) == (profile.NS_NEVER,) * 2
    assert profile.periodic_ns(fault(intermittency="periodic", period_s=0.0, duty=float("nan"))) == (1, 0)
    assert profile.next_switch_ns(fault(intermittency="periodic", period_s=1.0, duty=1.0), 0) is None
    assert profile.next_switch_ns(fault(), 0) is None
