"""Reading a rosbag2 (MCAP or sqlite3) into memory: :func:`read_bag` -> :class:`BagData`.

An indexed, uncompressed-by-file MCAP bag (what :class:`~hil_campaigns.bag.writer.BagWriter`
writes) is read by :func:`~hil_campaigns.bag.storage_mcap.read_mcap_messages`; anything else, or
``engine='rosbags'``, by rosbags' ``Reader``. Messages come back per topic in log-time order as raw
CDR; :meth:`TopicData.table` decodes a fixed-layout topic in bulk (:class:`~hil_campaigns.bag.cdr.CdrLayout`).
A bag that cannot be read (a cut MCAP, bad metadata.yaml, an OSError) raises one ``CampaignError``
naming the path and pointing to ``hil bag repair``.
"""

from __future__ import annotations

import struct
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag2 import Reader
from rosbags.typesys.store import Typestore

from hil_campaigns.bag.cdr import layout_of
from hil_campaigns.bag.metadata import read_metadata
from hil_campaigns.bag.storage_mcap import McapUnsupported, read_mcap_messages
from hil_campaigns.bag.types import typestore as default_typestore
from hil_campaigns.errors import CampaignError
from hil_common.errors import HilError

__all__ = ["BagData", "TopicData", "read_bag"]


@dataclass
class TopicData:
    """All messages of one topic: log times ``t_ns (N,)`` and the raw CDR payloads."""

    topic: str
    msgtype: str
    t_ns: NDArray[np.int64]
    raw: list[bytes]

    def __len__(self) -> int:
        return len(self.raw)

    def messages(self, store: Typestore | None = None) -> list[Any]:
        """The payloads deserialised into rosbags message objects."""
        store = store or default_typestore()
        return [store.deserialize_cdr(r, self.msgtype) for r in self.raw]

    def table(self, store: Typestore | None = None) -> NDArray[np.void] | None:
        """Every numeric field as a structured array ``(N,)`` (dotted names, see :class:`CdrLayout`),
        decoded in bulk; None when the messages do not share one layout (varying strings/lengths)."""
        if not self.raw:
            return None
        store = store or default_typestore()
        layout = layout_of(self.msgtype, store.deserialize_cdr(self.raw[0], self.msgtype), store)
        if any(len(r) != layout.size for r in self.raw):
            return None
        buf = np.frombuffer(b"".join(self.raw), dtype=np.uint8).reshape(-1, layout.size)
        if not bool(np.all(layout.matches(buf))):
            return None
        return layout.decode(buf).copy()


@dataclass
class BagData:
    """The topics of a bag (``topic -> TopicData``), its custom metadata and storage id."""

    path: Path
    topics: dict[str, TopicData]
    custom_data: dict[str, str]
    storage: str

    def __getitem__(self, topic: str) -> TopicData:
        try:
            return self.topics[topic]
        except KeyError:
            raise CampaignError(f"topic {topic}: not in bag {self.path}; topics: {', '.join(self.topics)}") from None


def read_bag(path: str | Path, topics: Iterable[str] | None = None, *, engine: str = "auto") -> BagData:
    """Read a rosbag2 (MCAP or sqlite3) into memory, messages in log-time order per topic.

    ``engine``: ``auto`` (the fast MCAP reader for indexed MCAP files, else rosbags) or ``rosbags``.
    Raises ``CampaignError`` naming ``path`` when the bag cannot be read (rosbags' errors, a cut
    MCAP, an OSError are translated here).
    """
    if engine not in ("auto", "rosbags"):
        raise CampaignError(f"engine: {engine!r} is not one of auto, rosbags")
    path = Path(path)
    try:
        return _read_bag(path, topics, engine)
    except HilError:
        raise
    except Exception as exc:  # rosbags' ReaderError, a cut MCAP, a bad metadata.yaml, an OSError
        raise CampaignError(f"{path}: not a readable bag ({type(exc).__name__}: {exc}); "
                            "`hil bag repair` rebuilds the summary of a cut MCAP") from None


def _read_bag(path: Path, topics: Iterable[str] | None, engine: str) -> BagData:
    info = read_metadata(path)
    custom = {str(k): str(v) for k, v in (info.get("custom_data") or {}).items()}
    storage = str(info.get("storage_identifier", ""))
    wanted = None if topics is None else set(topics)
    files = [path / Path(f).name for f in info.get("relative_file_paths", [])]
    fast = None
    if engine == "auto" and storage == "mcap" and not info.get("compression_mode") and len(files) == 1:
        try:
            fast = read_mcap_messages(files[0], wanted)
        except (McapUnsupported, struct.error, IndexError, UnicodeDecodeError):
            fast = None
    if fast is not None:
        types, times, raws = fast
        out: dict[str, TopicData] = {}
        for topic, msgtype in types.items():
            t = np.asarray(times[topic], dtype=np.int64)
            order = np.argsort(t, kind="stable")
            raw = raws[topic]
            out[topic] = TopicData(topic, msgtype, t[order], [raw[i] for i in order.tolist()])
        return BagData(path, out, custom, storage)
    with Reader(path) as reader:
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        rtimes: dict[str, list[int]] = defaultdict(list)
        rraws: dict[str, list[bytes]] = defaultdict(list)
        rtypes = {c.topic: c.msgtype for c in conns}
        for conn, t, raw in reader.messages(connections=conns):
            rtimes[conn.topic].append(t)
            rraws[conn.topic].append(bytes(raw))
    out = {topic: TopicData(topic, msgtype, np.asarray(rtimes[topic], dtype=np.int64), rraws[topic])
           for topic, msgtype in rtypes.items()}
    return BagData(path, out, custom, storage)
