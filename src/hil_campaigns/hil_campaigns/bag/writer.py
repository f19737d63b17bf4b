"""Writing a rosbag2: :class:`BagWriter` (MCAP by default, sqlite3 optional) with a bulk path.

MCAP goes through :class:`~hil_campaigns.bag.storage_mcap.McapStorage`, this module writing
``metadata.yaml`` (rosbag2 bag format 9) itself; sqlite3 goes through rosbags' own ``Writer``, one
row per message. The message definitions and RIHS01 type hashes come from the typestore, once per
process and type.

The counts and times of ``metadata.yaml`` are those of the chunks in the file (the storage's, after
the last flush), so they equal the file's whatever interrupted the writer between a message and its
count; closing holds SIGINT/SIGTERM off until the bag is whole. A live writer (``flush_period_s``)
also puts the custom data known at open into the file at once (an MCAP metadata record
``hil.custom_data``), so :func:`repair_bag` can restore it in a bag whose writer was killed.
A run that stops early calls :meth:`BagWriter.mark_incomplete` (``custom_data['hil.incomplete']``,
JSON with the reason and the time reached); :func:`incomplete_mark` reads it back.
"""

from __future__ import annotations

import json
import signal
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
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
from hil_campaigns.bag.metadata import dump_yaml, qos_text, single_mcap
from hil_campaigns.bag.qos import QOS_RELIABLE
from hil_campaigns.bag.storage_mcap import (
    MSG_HDR_DTYPE,
    McapStorage,
    McapUnsupported,
    finish_scanned,
    scan_mcap,
)
from hil_campaigns.bag.types import typestore as default_typestore
from hil_campaigns.errors import CampaignError

__all__ = ["COMPRESSIONS", "INCOMPLETE_KEY", "STORAGES", "BagWriter", "RepairResult", "incomplete_mark", "repair_bag", "signals_held"]

STORAGES = ("mcap", "sqlite3")
COMPRESSIONS = ("zstd", "lz4")  # MCAP chunk compression (sqlite3: zstd per message, rosbags')
INCOMPLETE_KEY = "hil.incomplete"
EARLY_METADATA = "hil.custom_data"  # the MCAP metadata record of a live writer's custom data at open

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
    ``keep(topic)``, when given, chooses the topics recorded (a campaign's record profile): a topic it
    refuses is not added and writes to it are dropped (:meth:`records` says which are kept).
    ``compression``: MCAP chunk compression ``zstd`` or ``lz4`` (sqlite3: ``zstd`` per message).

    MCAP goes through :class:`McapStorage` with this class writing ``metadata.yaml`` (rosbag2 bag
    format 9) itself; sqlite3 goes through rosbags' ``Writer``.
    """

    VERSION = 9

    def __init__(self, path: str | Path, *, storage: str = "mcap", store: Typestore | None = None,
                 custom_data: Mapping[str, str] | None = None, compression: str | None = None,
                 chunk_bytes: int | None = None, flush_period_s: float | None = None,
                 flush_bytes: int | None = None, keep: Callable[[str], bool] | None = None) -> None:
        if storage not in STORAGES:
            raise CampaignError(f"storage: {storage!r} is not one of {', '.join(STORAGES)}")
        if compression is not None and compression not in COMPRESSIONS:
            raise CampaignError(f"compression: {compression!r} is not one of None, {', '.join(COMPRESSIONS)}")
        if storage == "sqlite3" and compression not in (None, "zstd"):
            raise CampaignError(f"compression: {compression!r} with sqlite3 storage; allowed there: None, zstd")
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
        if flush_period_s is not None and not 0.01 <= flush_period_s <= 3600:
            raise CampaignError(f"flush_period_s: {flush_period_s} outside 0.01..3600 s")
        if flush_bytes is not None and not 4096 <= flush_bytes <= 1 << 30:
            raise CampaignError(f"flush_bytes: {flush_bytes} outside 4096..{1 << 30}")
        self._flush_period_s = flush_period_s
        self._flush_bytes = flush_bytes
        self._conns: dict[str, Connection] = {}
        self._keep = keep
        self._dropped: set[str] = set()  # topics the keep filter refused
        self._mcap: McapStorage | None = None
        self._sqlite: Writer | None = None
        self.counts: dict[str, int] = {}
        self._t_max = 0  # the last log time written (the time reached of mark_incomplete)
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
            self._mcap = McapStorage(self.path, mode, codec=self.compression or "zstd")
            if self._chunk_bytes:
                self._mcap.chunk_bytes = int(self._chunk_bytes)
            if self._flush_bytes:
                self._mcap.flush_bytes = int(self._flush_bytes)
            if self._flush_period_s is not None:
                self._mcap.flush_period_s = float(self._flush_period_s)
                self._mcap.write_metadata(EARLY_METADATA, dict(self._custom))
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
        if self._keep is not None and not self._keep(topic):
            self._dropped.add(topic)
            return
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

    def records(self, topic: str) -> bool:
        """Whether messages written to ``topic`` go into the bag (False: the keep filter drops them)."""
        return topic not in self._dropped and (self._keep is None or self._keep(topic))

    def _conn(self, topic: str) -> Connection:
        try:
            return self._conns[topic]
        except KeyError:
            raise CampaignError(f"topic {topic}: not added; added topics: {', '.join(self._conns)}") from None

    def write(self, topic: str, t_ns: int, msg: object) -> None:
        """Serialise a rosbags message object with the typestore and write it."""
        if topic in self._dropped:
            return
        conn = self._conn(topic)
        self.write_raw(topic, t_ns, self.store.serialize_cdr(msg, conn.msgtype))

    def write_raw(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        """Write one serialised (CDR) message with log time ``t_ns``."""
        if topic in self._dropped:
            return
        conn = self._conn(topic)
        t = int(t_ns)
        if t < 0:
            raise CampaignError(f"write_raw({topic}): t_ns must be >= 0, got {t}")
        if self._mcap is not None:
            self._mcap.write(conn, t, data)
        else:
            assert self._sqlite is not None
            self._sqlite.write(conn, t, data)
        self._t_max = max(self._t_max, t)
        self.counts[topic] += 1

    def write_block(self, topic: str, t_ns: ArrayLike, payload: NDArray[np.uint8]) -> None:
        """Write N messages of S bytes each: ``payload (N, S)`` uint8, log times ``t_ns (N,)``."""
        if topic in self._dropped:
            return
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
        self._t_max = max(self._t_max, int(t.max()))
        self.counts[topic] += t.shape[0]

    def write_fields(self, topic: str, t_ns: ArrayLike, layout: CdrLayout,
                     values: Mapping[str, ArrayLike]) -> None:
        """Encode ``len(t_ns)`` messages with ``layout`` from ``values`` and write them as a block."""
        if topic in self._dropped:
            return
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
        self._t_max = max(self._t_max, int(t.max()))
        self.counts[topic] += t.shape[0]

    def flush(self) -> None:
        """Write what is buffered as chunks now (MCAP; sqlite3 writes at once anyway)."""
        if self._open and self._mcap is not None:
            self._mcap.flush()

    def file_counts(self) -> dict[str, int]:
        """Flush, then the messages per topic in the file (what metadata.yaml will count); updates
        ``counts`` to them (they differ only if a signal cut a write short of its count)."""
        if self._open and self._mcap is not None:
            self._mcap.flush()
            for c in self._conns.values():
                self.counts[c.topic] = self._mcap.counts.get(c.id, 0)
        return dict(self.counts)

    @contextmanager
    def grouped(self) -> Iterator[None]:
        """Write several blocks of one topic whose times interleave (one per layout, e.g. label groups)
        with no flush between them, so the flush that writes them orders them by log time."""
        if self._mcap is None:
            yield
            return
        self._mcap.hold += 1
        try:
            yield
        finally:
            self._mcap.hold -= 1

    def flush_due(self) -> bool:
        """Flush if ``flush_period_s`` of wall time has passed since the last flush (a live writer's
        timer calls this, so a quiet topic's last messages reach the file too); True when it did."""
        return bool(self._open and self._mcap is not None and self._mcap.flush_due())

    def mark_incomplete(self, reason: str, t_reached_ns: int | None = None) -> None:
        """Mark the bag as not finished: ``custom_data['hil.incomplete']`` = JSON ``{reason,
        t_reached_ns, t_reached_s}`` (the time reached: sim time of a run, last log time by default)."""
        t = int(t_reached_ns) if t_reached_ns is not None else (self._t_max if sum(self.counts.values()) else 0)
        self.set_custom_data(INCOMPLETE_KEY, _incomplete_json(reason, t))

    def _info(self) -> dict[str, Any]:
        """The metadata of the MCAP file as written so far (call after a flush: the chunks' counts)."""
        assert self._mcap is not None
        st = self._mcap
        topics = [(c.topic, c.msgtype, dump_qos_v9(list(c.ext.offered_qos_profiles)), c.digest,  # type: ignore[union-attr]
                   st.counts.get(c.id, 0)) for c in self._conns.values()]
        return _bag_info(st.path.name, topics, st.t_min, st.t_max, self._custom)

    def close(self) -> None:
        """Finish the bag: chunks, index, summary, ``metadata.yaml`` (SIGINT/SIGTERM held off meanwhile)."""
        if not self._open:
            return
        with signals_held():
            self.file_counts()  # MCAP: flushed; from here on the storage's counts are the file's
            self._open = False
            if self._mcap is not None:
                info = self._info()
                self._mcap.close(self.VERSION, dump_yaml(info).strip())
                _write_metadata_yaml(self.path, info)
            else:
                self._close_sqlite()

    def _close_sqlite(self) -> None:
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


@contextmanager
def signals_held() -> Iterator[None]:
    """Hold SIGINT/SIGTERM off (pthread_sigmask) while a bag is finished, so a second Ctrl-C cannot cut
    the summary or metadata.yaml short; they are delivered afterwards. A no-op off the main thread."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _bag_info(file: str, topics: Sequence[tuple[str, str, Any, str, int]], t_min: int, t_max: int,
              custom: Mapping[str, str]) -> dict[str, Any]:
    """rosbag2 bag format 9 metadata of one MCAP file (``file``: its name in the bag directory);
    ``topics``: (name, type, offered QoS (the metadata.yaml list), type hash, message count) each."""
    total = sum(t[4] for t in topics)
    start = t_min if total else 0
    duration = max(0, t_max - t_min) if total else 0
    return {
        "version": BagWriter.VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": total,
        "topics_with_message_count": [
            {"topic_metadata": {"name": topic, "type": msgtype, "serialization_format": "cdr",
                                "offered_qos_profiles": qos, "type_description_hash": digest},
             "message_count": count}
            for topic, msgtype, qos, digest, count in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file],
        "files": [{"path": file, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": total}],
        "custom_data": dict(custom) or None,
        "ros_distro": "jazzy",
    }


def _write_metadata_yaml(path: Path, info: Mapping[str, Any]) -> None:
    tmp = path / "metadata.yaml.tmp"
    tmp.write_text(dump_yaml({"rosbag2_bagfile_information": dict(info)}), encoding="utf-8")
    tmp.replace(path / "metadata.yaml")


def _incomplete_json(reason: str, t_reached_ns: int) -> str:
    """The ``hil.incomplete`` text: JSON ``{reason, t_reached_ns, t_reached_s}``."""
    return json.dumps({"reason": str(reason), "t_reached_ns": int(t_reached_ns),
                       "t_reached_s": round(int(t_reached_ns) * 1e-9, 9)}, sort_keys=True)


def incomplete_mark(custom_data: Mapping[str, str]) -> dict[str, Any] | None:
    """The ``hil.incomplete`` mark of a bag's custom data (reason, t_reached_ns, t_reached_s), or None."""
    text = custom_data.get(INCOMPLETE_KEY)
    if text is None:
        return None
    try:
        mark = json.loads(text)
    except ValueError:
        return {"reason": str(text), "t_reached_ns": None, "t_reached_s": None}
    return mark if isinstance(mark, dict) else {"reason": str(mark), "t_reached_ns": None, "t_reached_s": None}


@dataclass(frozen=True)
class RepairResult:
    """What :func:`repair_bag` did: ``repaired`` False when the bag was whole already."""

    path: Path
    repaired: bool
    messages: int
    counts: dict[str, int]
    cut_bytes: int  # bytes after the last whole record, dropped
    t_reached_ns: int


def repair_bag(path: str | Path, store: Typestore | None = None) -> RepairResult:
    """Make a bag whose writer died (SIGKILL, power, full disk) whole again, in place.

    The MCAP file is scanned record by record: every complete chunk (CRC checked) is kept, a cut-off
    tail is dropped, and the summary (schemas, channels, chunk indexes, statistics), the closing
    ``rosbag2`` metadata record and ``metadata.yaml`` are written from what the file holds. The
    custom data written at open (a live writer's ``hil.custom_data`` record) is restored and the bag
    is marked incomplete (``hil.incomplete``: the last log time, reason ``repaired``). A whole bag
    (footer present and metadata.yaml there) is left as it is.
    """
    bag = Path(path)
    file = single_mcap(bag)
    try:
        scan = scan_mcap(file)
    except McapUnsupported as exc:
        raise CampaignError(f"bag: {exc}") from None
    topic_of = {cid: ch[0] for cid, ch in scan.channels.items()}
    if scan.finished and (bag / "metadata.yaml").is_file():
        counts = {topic_of[c]: n for c, n in scan.counts.items() if c in topic_of}
        return RepairResult(bag, False, sum(counts.values()), counts, 0, scan.t_max if scan.counts else 0)
    store = store or default_typestore()
    custom = dict(scan.metadata.get(EARLY_METADATA, {}))
    total = sum(scan.counts.values())
    t_reached = scan.t_max if total else 0
    cut = scan.size - scan.good_end
    custom[INCOMPLETE_KEY] = _incomplete_json(
        f"repaired: the writer stopped without closing the bag ({cut} bytes after the last whole chunk dropped)",
        t_reached)
    topics = []
    for cid, (topic, sid, qos, _) in sorted(scan.channels.items()):
        msgtype = scan.schemas.get(sid, ("", b""))[0]
        digest = ""
        if msgtype in store.fielddefs:
            digest = _type_meta(store, msgtype)[1]
        qos_list = yaml.safe_load(qos) if qos else []
        topics.append((topic, msgtype, qos_list or [], digest, scan.counts.get(cid, 0)))
    info = _bag_info(file.name, topics, scan.t_min, scan.t_max, custom)
    finish_scanned(file, scan, dump_yaml(info).strip(), BagWriter.VERSION)
    _write_metadata_yaml(bag, info)
    counts = {t[0]: t[4] for t in topics}
    return RepairResult(bag, True, total, counts, cut, t_reached)
