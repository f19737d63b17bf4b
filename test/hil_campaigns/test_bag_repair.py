"""``hil bag repair``: a bag whose writer died (the MCAP cut anywhere, no metadata.yaml) is made whole."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from hil_campaigns.bag import BagWriter, read_bag
from hil_campaigns.bag.check import check_bag
from hil_campaigns.bag.writer import INCOMPLETE_KEY, repair_bag
from hil_campaigns.cli import main as hil_main

TOPIC = "/hil/imu0/temperature"


def _live_bag(tmp_path: Path, chunks: int = 4, per_chunk: int = 50) -> tuple[Path, list[int], list[int]]:
    """A bag left as a killed live writer leaves it: ``chunks`` flushed chunks and a buffered tail,
    never closed. Returns the directory and the file sizes after each chunk (and the chunk's last t)."""
    path = tmp_path / "live"
    bag = BagWriter(path, custom_data={"hil.seed": "7"}, flush_period_s=60.0).open()
    bag.add_topic(TOPIC, "sensor_msgs/msg/Temperature")
    msg = bag.store.types["sensor_msgs/msg/Temperature"]
    stamp = bag.store.types["builtin_interfaces/msg/Time"]
    header = bag.store.types["std_msgs/msg/Header"]
    (file,) = path.glob("*.mcap")
    sizes, ends = [], []
    for k in range(chunks + 1):
        for i in range(per_chunk):
            n = k * per_chunk + i
            bag.write(TOPIC, n * 1_000_000, msg(header=header(stamp=stamp(sec=0, nanosec=n * 1_000_000), frame_id="imu0"),
                                                temperature=20.0 + n, variance=0.0))
        if k < chunks:  # the last group stays in the buffer: what SIGKILL loses
            bag.flush()
            sizes.append(file.stat().st_size)
            ends.append((k + 1) * per_chunk)
    snapshot = tmp_path / "snapshot.mcap"
    shutil.copy(file, snapshot)  # the file as the OS holds it when the process is killed
    bag.abort()
    file.unlink()
    shutil.copy(snapshot, file)
    return path, sizes, ends


def test_a_killed_writers_bag_is_repaired_and_reads(tmp_path):
    path, sizes, ends = _live_bag(tmp_path)
    assert not (path / "metadata.yaml").exists()
    res = repair_bag(path)
    assert res.repaired and res.messages == ends[-1] == 200
    data = read_bag(path)
    np.testing.assert_array_equal(data[TOPIC].t_ns, np.arange(200) * 1_000_000)
    assert data.custom_data["hil.seed"] == "7"  # the custom data given at open survives the kill
    mark = json.loads(data.custom_data[INCOMPLETE_KEY])
    assert mark["t_reached_ns"] == 199_000_000 and "repaired" in mark["reason"]
    assert check_bag(path) == []  # metadata.yaml counts = the file's, order kept
    with (next(path.glob("*.mcap"))).open("rb") as fh:  # the reference reader, through the new summary
        reader = make_reader(fh)
        assert reader.get_summary().statistics.message_count == 200
        assert sum(1 for _ in reader.iter_messages()) == 200
    assert repair_bag(path).repaired is False  # a whole bag is left alone


@pytest.mark.parametrize("where", ["mid_chunk", "mid_index", "after_chunk"])
def test_a_file_cut_anywhere_keeps_every_whole_chunk(tmp_path, where):
    path, sizes, ends = _live_bag(tmp_path)
    file = next(path.glob("*.mcap"))
    raw = file.read_bytes()
    cut = {"mid_chunk": sizes[2] + 100, "mid_index": sizes[2] - 10, "after_chunk": sizes[2]}[where]
    file.write_bytes(raw[:cut])
    res = repair_bag(path)
    kept = ends[2]  # mid_chunk: the fourth chunk is dropped; mid_index: the third's index is rebuilt
    assert res.messages == kept
    data = read_bag(path)
    assert len(data[TOPIC]) == kept
    assert check_bag(path) == []


def test_the_cli_repairs_and_refuses_a_non_bag(tmp_path, capsys):
    path, _, _ = _live_bag(tmp_path)
    assert hil_main(["bag", "repair", str(path)]) == 0
    assert "200 messages kept" in capsys.readouterr().out
    assert hil_main(["bag", "check", str(path)]) == 0
    (tmp_path / "empty").mkdir()
    assert hil_main(["bag", "repair", str(tmp_path / "empty")]) == 2
    assert "not a directory holding an .mcap file" in capsys.readouterr().err
