"""The faulted chain in the clean chain's pass: the numbers of the separate fault path, batch by batch."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hil_faults.models.fault import FaultCase
from hil_faults.models.measurement import MeasurementFaults
from hil_sensors.models.chain import MeasurementChain
from hil_sensors.models.config import ChainConfig, load_chip

FS_HZ = 8000.0
DT_NS = 125_000
N = 4000  # 0.5 s


class _PlainFaults:
    """Only the FaultsLike protocol (no pre_window/quiet): the chain takes its separate fault path."""

    def __init__(self, inner: MeasurementFaults) -> None:
        self._inner = inner

    @property
    def faults(self) -> Any:
        return self._inner.faults

    def pre(self, t_ns: Any) -> Any:
        return self._inner.pre(t_ns)

    def post(self, t_ns: Any, u_star: Any) -> Any:
        return self._inner.post(t_ns, u_star)

    def labels(self, t_ns: Any) -> Any:
        return self._inner.labels(t_ns)


def fc(mode: str, magnitude: float = 0.0, **kw: object) -> FaultCase:
    base = dict(fault_id=f"{mode}-1", target="imu0", quantity="gyro", mode=mode, magnitude=magnitude,
                onset_s=0.1, duration_s=0.1, seed=4)
    base.update(kw)
    return FaultCase(**base).validate()  # type: ignore[arg-type]


CASES = {
    "bias and noise": [fc("bias", 0.5, axes_mask=1), fc("noise", 10.0, fault_id="n", params={"std": 0.02},
                                                        onset_s=0.25, duration_s=0.05)],
    "scale ramp, vibration": [fc("scale", 1.2, profile="ramp", profile_time_s=0.05),
                              fc("vibration", 0.3, fault_id="v", params={"freq_hz": 40.0}, onset_s=0.3, duration_s=0.0)],
    "post faults": [fc("stuck"), fc("spike", 5.0, fault_id="p", onset_s=0.3, params={"samples": 2}),
                    fc("off", fault_id="o", onset_s=0.42, duration_s=0.01)],
    "delay line": [fc("delayed", 0.01, onset_s=0.2)],
    "temperature offset": [fc("temperature", 3.0, quantity="", params={"max_delta_degc": 1.0}, onset_s=0.2,
                              duration_s=0.0)],
}


def _chain(cfg: ChainConfig, faults: list[FaultCase], plain: bool) -> MeasurementChain:
    m = MeasurementFaults(faults, "imu0", "gyro", 3, 35.0)
    return MeasurementChain(cfg, FS_HZ, np.random.default_rng(7), _PlainFaults(m) if plain else m)


def _inputs(zeros: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1)
    t = np.arange(1, N + 1, dtype=np.int64) * DT_NS
    x = np.cumsum(rng.standard_normal((N, 3)), axis=0) * 0.01
    if zeros:  # exact zeros of both signs: where a sum's zero sign could differ between the two paths
        x[::3] = 0.0
        x[1::3] = -0.0
    return t, x, 25.0 + np.cumsum(rng.standard_normal(N)) * 0.01


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("chip", ["icm20689", "ideal"])
def test_the_fused_fault_path_gives_the_separate_fault_path_numbers_bit_for_bit(case, chip):
    cfg = load_chip("icm20689").gyro.chain if chip == "icm20689" else ChainConfig.ideal("gyro", 3)
    t, x, temp = _inputs(zeros=chip == "ideal")
    fused, plain = _chain(cfg, CASES[case], False), _chain(cfg, CASES[case], True)
    cuts = [0, 1, 700, 1600, 1601, 2400, 3300, N]
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        got = fused.run(x[a:b], t[a:b], temp[a:b])
        ref = plain.run(x[a:b], t[a:b], temp[a:b])
        assert got.clean.tobytes() == ref.clean.tobytes()
        assert got.faulted.tobytes() == ref.faulted.tobytes(), (case, a, b)
        assert np.array_equal(got.valid, ref.valid)
        assert np.array_equal(got.temp_offset_degc, ref.temp_offset_degc)
        assert got.labels.equals(ref.labels)


def test_a_batch_no_fault_touches_hands_back_the_clean_values_themselves():
    t, x, temp = _inputs(zeros=False)
    chain = _chain(load_chip("icm20689").gyro.chain, CASES["bias and noise"], False)
    before = chain.run(x[:700], t[:700], temp[:700])  # faults from 0.1 s = sample 800
    during = chain.run(x[700:1000], t[700:1000], temp[700:1000])
    assert before.faulted is before.clean
    assert during.faulted is not during.clean and not np.array_equal(during.faulted, during.clean)


def test_exact_zeros_outside_the_fault_windows_are_computed_by_the_fault_sums_and_keep_their_values():
    t, x, temp = _inputs(zeros=True)
    chain = _chain(ChainConfig.ideal("gyro", 3), CASES["bias and noise"], False)
    out = chain.run(x[:700], t[:700], temp[:700])
    assert out.faulted is not out.clean  # zeros are computed apart, not copied from the clean pass
    assert out.faulted.tobytes() == out.clean.tobytes()
