"""The YAML of a bag's metadata: ``metadata.yaml`` (rosbag2 bag format 9) and the QoS text of a channel.

Written with PyYAML's C emitter (a run's ``metadata.yaml`` in milliseconds; the pure-Python one
takes about a second). The run metadata (the campaign file text, the seed, the run parameters) is
rosbag2 ``custom_data``, which rosbags (``Writer.set_custom_data``) and rosbag2 (bag format >= 6)
both support; :func:`bag_custom_data` reads it back. No sidecar file is needed. :func:`read_metadata`
is the one reader of ``metadata.yaml``; :func:`single_mcap` the one lookup of a bag's MCAP file.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import yaml
from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import dump_qos_v9

from hil_campaigns.errors import CampaignError

__all__ = ["bag_custom_data", "dump_yaml", "qos_text", "read_metadata", "single_mcap"]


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


_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # the safe loader, libyaml's parser when present


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a rosbag2 directory's ``metadata.yaml``;
    ``CampaignError`` naming the path when there is none or it cannot be read."""
    meta_path = Path(path) / "metadata.yaml"
    if not meta_path.is_file():
        raise CampaignError(f"bag: {path} is not a rosbag2 directory (no metadata.yaml)")
    try:
        doc = yaml.load(meta_path.read_text(encoding="utf-8"), Loader=_Loader)  # noqa: S506 (a SafeLoader)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise CampaignError(f"bag: {meta_path}: not readable ({type(exc).__name__}: {exc})") from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise CampaignError(f"bag: {meta_path}: no rosbag2_bagfile_information mapping")
    return info


def bag_custom_data(path: str | Path) -> dict[str, str]:
    """The ``custom_data`` map of a rosbag2 directory's ``metadata.yaml`` (empty when absent)."""
    return {str(k): str(v) for k, v in (read_metadata(path).get("custom_data") or {}).items()}


def single_mcap(path: str | Path) -> Path:
    """The one ``.mcap`` file of the bag directory ``path`` (what BagWriter writes; repair and check
    handle one); ``CampaignError`` when there is none or more than one."""
    bag = Path(path)
    files = sorted(bag.glob("*.mcap")) if bag.is_dir() else []
    if not files:
        raise CampaignError(f"bag: {bag} is not a directory holding an .mcap file")
    if len(files) > 1:
        raise CampaignError(f"bag: {bag} holds {len(files)} .mcap files; one is handled")
    return files[0]
