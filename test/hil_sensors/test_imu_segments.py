"""The IMU's per-publish-sample reductions of chip-rate samples."""

from __future__ import annotations

import numpy as np

from hil_sensors.models.imu import _segment_any


def test_segment_any_marks_the_segments_holding_an_active_chip_sample_and_ignores_the_rest():
    rng = np.random.default_rng(2)
    for _ in range(300):
        f, m, n = int(rng.integers(0, 4)), int(rng.integers(0, 60)), int(rng.integers(0, 20))
        offsets = np.concatenate([[0], np.sort(rng.integers(0, m + 1, n))]).astype(np.int64)  # empty ones too
        active = rng.random((f, m)) < rng.random()
        got = _segment_any(active, offsets)
        want = np.array([[active[r, offsets[s]:offsets[s + 1]].any() for s in range(n)] for r in range(f)],
                        dtype=bool).reshape(f, n)
        assert np.array_equal(got, want)
