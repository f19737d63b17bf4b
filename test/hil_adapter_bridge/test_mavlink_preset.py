"""The launch file's MAVLink preset: merged into the nodes as documented, refusals name the field."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hil_adapter_bridge.errors import BridgeError
from hil_adapter_bridge.mavlink.preset import apply_preset, load_preset, main

ROOT = Path(__file__).resolve().parents[2]


def test_the_shipped_preset_is_the_px4_setup():
    doc = load_preset(ROOT / "config" / "launch" / "default.yaml")
    nodes = {n["name"]: n for n in doc["nodes"]}
    dyn = nodes["dynamics"]["parameters"]
    assert (dyn["rate_hz"], dyn["mode"], dyn["use_external_actuators"], dyn["lockstep_period_s"],
            dyn["lockstep_timeout_s"]) == (250.0, "lockstep", "true", 0.004, 1.0)
    assert yaml.safe_load(dyn["task"])["start"]["on_ground"] is True  # PX4 boots on the ground
    assert nodes["imu0"]["parameters"]["batch_size"] == 1 and nodes["imu0"]["parameters"]["seed"] == 11
    bridge = nodes["bridge"]
    assert (bridge["package"], bridge["executable"]) == ("hil_adapter_bridge", "bridge_node")
    assert bridge["parameters"]["mavlink_enabled"] and bridge["parameters"]["mavlink_rate_hz"] == 250.0
    assert bridge["parameters"]["mavlink_port"] == 4560 and bridge["parameters"]["mavlink_host"] == "127.0.0.1"
    assert "mavlink_px4" not in doc and "recorder" in nodes  # the rest of the graph is kept


def test_bad_presets_are_refused_naming_the_field():
    base = {"nodes": [{"package": "p", "executable": "e", "name": "a"}]}
    with pytest.raises(BridgeError, match="no 'mavlink_px4' section"):
        apply_preset(base)
    with pytest.raises(BridgeError, match=r"mavlink_px4.set.b: no node of that name \(allowed: \['a'\]\)"):
        apply_preset({**base, "mavlink_px4": {"set": {"b": {"x": 1}}}})
    with pytest.raises(BridgeError, match="unknown key"):
        apply_preset({**base, "mavlink_px4": {"replace": {}}})
    assert apply_preset({**base, "mavlink_px4": {"set": {"a": {"x": 1}}}})["nodes"][0]["parameters"] == {"x": 1}


def test_the_script_prints_a_launch_file(capsys, tmp_path):
    assert main([str(ROOT / "config" / "launch" / "default.yaml")]) == 0
    out = yaml.safe_load(capsys.readouterr().out)
    assert [n["name"] for n in out["nodes"]][-1] == "bridge"
    assert main([str(tmp_path / "missing.yaml")]) == 2
