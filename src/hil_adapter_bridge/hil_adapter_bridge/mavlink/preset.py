"""The MAVLink preset of a launch file: the ``mavlink_px4`` section merged into its ``nodes``.

A launch file's ``nodes`` list is what ``hil launch`` starts. Its optional ``mavlink_px4`` section
holds ``set`` (parameters per node name, merged over that node's) and ``add`` (nodes appended, e.g.
the bridge with MAVLink on). :func:`apply_preset` returns the merged launch document; run as a
script it prints it, so ``hil launch`` can start the PX4 graph:

    python -m hil_adapter_bridge.mavlink.preset config/launch/default.yaml > runs/px4.yaml
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path
from typing import Any

import yaml

from hil_adapter_bridge.errors import BridgeError

__all__ = ["PRESET_KEY", "apply_preset", "load_preset", "main"]

PRESET_KEY = "mavlink_px4"


def apply_preset(doc: dict[str, Any], key: str = PRESET_KEY) -> dict[str, Any]:
    """``doc`` with its preset ``key`` merged into ``nodes`` (the preset section itself removed)."""
    if not isinstance(doc, dict) or not isinstance(doc.get("nodes"), list):
        raise BridgeError("launch file: expected a mapping with a list 'nodes'")
    preset = doc.get(key)
    if not isinstance(preset, dict):
        raise BridgeError(f"launch file: no '{key}' section (a mapping with 'set' and/or 'add')")
    unknown = set(preset) - {"set", "add"}
    if unknown:
        raise BridgeError(f"launch file: {key}: unknown key(s) {sorted(unknown)}; allowed: set, add")
    out = {k: copy.deepcopy(v) for k, v in doc.items() if k != key}
    nodes = out["nodes"]
    by_name = {str(n.get("name", n.get("executable"))): n for n in nodes if isinstance(n, dict)}
    for name, params in (preset.get("set") or {}).items():
        if name not in by_name:
            raise BridgeError(f"launch file: {key}.set.{name}: no node of that name (allowed: {sorted(by_name)})")
        if not isinstance(params, dict):
            raise BridgeError(f"launch file: {key}.set.{name}: expected a mapping of parameter name to value")
        by_name[name]["parameters"] = {**(by_name[name].get("parameters") or {}), **params}
    add = preset.get("add") or []
    if not isinstance(add, list):
        raise BridgeError(f"launch file: {key}.add: expected a list of nodes")
    nodes += copy.deepcopy(add)
    return out


def load_preset(path: str | Path, key: str = PRESET_KEY) -> dict[str, Any]:
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise BridgeError(f"{path}: cannot read launch file: {exc}") from None
    return apply_preset(doc, key)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m hil_adapter_bridge.mavlink.preset LAUNCH_FILE > out.yaml", file=sys.stderr)
        return 2
    try:
        doc = load_preset(args[0])
    except BridgeError as exc:
        print(f"preset: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(yaml.safe_dump(doc, sort_keys=False))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
