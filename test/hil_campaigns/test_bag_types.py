"""The typestore: Jazzy plus every hil_msgs type with the hash rosidl generates."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hil_campaigns.bag.types import find_msg_dir, make_typestore, typestore
from hil_campaigns.errors import CampaignError

STORE = typestore()
ROOT = Path(__file__).resolve().parents[2]


def test_typestore_holds_every_hil_msgs_type_with_the_rosidl_hash():
    msg_dir = find_msg_dir()
    names = sorted(p.stem for p in msg_dir.glob("*.msg"))
    assert "VehicleState" in names and "FaultLabel" in names
    for name in names:
        msgtype = f"hil_msgs/msg/{name}"
        assert msgtype in STORE.fielddefs
        desc = msg_dir / f"{name}.json"
        if desc.is_file():  # the installed share/ has rosidl's type description with the hash
            hashes = json.loads(desc.read_text())["type_hashes"]
            expected = next(h["hash_string"] for h in hashes if h["type_name"] == msgtype)
            assert STORE.hash_rihs01(msgtype) == expected


def test_typestore_can_be_built_from_the_source_tree():
    store = make_typestore(ROOT / "src" / "hil_msgs" / "msg")
    assert "hil_msgs/msg/FaultCase" in store.fielddefs


def test_a_directory_without_msg_files_is_refused_by_name(tmp_path):
    with pytest.raises(CampaignError, match="holds no .msg files"):
        find_msg_dir(tmp_path)
