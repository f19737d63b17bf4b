"""Per-sample FaultLabel messages in bulk: same bytes as one by one, and a lossless round trip."""

from __future__ import annotations

import numpy as np
import pytest

from hil_campaigns.bag import BagWriter, blank, read_bag
from hil_campaigns.bag.types import typestore
from hil_campaigns.errors import CampaignError
from hil_campaigns.labels import LABEL_TYPE, encode_labels, read_labels, write_labels

STORE = typestore()


def _labels(n: int = 1_000):
    t = 1_000_000 * np.arange(n, dtype=np.int64) + 1_250_000_000
    active = np.zeros((3, n), dtype=bool)
    active[0, 100:400] = True
    active[1, 300:700] = True
    active[2, 650:651] = True  # a one-sample spike
    return t, ("f1-bias", "f2-noise", "f3-spike"), ("bias", "noise", "spike"), active


def test_bulk_labels_equal_messages_serialised_one_by_one():
    t, ids, modes, active = _labels()
    rows = {}
    for idx, payload in encode_labels(t, ids, modes, active, target="imu0", quantity="accel", frame_id="imu0"):
        for i, row in zip(idx, payload, strict=True):
            rows[int(i)] = row.tobytes()
    assert sorted(rows) == list(range(t.size))
    for i in (0, 100, 350, 650, 999):
        on = active[:, i]
        msg = blank(LABEL_TYPE, header=blank("std_msgs/msg/Header", stamp=blank(
            "builtin_interfaces/msg/Time", sec=int(t[i] // 10**9), nanosec=int(t[i] % 10**9)), frame_id="imu0"),
            t_ns=int(t[i]), target="imu0", quantity="accel",
            fault_ids=[f for f, a in zip(ids, on, strict=True) if a],
            modes=[m for m, a in zip(modes, on, strict=True) if a])
        assert bytes(STORE.serialize_cdr(msg, LABEL_TYPE)) == rows[i]


def test_labels_written_to_a_bag_read_back_as_the_same_matrix(tmp_path):
    t, ids, modes, active = _labels()
    with BagWriter(tmp_path / "bag") as bag:
        assert write_labels(bag, "/hil/imu0/label", t, ids, modes, active,
                            target="imu0", quantity="accel", frame_id="imu0") == t.size
    table = read_labels(read_bag(tmp_path / "bag")["/hil/imu0/label"])
    np.testing.assert_array_equal(table.t_ns, t)
    assert (table.target, table.quantity) == ("imu0", "accel")
    assert table.fault_ids == ids and table.modes == modes
    np.testing.assert_array_equal(table.active, active)
    assert not table.of("f9-unknown").any()


def test_a_healthy_stream_is_one_group_and_mismatched_modes_are_refused():
    t = np.arange(5, dtype=np.int64)
    groups = encode_labels(t, (), (), np.zeros((0, 5), bool), target="baro0", quantity="pressure", frame_id="baro0")
    assert len(groups) == 1 and groups[0][1].shape[0] == 5
    with pytest.raises(CampaignError, match="1 modes for 2 fault_ids"):
        encode_labels(t, ("a", "b"), ("bias",), np.zeros((2, 5), bool), target="x", quantity="", frame_id="")
