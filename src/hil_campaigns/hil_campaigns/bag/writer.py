"""Writing a rosbag2: :class:`BagWriter` (MCAP by default, sqlite3 optional) with a bulk path.

MCAP goes through :class:`~hil_campaigns.bag.storage_mcap.McapStorage`, this module writing
``metadata.yaml`` (rosbag2 bag format 9) itself; sqlite3 goes through rosbags' own ``Writer``, one
row per message. The message definitions and RIHS01 type hashes come from the typestore, once per
process and type.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    MessageDefinition,
    MessageDefinitionFormat,
    Qos,
)
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys.store import Typestore

from hil_campaigns.bag.cdr import CdrLayout
from hil_campaigns.bag.metadata import dump_yaml, qos_text
from hil_campaigns.bag.qos import QOS_RELIABLE
from hil_campaigns.bag.storage_mcap import MSG_HDR_DTYPE, McapStorage
from hil_campaigns.bag.types import typestore as default_typestore
from hil_campaigns.errors import CampaignError

__all__ = ["STORAGES", "BagWriter"]

STORAGES = ("mcap", "sqlite3")

_TYPE_META: dict[tuple[int, str], tuple[Typestore, str, str]] = {}


def _type_meta(store: Typestore, msgtype: str) -> tuple[str, str]:
    """(message definition, RIHS01 hash) of ``msgtype``, computed once per process and typestore
    (the typestore is held by the entry, so its id is not reused); every run of a sweep writes the
    same twenty topics."""
    key = (id(store), msgtype)
    hit = _TYPE_META.get(key)
    if hit is None:
        msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
        hit = _TYPE_META[key] = (store, msgdef, store.hash_rihs01(msgtype))
    return hit[1], hit[2]


class BagWriter:
    """A rosbag2 writer (MCAP default, sqlite3 optional) with a bulk path for fixed-size messages.

    Use as a context manager. ``add_topic`` before writing; ``write`` takes a rosbags message
    object, ``write_raw`` serialised CDR, ``write_block`` N fixed-size CDR messages at once and
    ``write_fields`` encodes N messages from arrays with a :class:`CdrLayout` first. ``counts``
    holds the messages written per topic. An exception inside the ``with`` block aborts the bag.

    MCAP goes through :class:`McapStorage` with this class writing ``metadata.yaml`` (rosbag2 bag
    format 9) itself; sqlite3 goes through rosbags' ``Writer``.
    """

    VERSION = 9

    def __init__(self, path: str | Path, *, storage: str = "mcap", store: Typestore | None = None,
                 custom_data: Mapping[str, str] | None = None, compression: str | None = None,
                 chunk_bytes: int | None = None) -> None:
        if storage not in STORAGES:
            raise CampaignError(f"storage: {storage!r} is not one of {', '.join(STORAGES)}")
        if compression not in (None, "zstd"):
            raise CampaignError(f"compression: {compression!r} is not one of None, 'zstd'")
        self.path = Path(path)
        if self.path.exists():
            raise CampaignError(f"bag path: {self.path} exists already; choose a new directory")
        self.storage = storage
        self.store = store or default_typestore()
        self.compression = compression
        self._custom: dict[str, str] = {}
        for key, value in (custom_data or {}).items():
            self.set_custom_data(key, value)
        self._chunk_bytes = chunk_bytes
        self._conns: dict[str, Connection] = {}
        self._mcap: McapStorage | None = None
        self._sqlite: Writer | None = None
        self.counts: dict[str, int] = {}
        self._t_min = 2**63 - 1
        self._t_max = 0
        self._open = False

    def set_custom_data(self, key: str, value: str) -> None:
        """Store a string in the bag metadata (``custom_data``); possible until :meth:`close`."""
        if not isinstance(value, str):
            raise CampaignError(f"custom_data[{key!r}]: must be a string, got {type(value).__name__}")
        self._custom[str(key)] = value

    def open(self) -> BagWriter:
        if self.storage == "mcap":
            try:
                self.path.mkdir(mode=0o755, parents=True)
            except FileExistsError:
                raise CampaignError(f"bag path: {self.path} exists already; choose a new directory") from None
            mode = CompressionMode.STORAGE if self.compression else CompressionMode.NONE
            self._mcap = McapStorage(self.path, mode)
            if self._chunk_bytes:
                self._mcap.chunk_bytes = int(self._chunk_bytes)
        else:
            self._sqlite = Writer(self.path, version=self.VERSION, storage_plugin=StoragePlugin.SQLITE3)
            if self.compression:
                self._sqlite.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
            self._sqlite.open()
        self._open = True
        return self

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    @property
    def topics(self) -> dict[str, str]:
        """topic -> message type of the topics added so far."""
        return {t: c.msgtype for t, c in self._conns.items()}

    def add_topic(self, topic: str, msgtype: str, *, qos: Qos | Sequence[Qos] | None = QOS_RELIABLE,
                  msgdef: str | None = None, rihs01: str | None = None) -> None:
        """Declare a topic (idempotent for the same type); ``msgtype`` like ``sensor_msgs/msg/Imu``."""
        if not self._open:
            raise CampaignError("BagWriter: open the bag (with-block or open()) before add_topic")
        if topic in self._conns:
            if self._conns[topic].msgtype != msgtype:
                raise CampaignError(f"topic {topic}: already added as {self._conns[topic].msgtype}, not {msgtype}")
            return
        if (msgdef is None or rihs01 is None) and msgtype not in self.store.fielddefs:
            raise CampaignError(f"msgtype: {msgtype!r} is not in the typestore (Jazzy + hil_msgs)")
        profiles = [] if qos is None else ([qos] if isinstance(qos, Qos) else list(qos))
        if self._sqlite is not None:
            kwargs: dict[str, Any] = {"offered_qos_profiles": profiles}
            if msgdef is not None and rihs01 is not None:
                kwargs.update(msgdef=msgdef, rihs01=rihs01)
            else:
                kwargs["typestore"] = self.store
            self._conns[topic] = self._sqlite.add_connection(topic, msgtype, **kwargs)
        else:
            assert self._mcap is not None
            if msgdef is None or rihs01 is None:
                msgdef, rihs01 = _type_meta(self.store, msgtype)
            fmt = MessageDefinitionFormat.IDL if msgdef.startswith("=" * 80 + "\nIDL: ") else MessageDefinitionFormat.MSG
            conn = Connection(id=len(self._conns) + 1, topic=topic, msgtype=msgtype,
                              msgdef=MessageDefinition(fmt, msgdef), digest=rihs01, msgcount=0,
                              ext=ConnectionExtRosbag2(serialization_format="cdr", offered_qos_profiles=profiles),
                              owner=None)
            if msgtype not in self._mcap.schema_ids:
                self._mcap.add_msgtype(conn)
            self._mcap.add_connection(conn, qos_text(tuple(profiles)))
            self._conns[topic] = conn
        self.counts[topic] = 0

    def _conn(self, topic: str) -> Connection:
        try:
            return self._conns[topic]
        except KeyError:
            raise CampaignError(f"topic {topic}: not added; added topics: {', '.join(self._conns)}") from None

    def write(self, topic: str, t_ns: int, msg: object) -> None:
        """Serialise a rosbags message object with the typestore and write it."""
        conn = self._conn(topic)
        self.write_raw(topic, t_ns, self.store.serialize_cdr(msg, conn.msgtype))

    def write_raw(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        """Write one serialised (CDR) message with log time ``t_ns``."""
        conn = self._conn(topic)
        t = int(t_ns)
        if t < 0:
            raise CampaignError(f"write_raw({topic}): t_ns must be >= 0, got {t}")
        if self._mcap is not None:
            self._mcap.write(conn, t, data)
        else:
            assert self._sqlite is not None
            self._sqlite.write(conn, t, data)
        self._t_min, self._t_max = min(self._t_min, t), max(self._t_max, t)
        self.counts[topic] += 1

    def write_block(self, topic: str, t_ns: ArrayLike, payload: NDArray[np.uint8]) -> None:
        """Write N messages of S bytes each: ``payload (N, S)`` uint8, log times ``t_ns (N,)``."""
        conn = self._conn(topic)
        t = np.ascontiguousarray(t_ns, dtype=np.int64).reshape(-1)
        payload = np.ascontiguousarray(payload, dtype=np.uint8)
        if payload.ndim != 2 or payload.shape[0] != t.shape[0]:
            raise CampaignError(f"write_block({topic}): payload shape {payload.shape} for {t.shape[0]} stamps")
        if t.size == 0:
            return
        if t.min() < 0:
            raise CampaignError(f"write_block({topic}): t_ns must be >= 0")
        if self._mcap is not None:
            self._mcap.write_block(conn.id, t, payload)
        else:
            assert self._sqlite is not None
            for ti, row in zip(t.tolist(), payload, strict=True):
                self._sqlite.write(conn, ti, row.tobytes())
        self._t_min, self._t_max = min(self._t_min, int(t.min())), max(self._t_max, int(t.max()))
        self.counts[topic] += t.shape[0]

    def write_fields(self, topic: str, t_ns: ArrayLike, layout: CdrLayout,
                     values: Mapping[str, ArrayLike]) -> None:
        """Encode ``len(t_ns)`` messages with ``layout`` from ``values`` and write them as a block."""
        if layout.msgtype != self._conn(topic).msgtype:
            raise CampaignError(f"write_fields({topic}): layout is {layout.msgtype}, topic is {self._conn(topic).msgtype}")
        t = np.ascontiguousarray(t_ns, dtype=np.int64).reshape(-1)
        if not t.size:
            return
        if self._mcap is None:
            self.write_block(topic, t, layout.encode(values, n=t.shape[0]))
            return
        if t.min() < 0:
            raise CampaignError(f"write_fields({topic}): t_ns must be >= 0")
        rows, rec = layout.encode_records(values, t.shape[0], MSG_HDR_DTYPE)  # encoded in place
        self._mcap.write_rows(self._conn(topic).id, t, rows, rec)
        self._t_min, self._t_max = min(self._t_min, int(t.min())), max(self._t_max, int(t.max()))
        self.counts[topic] += t.shape[0]

    def flush(self) -> None:
        """Write what is buffered as chunks now (MCAP; sqlite3 writes at once anyway)."""
        if self._open and self._mcap is not None:
            self._mcap.flush()

    def _info(self) -> dict[str, Any]:
        total = sum(self.counts.values())
        start = self._t_min if total else 0
        duration = max(0, self._t_max - self._t_min) if total else 0
        name = f"{self.path.name}.mcap"
        return {
            "version": self.VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": total,
            "topics_with_message_count": [
                {"topic_metadata": {"name": c.topic, "type": c.msgtype, "serialization_format": "cdr",
                                    "offered_qos_profiles": dump_qos_v9(list(c.ext.offered_qos_profiles)),  # type: ignore[union-attr]
                                    "type_description_hash": c.digest},
                 "message_count": self.counts[c.topic]}
                for c in self._conns.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": total}],
            "custom_data": dict(self._custom) or None,
            "ros_distro": "jazzy",
        }

    def close(self) -> None:
        """Finish the bag: chunks, index, summary, ``metadata.yaml``."""
        if not self._open:
            return
        self._open = False
        if self._mcap is not None:
            info = self._info()
            self._mcap.close(self.VERSION, dump_yaml(info).strip())
            tmp = self.path / "metadata.yaml.tmp"
            tmp.write_text(dump_yaml({"rosbag2_bagfile_information": info}), encoding="utf-8")
            tmp.replace(self.path / "metadata.yaml")
        else:
            assert self._sqlite is not None
            for key, value in self._custom.items():
                self._sqlite.set_custom_data(key, value)
            self._sqlite.close()

    def abort(self) -> None:
        """Close without metadata (the bag is incomplete)."""
        if self._open:
            self._open = False
            if self._mcap is not None:
                self._mcap.abort()
            elif self._sqlite is not None:
                self._sqlite.abort()
