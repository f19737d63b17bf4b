"""The rosbags typestore of this project: ROS 2 Jazzy plus the hil_msgs interfaces.

rosbags ships the standard Jazzy message set; the project's own messages (``hil_msgs/msg/*``) are
parsed from their ``.msg`` files and registered on top, so bags can be written and read without
rclpy. The ``.msg`` directory is searched in this order: the ``msg_dir`` argument, the environment
variable ``HIL_MSGS_DIR``, ``share/hil_msgs/msg`` under every prefix of ``AMENT_PREFIX_PATH`` (the
definitions rclpy was built from), the workspace ``install/hil_msgs/share/hil_msgs/msg`` and the
source tree ``src/hil_msgs/msg``. The type hashes (RIHS01) rosbags computes for these definitions
equal the ones rosidl generates (a test checks against the installed ``.json`` files), so
rosbag2 tools accept the bags.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from hil_campaigns.errors import CampaignError

__all__ = ["HIL_MSGS_PACKAGE", "ensure_type", "find_msg_dir", "hil_msg_types", "make_typestore", "typestore"]

HIL_MSGS_PACKAGE = "hil_msgs"

_WORKSPACE = Path(__file__).resolve().parents[3]


def _candidates(msg_dir: str | os.PathLike[str] | None) -> list[Path]:
    out: list[Path] = []
    if msg_dir is not None:
        out.append(Path(msg_dir))
    env = os.environ.get("HIL_MSGS_DIR")
    if env:
        out.append(Path(env))
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            out.append(Path(prefix) / "share" / HIL_MSGS_PACKAGE / "msg")
    out.append(_WORKSPACE / "install" / HIL_MSGS_PACKAGE / "share" / HIL_MSGS_PACKAGE / "msg")
    out.append(_WORKSPACE / "src" / HIL_MSGS_PACKAGE / "msg")
    return out


def find_msg_dir(msg_dir: str | os.PathLike[str] | None = None) -> Path:
    """The first directory holding ``hil_msgs`` ``.msg`` files (search order in the module doc)."""
    tried = _candidates(msg_dir)
    if msg_dir is not None and not any(Path(msg_dir).glob("*.msg")):
        raise CampaignError(f"msg_dir: {msg_dir} holds no .msg files")
    for cand in tried:
        if cand.is_dir() and any(cand.glob("*.msg")):
            return cand
    raise CampaignError(
        "hil_msgs message definitions not found; tried: " + ", ".join(str(p) for p in tried)
        + " (set HIL_MSGS_DIR or source scripts/env.sh)"
    )


def hil_msg_types(msg_dir: str | os.PathLike[str] | None = None) -> dict[str, object]:
    """Parsed ``hil_msgs/msg/<Name>`` definitions (rosbags ``Typesdict``) from :func:`find_msg_dir`."""
    directory = find_msg_dir(msg_dir)
    types: dict[str, object] = {}
    for path in sorted(directory.glob("*.msg")):
        name = f"{HIL_MSGS_PACKAGE}/msg/{path.stem}"
        try:
            types.update(get_types_from_msg(path.read_text(encoding="utf-8"), name))
        except Exception as exc:  # rosbags raises its own parse errors; name the file
            raise CampaignError(f"{path}: cannot parse message definition: {exc}") from None
    return types


def make_typestore(msg_dir: str | os.PathLike[str] | None = None) -> Typestore:
    """A fresh Jazzy typestore with the hil_msgs types registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(hil_msg_types(msg_dir))  # type: ignore[arg-type]
    return store


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """The shared typestore (built once per process; see :func:`make_typestore`)."""
    return make_typestore()


def _share_msg_file(msgtype: str) -> Path | None:
    pkg, _, name = msgtype.partition("/msg/")
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        cand = Path(prefix) / "share" / pkg / "msg" / f"{name}.msg"
        if prefix and cand.is_file():
            return cand
    return None


def ensure_type(store: Typestore, msgtype: str) -> None:
    """Register ``msgtype`` (``pkg/msg/Name``) and the types it uses from ``share/<pkg>/msg`` on
    AMENT_PREFIX_PATH when the store does not know it yet (e.g. a third-party message)."""
    todo = [msgtype]
    found: dict[str, object] = {}
    while todo:
        name = todo.pop()
        if name in store.fielddefs or name in found:
            continue
        path = _share_msg_file(name)
        if path is None:
            raise CampaignError(f"msgtype: {name!r} is neither a Jazzy/hil_msgs type nor found in "
                             "share/<pkg>/msg on AMENT_PREFIX_PATH")
        parsed = get_types_from_msg(path.read_text(encoding="utf-8"), name)
        found.update(parsed)
        for _consts, fields in parsed.values():  # type: ignore[misc]
            for _fname, desc in fields:
                sub = desc[1][0] if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE) else desc
                if sub[0] == Nodetype.NAME:
                    todo.append(sub[1])
    if found:
        store.register(found)  # type: ignore[arg-type]
