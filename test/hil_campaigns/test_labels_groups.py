"""encode_labels' grouping: samples grouped by active set, groups in the byte order of the packed sets."""

from __future__ import annotations

import numpy as np
import pytest

from hil_campaigns.labels import encode_labels


def _reference_groups(act: np.ndarray) -> list[np.ndarray]:
    """Groups by the distinct packed columns (np.unique over rows of bytes), indices ascending."""
    keys, inverse = np.unique(np.packbits(act, axis=0).T, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    return [np.flatnonzero(inverse == g) for g in range(keys.shape[0])]


@pytest.mark.parametrize("n_faults", [1, 3, 9, 40, 63, 64, 70])
@pytest.mark.parametrize("kind", ["runs", "scattered"])
def test_groups_are_the_distinct_active_sets_in_packed_byte_order(n_faults, kind):
    rng = np.random.default_rng(n_faults)
    n = 600
    if kind == "runs":  # the usual case: fault windows, few distinct sets
        act = np.zeros((n_faults, n), dtype=bool)
        for row in act:
            a = int(rng.integers(0, n))
            row[a:a + int(rng.integers(1, 200))] = True
    else:  # many distinct sets (past the few-groups path)
        act = rng.random((n_faults, n)) < 0.5
    t = np.arange(n, dtype=np.int64) * 1000
    ids = [f"f{i}" for i in range(n_faults)]
    groups = encode_labels(t, ids, ["bias"] * n_faults, act, target="imu0", quantity="imu", frame_id="imu0")
    ref = _reference_groups(act)
    assert len(groups) == len(ref)
    for (idx, payload), want in zip(groups, ref, strict=True):
        assert np.array_equal(idx, want)
        assert payload.shape[0] == want.size
        assert (act[:, idx] == act[:, idx[:1]]).all()  # one active set per group
