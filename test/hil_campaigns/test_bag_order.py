"""Every topic's log times are non-decreasing through every bag the project writes (strict readers).

Checked in file order with the reference MCAP reader (mcap's StreamReader: the records of each chunk
as they lie in the file) and with the project's own ``hil bag check``. The offline bags of the
default campaign and of an intermittent-fault campaign had /hil/imu0/label and /hil/baro0/label
messages logged before the previous one (the label groups of a segment were laid out group after
group in a chunk; issue 16).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader

from hil_campaigns.bag import BagWriter, read_bag
from hil_campaigns.bag.check import check_bag
from hil_campaigns.bag.storage_mcap import topic_order_violations
from hil_campaigns.labels import read_labels, write_labels

ROOT = Path(__file__).resolve().parents[2]


def reference_violations(bag: Path) -> dict[str, int]:
    """topic -> messages whose log time is below the previous one on the topic, in file order."""
    (file,) = bag.glob("*.mcap")
    last: dict[int, int] = {}
    names: dict[int, str] = {}
    bad: dict[str, int] = {}
    with file.open("rb") as fh:
        for rec in StreamReader(fh, validate_crcs=True).records:
            if isinstance(rec, Channel):
                names[rec.id] = rec.topic
            elif isinstance(rec, Message):
                if rec.log_time < last.get(rec.channel_id, 0):
                    bad[names[rec.channel_id]] = bad.get(names[rec.channel_id], 0) + 1
                last[rec.channel_id] = rec.log_time
    return bad


def _labels(tmp_path: Path, flush_bytes: int | None = None) -> tuple[Path, np.ndarray, np.ndarray]:
    t = np.arange(2000, dtype=np.int64) * 1_000_000
    active = np.zeros((2, t.size), dtype=bool)
    active[0, 500:900] = True  # a fault in the middle of the block, another one intermittent
    active[1, 700:1500:3] = True
    path = tmp_path / "bag"
    with BagWriter(path, flush_bytes=flush_bytes) as bag:
        write_labels(bag, "/hil/imu0/label", t[:1000], ["f1", "f2"], ["bias", "intermittent"], active[:, :1000],
                     target="imu0", quantity="accel", frame_id="imu0")
        bag.flush()
        write_labels(bag, "/hil/imu0/label", t[1000:], ["f1", "f2"], ["bias", "intermittent"], active[:, 1000:],
                     target="imu0", quantity="accel", frame_id="imu0")
    return path, t, active


@pytest.mark.parametrize("flush_bytes", [None, 4096])  # 4096: size flushes fall inside a label write
def test_label_groups_are_written_in_log_time_order(tmp_path, flush_bytes):
    path, t, active = _labels(tmp_path, flush_bytes)
    assert reference_violations(path) == {}
    (file,) = path.glob("*.mcap")
    assert topic_order_violations(file) == {}
    assert check_bag(path) == []
    table = read_labels(read_bag(path)["/hil/imu0/label"])
    np.testing.assert_array_equal(table.t_ns, t)
    np.testing.assert_array_equal(table.of("f1"), active[0])
    np.testing.assert_array_equal(table.of("f2"), active[1])


def test_the_check_finds_a_topic_out_of_order(tmp_path):
    path = tmp_path / "bag"
    with BagWriter(path) as bag:
        bag.add_topic("/hil/x", "std_msgs/msg/String")
        bag.write("/hil/x", 2_000, bag.store.types["std_msgs/msg/String"](data="b"))
        bag.flush()  # a later chunk with an earlier time: the writer cannot reorder across flushes
        bag.write("/hil/x", 1_000, bag.store.types["std_msgs/msg/String"](data="a"))
    assert reference_violations(path) == {"/hil/x": 1}
    assert check_bag(path) == ["x.mcap: /hil/x: 1 messages logged before the previous one (first: 1000 ns after "
                               "2000 ns)".replace("x.mcap", "bag.mcap")]


@pytest.mark.parametrize("campaign", ["default", str(ROOT / "config/campaigns/modes/baro0_intermittent.yaml")])
def test_campaign_bags_pass_a_strict_order_check(tmp_path, campaign):
    from hil_campaigns.runner import run_campaign

    res = run_campaign(campaign, tmp_path)
    assert reference_violations(res.bag_path) == {}
    assert check_bag(res.bag_path) == []
    labels = [t for t in read_bag(res.bag_path).topics if t.endswith("/label")]
    assert labels  # the label topics are there and were checked
