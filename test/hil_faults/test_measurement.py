"""MeasurementFaults: each mode of eq. 18-22 and the peers' modes, eq. 26 composition, batching."""

from __future__ import annotations

import numpy as np
import pytest

from hil_faults.errors import FaultError
from hil_faults.models.fault import FaultCase
from hil_faults.models.measurement import MeasurementFaults

MS = 1_000_000
FS = 160.0  # full scale [m/s^2]
T = np.arange(0, 3000, dtype=np.int64) * MS  # 3 s at 1 kHz


def fc(mode: str, magnitude: float = 0.0, **kw: object) -> FaultCase:
    base = dict(fault_id=f"{mode}-1", target="imu0", quantity="accel", mode=mode, magnitude=magnitude,
                onset_s=1.0, duration_s=1.0, seed=9)
    base.update(kw)
    return FaultCase(**base).validate()  # type: ignore[arg-type]


def signal(t: np.ndarray) -> np.ndarray:
    s = t.astype(float) * 1e-9
    return np.stack([np.sin(s), 2.0 + 0.1 * s, -9.81 + 0 * s], axis=1)


def run(faults: list[FaultCase], t: np.ndarray = T, u: np.ndarray | None = None):
    m = MeasurementFaults(faults, "imu0", "accel", 3, FS)
    return m.post(t, signal(t) if u is None else u)


def test_no_fault_is_identity_and_neutral():
    m = MeasurementFaults([], "imu0", "accel", 3, FS)
    pre = m.pre(T)
    assert (pre.scale == 1).all() and (pre.bias == 0).all() and (pre.noise_gain == 1).all()
    assert (pre.extra_noise == 0).all() and (pre.temp_offset_degc == 0).all()
    u, valid = m.post(T, signal(T))
    np.testing.assert_array_equal(u, signal(T))
    assert valid.all()


def test_faults_for_other_targets_quantities_and_layers_are_ignored():
    other = [fc("bias", 1.0, target="imu1"), fc("bias", 1.0, quantity="gyro"),
             FaultCase(target="imu0", layer="communication", mode="open")]
    assert MeasurementFaults(other, "imu0", "accel", 3, FS).faults == ()


def test_scale_and_bias_onsets_are_sample_exact_on_the_chosen_axis():
    m = MeasurementFaults([fc("scale", 1.5, axes_mask=1), fc("bias", 0.5, axes_mask=2)],
                          "imu0", "accel", 3, FS)
    pre = m.pre(T)
    assert (pre.scale[:1000] == 1).all() and (pre.scale[1000:2000, 0] == 1.5).all()
    assert (pre.scale[2000:] == 1).all() and (pre.scale[:, 1:] == 1).all()
    assert (pre.bias[999] == 0).all() and pre.bias[1000, 1] == 0.5 and pre.bias[1999, 1] == 0.5
    assert pre.bias[2000, 1] == 0 and (pre.bias[:, [0, 2]] == 0).all()


def test_overlapping_scales_multiply_and_biases_add():
    m = MeasurementFaults([fc("scale", 2.0), fc("scale", 3.0, fault_id="s2"), fc("bias", 0.5),
                           fc("bias", -0.2, fault_id="b2")], "imu0", "accel", 3, FS)
    pre = m.pre(T[1500:1501])
    np.testing.assert_allclose(pre.scale, 6.0)
    np.testing.assert_allclose(pre.bias, 0.3)


def test_noise_gain_multiplies_and_added_noise_has_the_given_std():
    m = MeasurementFaults([fc("noise", 4.0, params={"std": 0.3}, duration_s=0.0)], "imu0", "accel", 3, FS)
    t = np.arange(1000, 101_000, dtype=np.int64) * MS
    pre = m.pre(t)
    assert (pre.noise_gain == 4.0).all()
    assert pre.extra_noise.std(axis=0) == pytest.approx([0.3] * 3, rel=0.02)
    assert abs(pre.extra_noise.mean()) < 0.01
    assert np.corrcoef(pre.extra_noise[:, 0], pre.extra_noise[:, 1])[0, 1] == pytest.approx(0, abs=0.02)


def test_temperature_ramp_adds_slope_times_time_since_onset_on_every_quantity_of_the_die():
    f = fc("temperature", 2.0, quantity="", duration_s=0.0, params={"max_delta_degc": 3.0})
    m = MeasurementFaults([f], "imu0", "gyro", 3, 35.0)  # quantity '' = the whole die
    pre = m.pre(np.array([500, 1000, 1500, 2000, 5000]) * MS)
    np.testing.assert_allclose(pre.temp_offset_degc, [0.0, 0.0, 1.0, 2.0, 3.0])


def test_drift_is_a_ramp_from_onset_eq_20():
    u, _ = run([fc("drift", 0.2)])
    d = u - signal(T)
    assert (d[:1000] == 0).all() and (d[2000:] == 0).all()
    np.testing.assert_allclose(d[1500], 0.2 * 0.5)
    np.testing.assert_allclose(d[1999], 0.2 * 0.999)


def test_spike_hits_the_chosen_number_of_samples_and_repeats_as_a_train():
    u, _ = run([fc("spike", 100.0, params={"samples": 3, "train_period_s": 0.25}, axes_mask=1)])
    hit = np.flatnonzero(np.abs(u[:, 0] - signal(T)[:, 0]) > 50)
    assert hit.tolist() == [1000, 1001, 1002, 1250, 1251, 1252, 1500, 1501, 1502, 1750, 1751, 1752]
    np.testing.assert_array_equal(u[:, 1:], signal(T)[:, 1:])


def test_null_open_and_short_force_zero_and_the_rail():
    for mode, params, level in [("null", {}, 0.0), ("open", {}, 0.0), ("short", {}, FS),
                                ("short", {"rail": -1.0}, -FS), ("open", {"level_fs": 0.5}, FS / 2)]:
        u, valid = run([fc(mode, params=params, axes_mask=1)])
        assert (u[1000:2000, 0] == level).all(), mode
        np.testing.assert_array_equal(u[:1000], signal(T)[:1000])
        np.testing.assert_array_equal(u[2000:], signal(T)[2000:])
        assert valid.all()


def test_stuck_holds_the_last_value_before_onset():
    u, _ = run([fc("stuck")])
    expected = signal(T)[999]
    assert (u[1000:2000] == expected).all()
    np.testing.assert_array_equal(u[2000:], signal(T)[2000:])


def test_stuck_with_intermittency_holds_the_value_before_each_activation():
    u, _ = run([fc("stuck", intermittency="periodic", period_s=0.5, duty=0.5)])
    s = signal(T)
    assert (u[1000:1250] == s[999]).all() and (u[1500:1750] == s[1499]).all()
    np.testing.assert_array_equal(u[1250:1500], s[1250:1500])


def test_garbage_is_random_within_the_range_and_reproducible():
    u, _ = run([fc("garbage", params={"range_fs": 0.5})])
    g = u[1000:2000]
    assert np.abs(g).max() <= 0.5 * FS and g.std() > 0.2 * FS
    u2, _ = run([fc("garbage", params={"range_fs": 0.5})])
    np.testing.assert_array_equal(u, u2)


def test_wrong_adds_a_plausible_jump_with_optional_drift():
    u, _ = run([fc("wrong", 100.0, params={"rate_per_s": 2.0}, axes_mask=1)])
    d = (u - signal(T))[:, 0]
    np.testing.assert_allclose(d[1000], 100.0)
    np.testing.assert_allclose(d[1500], 101.0)


def test_delayed_outputs_the_value_of_magnitude_seconds_earlier():
    u, _ = run([fc("delayed", 0.1)])
    s = signal(T)
    np.testing.assert_array_equal(u[1000:2000], s[900:1900])
    np.testing.assert_array_equal(u[2000:], s[2000:])


def test_off_and_slow_and_intermittent_control_validity():
    _, v = run([fc("off")])
    assert v[:1000].all() and not v[1000:2000].any() and v[2000:].all()
    _, v = run([fc("slow", 4.0)])
    assert np.flatnonzero(~v).size == 750 and v[1000:2000:4].all() and not v[1001:2000:4].any()
    _, v = run([fc("intermittent", intermittency="periodic", period_s=0.1, duty=0.5)])
    assert not v[1000:1050].any() and v[1050:1100].all()


def test_post_stage_precedence_open_overrides_stuck_overrides_drift():
    u, _ = run([fc("drift", 5.0), fc("stuck", onset_s=1.5, duration_s=1.0), fc("open", onset_s=1.8,
                                                                            duration_s=0.1)])
    s = signal(T)
    held = s[1499] + 5.0 * 0.499
    np.testing.assert_allclose(u[1600], held)  # stuck holds the drifted value
    assert (u[1800:1900] == 0).all()  # open wins
    np.testing.assert_allclose(u[1950], held)
    np.testing.assert_allclose(u[2100], held)  # drift ended at 2 s, stuck still holds until 2.5 s
    np.testing.assert_array_equal(u[2500:], s[2500:])


@pytest.mark.parametrize("split", [1, 7, 333, 1000, 2999])
def test_results_do_not_depend_on_how_samples_are_batched(split):
    faults = [fc("stuck", intermittency="random", rate_hz=20.0, onset_s=0.3, duration_s=2.0),
              fc("spike", 80.0, params={"samples": 4, "train_period_s": 0.0033}),
              fc("delayed", 0.05, onset_s=0.5), fc("slow", 3.0, onset_s=0.2, duration_s=2.5),
              fc("garbage", axes_mask=4, onset_s=2.0), fc("noise", 2.0, params={"std": 0.1})]
    whole_u, whole_v = run(faults)
    m = MeasurementFaults(faults, "imu0", "accel", 3, FS)
    s = signal(T)
    parts = [m.post(T[i:i + split], s[i:i + split]) for i in range(0, T.size, split)]
    np.testing.assert_array_equal(np.concatenate([p[0] for p in parts]), whole_u)
    np.testing.assert_array_equal(np.concatenate([p[1] for p in parts]), whole_v)
    np.testing.assert_array_equal(m.pre(T[:1234]).extra_noise, m.pre(T).extra_noise[:1234])


def test_labels_report_the_active_faults_per_sample():
    m = MeasurementFaults([fc("bias", 1.0), fc("off", onset_s=1.5, duration_s=0.1)], "imu0", "accel", 3, FS)
    ids, act = m.labels(T)
    assert ids == ["bias-1", "off-1"]
    assert act.shape == (2, T.size) and act[0].sum() == 1000 and act[1].sum() == 100


def test_set_faults_swaps_live_and_keeps_the_stuck_value():
    s = signal(T)
    f = fc("stuck")
    m = MeasurementFaults([f], "imu0", "accel", 3, FS)
    m.post(T[:1500], s[:1500])
    m.set_faults([f, fc("bias", 1.0, fault_id="late")])
    u, _ = m.post(T[1500:], s[1500:])
    assert (u[:500] == s[999]).all()
    assert {g.fault_id for g in m.faults} == {"late", "stuck-1"}


def test_time_going_backwards_is_refused():
    m = MeasurementFaults([fc("stuck")], "imu0", "accel", 3, FS)
    m.post(T[:100], signal(T[:100]))
    with pytest.raises(FaultError, match="field 't_ns': batch starts at"):
        m.post(T[:10], signal(T[:10]))
    m.reset()
    m.post(T[:10], signal(T[:10]))


def test_bad_construction_arguments_are_refused():
    with pytest.raises(FaultError, match="field 'quantity': unknown quantity 'acc'"):
        MeasurementFaults([], "imu0", "acc", 3, FS)
    with pytest.raises(FaultError, match="field 'full_scale'"):
        MeasurementFaults([], "imu0", "accel", 3, 0.0)


def test_a_spike_ends_early_when_the_fault_switches_off():
    # 10 ms on, 10 ms off: a 15-sample spike is cut after the 10 active samples, then restarts
    f = fc("spike", 100.0, params={"samples": 15}, intermittency="periodic", period_s=0.02, duty=0.5,
           duration_s=0.04, axes_mask=1)
    u, _ = run([f])
    hit = np.flatnonzero(np.abs(u[:, 0] - signal(T)[:, 0]) > 50)
    assert hit.tolist() == list(range(1000, 1010)) + list(range(1020, 1030))


# -- batch shortcuts: pre effects of the fault windows only, quiet batches, labels ---------------
PRE = [fc("scale", 1.5, axes_mask=1, profile="ramp", profile_time_s=0.3),
       fc("bias", -0.5, fault_id="b", onset_s=1.2, duration_s=0.4),
       fc("noise", 4.0, fault_id="n", params={"std": 0.3}, intermittency="periodic", period_s=0.1, duty=0.5),
       fc("vibration", 2.0, fault_id="v", params={"freq_hz": 30.0}, onset_s=1.5, duration_s=0.0),
       fc("temperature", 2.0, fault_id="T", quantity="", params={"max_delta_degc": 0.5}, onset_s=2.2)]


def _effects(e) -> list[np.ndarray]:
    return [e.scale, e.bias, e.noise_gain, e.extra_noise, e.temp_offset_degc]


@pytest.mark.parametrize("cut", [(0, 3000), (0, 900), (1100, 1300), (1900, 3000), (2500, 2600)])
def test_pre_window_gives_the_whole_batch_numbers_inside_and_neutral_values_around_them(cut):
    m = MeasurementFaults(PRE, "imu0", "accel", 3, FS)
    t = T[cut[0]:cut[1]]
    whole = _effects(m.pre(T))
    i0, i1, part = m.pre_window(t)
    for got, full, neutral in zip(_effects(part), whole, [1.0, 0.0, 1.0, 0.0, 0.0], strict=True):
        ref = full[cut[0]:cut[1]]
        assert np.array_equal(got, ref[i0:i1])
        assert np.all(ref[:i0] == neutral) and np.all(ref[i1:] == neutral)
    if cut == (0, 900):  # every pre fault starts at 1 s or later: nothing to compute
        assert (i0, i1) == (0, 0)


def test_pre_window_refuses_times_out_of_order():
    m = MeasurementFaults(PRE, "imu0", "accel", 3, FS)
    with pytest.raises(FaultError, match="t_ns"):
        m.pre_window(T[::-7])


def test_a_batch_is_quiet_only_while_no_post_or_validity_fault_is_in_its_window():
    m = MeasurementFaults([fc("bias", 0.5), fc("stuck", fault_id="s", onset_s=1.5, duration_s=0.2),
                           fc("off", fault_id="o", onset_s=2.5, duration_s=0.1)], "imu0", "accel", 3, FS)
    assert m.quiet(T[:1500]) and m.quiet(T[1700:2500]) and m.quiet(T[2600:])
    assert not m.quiet(T[1400:1600]) and not m.quiet(T[2550:2560])
    delayed = MeasurementFaults([fc("delayed", 0.01, onset_s=2.0)], "imu0", "accel", 3, FS)
    assert not delayed.quiet(T[:100])  # the delay line keeps its history in every batch


def test_skip_post_leaves_the_state_post_leaves():
    faults = [fc("stuck", onset_s=1.0, duration_s=0.5), fc("spike", 9.0, fault_id="p", onset_s=1.2,
                                                           params={"samples": 3, "train_period_s": 0.1}),
              fc("slow", 3.0, fault_id="w", onset_s=1.3)]
    rng = np.random.default_rng(3)
    u = rng.standard_normal((3000, 3))
    cuts = [0, 400, 999, 1400, 2000, 3000]
    ref = MeasurementFaults(faults, "imu0", "accel", 3, FS)
    fast = MeasurementFaults(faults, "imu0", "accel", 3, FS)
    outs_ref, outs_fast = [], []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        outs_ref.append(ref.post(T[a:b], u[a:b]))
        if fast.quiet(T[a:b]):
            fast.skip_post(T[a:b], u[b - 1])
            outs_fast.append((u[a:b], np.ones(b - a, dtype=bool)))
        else:
            outs_fast.append(fast.post(T[a:b], u[a:b]))
    assert [fast.quiet(T[a:b]) for a, b in zip(cuts[:-1], cuts[1:], strict=True)][:2] == [True, True]
    for (ur, vr), (uf, vf) in zip(outs_ref, outs_fast, strict=True):
        assert np.array_equal(ur, uf) and np.array_equal(vr, vf)
    with pytest.raises(FaultError, match="batch starts at"):
        fast.skip_post(T[10:20], u[19])
    with pytest.raises(FaultError, match="call post"):
        MeasurementFaults(faults, "imu0", "accel", 3, FS).skip_post(T[1000:1100], u[1099])


def test_labels_are_the_fault_activity_for_step_and_intermittent_faults_in_any_order():
    faults = [*PRE, fc("stuck", fault_id="s", intermittency="random", rate_hz=20.0, onset_s=0.3, duration_s=2.0)]
    m = MeasurementFaults(faults, "imu0", "accel", 3, FS)
    for t in (T, T[1500:1501], T[::-3], T[:0]):
        ids, active = m.labels(t)
        assert ids == [f.label() for f in m.faults]
        assert active.shape == (len(ids), t.shape[0])
        assert np.array_equal(active, np.array([f.active(t) for f in m.faults]).reshape(len(ids), -1))
