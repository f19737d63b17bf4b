"""The YAML of a bag's metadata: ``metadata.yaml`` (rosbag2 bag format 9) and the QoS text of a channel.

Written with PyYAML's C emitter (a run's ``metadata.yaml`` in milliseconds; the pure-Python one
takes about a second). The run metadata (the campaign file text, the seed, the run parameters) is
rosbag2 ``custom_data``, which rosbags (``Writer.set_custom_data``) and rosbag2 (bag format >= 6)
both support; :func:`bag_custom_data` reads it back. No sidecar file is needed.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import yaml
from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import dump_qos_v9

from hil_campaigns.errors import CampaignError

__all__ = ["bag_custom_data", "dump_yaml", "qos_text"]


class _MetaDumper(yaml.CSafeDumper if hasattr(yaml, "CSafeDumper") else yaml.SafeDumper):  # type: ignore[misc]
    """PyYAML's C emitter: metadata.yaml of a run in milliseconds (the pure-Python one takes ~1 s)."""


def dump_yaml(data: Any) -> str:
    """Block-style YAML in key order, one line per scalar however long (the rosbag2 layout)."""
    return yaml.dump(data, Dumper=_MetaDumper, default_flow_style=False, sort_keys=False, allow_unicode=True,
                     width=1 << 16)


@functools.lru_cache(maxsize=256)
def qos_text(profiles: tuple[Qos, ...]) -> str:
    """The ``offered_qos_profiles`` YAML of an MCAP channel (the same text for the same profiles)."""
    return dump_yaml(dump_qos_v9(list(profiles))).strip() if profiles else ""


def bag_custom_data(path: str | Path) -> dict[str, str]:
    """The ``custom_data`` map of a rosbag2 directory's ``metadata.yaml`` (empty when absent)."""
    meta_path = Path(path) / "metadata.yaml"
    if not meta_path.is_file():
        raise CampaignError(f"bag: {path} is not a rosbag2 directory (no metadata.yaml)")
    info = (yaml.safe_load(meta_path.read_text(encoding="utf-8")) or {}).get("rosbag2_bagfile_information", {})
    return {str(k): str(v) for k, v in (info.get("custom_data") or {}).items()}
