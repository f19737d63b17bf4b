"""The MCAP storage of the bags: a chunk writer with a bulk block path, and a fast indexed reader.

Written from the MCAP specification. :class:`McapStorage` implements the rosbags storage-writer
protocol: message records of a fixed-size block are laid out with one numpy structured array
(:data:`MSG_HDR_DTYPE` in front of each payload), message indexes are numpy arrays, and chunks are
cut by time window, so writing costs a few ``memcpy`` per block instead of Python work per message.
The file has the layout rosbag2's MCAP plugin writes (chunks with message indexes, the ``rosbag2``
metadata record, summary with schemas, channels, chunk indexes and statistics, summary offsets).
:func:`read_mcap_messages` reads such a file back through its chunk indexes, about 20x faster than
rosbags' reader; whatever it does not handle it leaves to rosbags (:class:`McapUnsupported`).
"""

from __future__ import annotations

import math
import struct
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import numpy as np
from numpy.typing import NDArray
from rosbags.interfaces import Connection
from rosbags.rosbag2.enums import CompressionMode

try:  # zlib-ng's SIMD CRC-32 is ~6x zlib's on this machine; same values
    from zlib_ng.zlib_ng import crc32 as _crc32
except ImportError:  # pragma: no cover - zlib-ng is in src/hil_faults/requirements.txt
    from zlib import crc32 as _crc32

try:  # Python 3.14 has it in the standard library; rosbags depends on the backport before
    from compression import zstd  # type: ignore[import-not-found]
except ImportError:  # pragma: no cover - depends on the interpreter
    from backports import zstd  # type: ignore[no-redef]
import lz4.frame  # type: ignore[import-untyped]  # a rosbags dependency (its MCAP reader's lz4)

__all__ = ["MSG_HDR_DTYPE", "McapScan", "McapStorage", "McapUnsupported", "finish_scanned", "read_mcap_messages",
           "scan_mcap", "topic_order_violations"]

def _u16(v: int) -> bytes:
    return struct.pack("<H", v)


def _u32(v: int) -> bytes:
    return struct.pack("<I", v)


def _u64(v: int) -> bytes:
    return struct.pack("<Q", v)


def _str(s: str) -> bytes:
    b = s.encode()
    return _u32(len(b)) + b


def _record(op: int, body: bytes) -> bytes:
    return bytes((op,)) + _u64(len(body)) + body


# MCAP chunk compressions: name -> compress / decompress
_COMPRESSORS: dict[str, Callable[[bytes], bytes]] = {"zstd": zstd.compress, "lz4": lz4.frame.compress}
_DECOMPRESSORS: dict[str, Callable[[memoryview], bytes]] = {
    "zstd": zstd.decompress, "lz4": lambda b: lz4.frame.decompress(bytes(b))}

_MSG_HEADER = 31  # opcode 1 + length 8 + channel 2 + sequence 4 + log_time 8 + publish_time 8
MSG_HDR_DTYPE = np.dtype({
    "names": ["\0op", "\0len", "\0chan", "\0seq", "\0log", "\0pub"],  # names no message field has
    "formats": ["u1", "<u8", "<u2", "<u4", "<u8", "<u8"],
    "offsets": [0, 1, 9, 11, 15, 23],
    "itemsize": _MSG_HEADER,
})
_INDEX_DTYPE = np.dtype([("t", "<u8"), ("off", "<u8")])


@dataclass
class _Records:
    """Complete message records of one channel in log-time order: ``blob`` and their ``offs`` in it."""

    blob: bytes
    offs: NDArray[np.uint64]


def _merged(parts: list[tuple[int, NDArray[np.int64], NDArray[np.uint8] | list[bytes]]]
            ) -> tuple[int, NDArray[np.int64], _Records]:
    """Several parts of one channel whose log times interleave (e.g. the label groups of a segment: one
    block per active set) as one part of records in log-time order (stable: equal times keep part order)."""
    recs: list[bytes | memoryview] = []
    for cid, t, payload in parts:
        if isinstance(payload, np.ndarray):
            flat = memoryview(np.ascontiguousarray(payload)).cast("B")
            size = payload.shape[1]
            recs.extend(flat[i * size:(i + 1) * size] for i in range(payload.shape[0]))
        else:
            recs.extend(struct.pack("<BQHIQQ", 0x05, 22 + len(d), cid, 0, ti, ti) + d
                        for ti, d in zip(t.tolist(), payload, strict=True))
    t_all = np.concatenate([p[1] for p in parts])
    order = np.argsort(t_all, kind="stable")
    lens = np.fromiter((len(recs[i]) for i in order), dtype=np.uint64, count=order.size)
    offs = np.zeros(order.size, dtype=np.uint64)
    np.cumsum(lens[:-1], out=offs[1:])
    return parts[0][0], t_all[order], _Records(b"".join(recs[i] for i in order), offs)


@dataclass
class _Pending:
    """Messages of one channel waiting for a chunk: fixed blocks and single messages."""

    blocks: list[tuple[NDArray[np.int64], NDArray[np.uint8]]] = field(default_factory=list)  # t, record rows
    singles_t: list[int] = field(default_factory=list)
    singles: list[bytes] = field(default_factory=list)


class McapStorage:
    """MCAP storage plugin for the rosbags ``Writer`` with a bulk block path.

    Implements the rosbags storage-writer protocol (``add_msgtype``, ``add_connection``, ``write``,
    ``close``, ``abort``) plus :meth:`write_block`. Messages are buffered and written as chunks of
    about ``chunk_bytes`` (cut by time window); chunks carry a CRC32 and optional compression
    (``compression=CompressionMode.STORAGE``; ``codec`` ``zstd`` or ``lz4``, the LZ4 frame format the
    MCAP spec names).
    Within a chunk the records of each channel are in log-time order (several blocks of one channel
    are merged), and chunks of one flush are cut by time, so every channel's log times are
    non-decreasing through the file as long as each flush's messages are not older than the previous
    flush's on the same channel.

    Pending messages are written when they reach ``flush_bytes``, and, with ``flush_period_s`` set
    (a live recorder), when ``flush_period_s`` of wall time (``clock``: ``time.monotonic`` unless a test
    gives its own) has passed since the last flush: on the next write, or from :meth:`flush_due` called
    by a timer. Each flush ends with the file object flushed to the OS, so a process killed with
    SIGKILL loses at most the messages of the last period (or ``flush_bytes``);
    ``bag.writer.repair_bag`` makes such a file whole again.
    """

    CHUNK_BYTES = 4 << 20
    FLUSH_BYTES = 64 << 20

    def __init__(self, path: Path, compression: CompressionMode,
                 clock: Callable[[], float] = time.monotonic, codec: str = "zstd") -> None:
        if codec not in _COMPRESSORS:
            raise ValueError(f"codec: {codec!r} is not one of {', '.join(_COMPRESSORS)}")
        file = path / f"{path.name}.mcap"
        self._set_up(file, file.open("xb"), compression, clock, codec)
        self.bio.write(b"\x89MCAP0\r\n")
        self.bio.write(_record(0x01, _str("ros2") + _str("hil_campaigns.bag")))

    def _set_up(self, file: Path, bio: BinaryIO, compression: CompressionMode,
                clock: Callable[[], float] = time.monotonic, codec: str = "zstd") -> None:
        """The state of an empty storage writing to ``bio`` (``file``), shared by :meth:`__init__` and
        :meth:`reopen_scanned`."""
        self.path = file
        self.clock = clock  # seconds, for flush_period_s
        self.bio = bio
        self.compression: str = codec if compression == CompressionMode.STORAGE else ""
        self.chunk_bytes = self.CHUNK_BYTES
        self.flush_bytes = self.FLUSH_BYTES
        self.flush_period_s: float | None = None
        self.hold = 0  # > 0: no flush by size or period (a writer's group of blocks of one channel)
        self._last_flush = clock()
        self.metadata_index: list[bytes] = []  # metadata index bodies of the data section's metadata records
        self.schemas: list[bytes] = []  # schema record bodies
        self.schema_ids: dict[str, int] = {}
        self.channels: list[bytes] = []  # channel record bodies
        self.pending: dict[int, _Pending] = defaultdict(_Pending)
        self.pending_bytes = 0
        self.chunk_index: list[bytes] = []
        self.counts: dict[int, int] = {}
        self.t_min = 2**64 - 1
        self.t_max = 0

    @classmethod
    def reopen_scanned(cls, file: Path, scan: McapScan) -> McapStorage:
        """A storage appending to ``file`` at ``scan.good_end`` (the rest cut off) with the schemas,
        channels, chunks, counts and metadata records :func:`scan_mcap` found in it."""
        st = cls.__new__(cls)
        st._set_up(file, file.open("r+b"), CompressionMode.NONE)
        st.bio.seek(scan.good_end)
        st.bio.truncate()
        st.schemas = [body for _, (_, body) in sorted(scan.schemas.items())]
        st.schema_ids = {name: sid for sid, (name, _) in scan.schemas.items()}
        st.channels = [ch[3] for _, ch in sorted(scan.channels.items())]
        st.chunk_index = list(scan.chunk_index)
        st.counts = dict(scan.counts)
        st.t_min, st.t_max = scan.t_min, scan.t_max
        st.metadata_index = list(scan.metadata_index)
        return st

    # the rosbags storage-writer protocol, plus the bulk block path
    def add_msgtype(self, connection: Connection) -> None:
        sid = len(self.schemas) + 1
        encoding = "ros2msg" if connection.msgdef.format.name == "MSG" else "ros2idl"
        body = _u16(sid) + _str(connection.msgtype) + _str(encoding) + _str(connection.msgdef.data)
        self.schemas.append(body)
        self.schema_ids[connection.msgtype] = sid
        self.bio.write(_record(0x03, body))

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        meta = _str("offered_qos_profiles") + _str(offered_qos_profiles)
        body = (_u16(connection.id) + _u16(self.schema_ids[connection.msgtype]) + _str(connection.topic)
                + _str(connection.ext.serialization_format) + _u32(len(meta)) + meta)  # type: ignore[union-attr]
        self.channels.append(body)
        self.counts[connection.id] = 0
        self.bio.write(_record(0x04, body))

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        pend = self.pending[connection.id]
        t, payload = int(timestamp), bytes(data)  # both made first: a signal between the two appends below
        pend.singles_t.append(t)                  # would leave the lists unequal (flush drops such a tail)
        pend.singles.append(payload)
        self.pending_bytes += _MSG_HEADER + len(data)
        if not self.hold and (self.pending_bytes >= self.flush_bytes or self._period_over()):
            self.flush()

    def write_block(self, cid: int, t_ns: NDArray[np.int64], payload: NDArray[np.uint8]) -> None:
        """Queue ``payload (N, S)`` (N messages of S bytes) with log times ``t_ns (N,)``."""
        n, size = payload.shape
        rows = np.empty((n, _MSG_HEADER + size), dtype=np.uint8)
        rows[:, _MSG_HEADER:] = payload
        rec = rows.view(np.dtype({"names": list(MSG_HDR_DTYPE.names or ()),
                                  "formats": [MSG_HDR_DTYPE.fields[k][0] for k in MSG_HDR_DTYPE.names or ()],
                                  "offsets": [MSG_HDR_DTYPE.fields[k][1] for k in MSG_HDR_DTYPE.names or ()],
                                  "itemsize": _MSG_HEADER + size})).reshape(n)
        self.write_rows(cid, t_ns, rows, rec)

    def write_rows(self, cid: int, t_ns: NDArray[np.int64], rows: NDArray[np.uint8], rec: NDArray[np.void]) -> None:
        """Queue message records ``rows (N, 31 + S)`` whose payload is in place; ``rec`` views them with
        the record header fields (of :data:`MSG_HDR_DTYPE`), which are filled here."""
        rec["\0op"] = 0x05
        rec["\0len"] = rows.shape[1] - 9
        rec["\0chan"] = cid
        rec["\0seq"] = 0
        rec["\0log"] = t_ns
        rec["\0pub"] = t_ns
        self.pending[cid].blocks.append((t_ns, rows))
        self.pending_bytes += rows.nbytes
        if not self.hold and (self.pending_bytes >= self.flush_bytes or self._period_over()):
            self.flush()

    def _period_over(self) -> bool:
        return self.flush_period_s is not None and self.clock() - self._last_flush >= self.flush_period_s

    def flush_due(self) -> bool:
        """Flush when ``flush_period_s`` has passed since the last flush; True when it did."""
        if self.pending_bytes and not self.hold and self._period_over():
            self.flush()
            return True
        return False

    def write_metadata(self, name: str, values: dict[str, str]) -> None:
        """An MCAP metadata record ``name`` in the data section now (outside chunks; pending messages are
        flushed first so the record stays between chunks), indexed in the summary."""
        self.flush()
        start = self.bio.tell()
        entries = b"".join(_str(k) + _str(v) for k, v in values.items())
        self.bio.write(_record(0x0C, _str(name) + _u32(len(entries)) + entries))
        self.metadata_index.append(_u64(start) + _u64(self.bio.tell() - start) + _str(name))
        self.bio.flush()

    # cutting pending messages into chunks
    def flush(self) -> None:
        """Write everything pending as chunks of about ``chunk_bytes`` each, cut by time, and hand the
        bytes to the OS (``flush`` of the file object)."""
        self._last_flush = self.clock()
        if not self.pending_bytes:
            return
        groups: list[tuple[int, NDArray[np.int64], NDArray[np.uint8] | list[bytes]]] = []
        for cid, pend in self.pending.items():
            for t, payload in pend.blocks:
                if t.size > 1 and np.any(np.diff(t) < 0):
                    order = np.argsort(t, kind="stable")
                    t, payload = t[order], payload[order]
                groups.append((cid, t, payload))
            if pend.singles:
                n = min(len(pend.singles_t), len(pend.singles))  # a message half-appended when a signal hit
                del pend.singles_t[n:], pend.singles[n:]
                t = np.asarray(pend.singles_t, dtype=np.int64)
                if t.size > 1 and bool(np.any(t[1:] < t[:-1])):
                    order = np.argsort(t, kind="stable")
                    groups.append((cid, t[order], [pend.singles[i] for i in order]))
                else:
                    groups.append((cid, t, pend.singles))
        t_lo = min(int(g[1][0]) for g in groups if g[1].size)
        t_hi = max(int(g[1][-1]) for g in groups if g[1].size)
        n_chunks = max(1, math.ceil(self.pending_bytes / self.chunk_bytes))
        span = t_hi + 1 - t_lo  # integer edges: wall-clock stamps (~1.8e18 ns) do not fit a float64
        edges = np.array([t_lo + span * k // n_chunks for k in range(n_chunks + 1)], dtype=np.int64)
        cuts = [np.searchsorted(g[1], edges, side="left") for g in groups]
        for k in range(n_chunks):
            parts = [(g[0], g[1][c[k]:c[k + 1]], g[2][c[k]:c[k + 1]]) for g, c in zip(groups, cuts, strict=True)
                     if c[k + 1] > c[k]]
            if parts:
                self._write_chunk(parts)
        self.pending.clear()
        self.pending_bytes = 0
        self.bio.flush()

    def _write_chunk(self, parts: list[tuple[int, NDArray[np.int64], NDArray[np.uint8] | list[bytes]]]) -> None:
        by_cid: dict[int, list[tuple[int, NDArray[np.int64], NDArray[np.uint8] | list[bytes]]]] = defaultdict(list)
        for part in parts:
            by_cid[part[0]].append(part)
        ordered: list[tuple[int, NDArray[np.int64], NDArray[np.uint8] | list[bytes] | _Records]] = []
        for group in by_cid.values():  # a channel's records in log-time order (strict readers check it)
            t_all = np.concatenate([p[1] for p in group]) if len(group) > 1 else group[0][1]
            if len(group) > 1 and bool(np.any(t_all[1:] < t_all[:-1])):
                ordered.append(_merged(group))
            else:
                ordered.extend(group)
        blobs: list[bytes | NDArray[np.uint8]] = []
        index: dict[int, list[tuple[NDArray[np.int64], NDArray[np.uint64]]]] = defaultdict(list)
        pos = 0
        for cid, t, payload in ordered:
            n = t.shape[0]
            if isinstance(payload, _Records):  # complete records, merged in log-time order
                blobs.append(payload.blob)
                offsets = pos + payload.offs
                pos += len(payload.blob)
            elif isinstance(payload, np.ndarray):  # record rows, headers filled
                rec_size = payload.shape[1]
                blobs.append(payload)
                offsets = pos + np.arange(n, dtype=np.uint64) * np.uint64(rec_size)
                pos += n * rec_size
            else:
                offs = np.empty(n, dtype=np.uint64)
                for i, (ti, data) in enumerate(zip(t.tolist(), payload, strict=True)):
                    rec = struct.pack("<BQHIQQ", 0x05, 22 + len(data), cid, 0, ti, ti) + data
                    blobs.append(rec)
                    offs[i] = pos
                    pos += len(rec)
                offsets = offs
            index[cid].append((t, offsets))
            self.counts[cid] += n
        size_records = pos
        crc = 0
        for blob in blobs:
            crc = _crc32(blob, crc)
        if self.compression:
            blobs = [_COMPRESSORS[self.compression](b"".join(bytes(b) for b in blobs))]
        size_stored = sum(len(b) if isinstance(b, bytes) else b.nbytes for b in blobs)
        t_start = min(int(p[1][0]) for p in parts)
        t_end = max(int(p[1][-1]) for p in parts)
        self.t_min = min(self.t_min, t_start)
        self.t_max = max(self.t_max, t_end)
        chunk_start = self.bio.tell()
        body = (_u64(t_start) + _u64(t_end) + _u64(size_records) + _u32(crc)
                + _str(self.compression) + _u64(size_stored))
        self.bio.write(bytes((0x06,)) + _u64(len(body) + size_stored) + body)
        for blob in blobs:
            self.bio.write(blob)
        chunk_len = self.bio.tell() - chunk_start
        index_offsets: list[tuple[int, int]] = []
        for cid in sorted(index):
            ts = np.concatenate([x[0] for x in index[cid]])
            offs = np.concatenate([x[1] for x in index[cid]])
            entries = np.empty(ts.shape[0], dtype=_INDEX_DTYPE)  # in log-time order: the records are (above)
            entries["t"] = ts
            entries["off"] = offs
            index_offsets.append((cid, self.bio.tell()))
            raw = entries.tobytes()
            self.bio.write(_record(0x07, _u16(cid) + _u32(len(raw)) + raw))
        index_len = self.bio.tell() - chunk_start - chunk_len
        offsets_map = b"".join(_u16(c) + _u64(o) for c, o in index_offsets)
        self.chunk_index.append(
            _u64(t_start) + _u64(t_end) + _u64(chunk_start) + _u64(chunk_len) + _u32(len(offsets_map))
            + offsets_map + _u64(index_len) + _str(self.compression) + _u64(size_stored)
            + _u64(size_records)
        )

    # data end, summary and footer
    def close(self, version: int, metadata: str) -> None:
        _ = version
        self.flush()
        bio = self.bio
        meta_start = bio.tell()
        meta = _str("serialized_metadata") + _str(metadata)
        bio.write(_record(0x0C, _str("rosbag2") + _u32(len(meta)) + meta))
        meta_end = bio.tell()
        bio.write(_record(0x0F, _u32(0)))  # data end, no data-section CRC
        summary_start = bio.tell()
        for body in self.schemas:
            bio.write(_record(0x03, body))
        channel_start = bio.tell()
        for body in self.channels:
            bio.write(_record(0x04, body))
        chunk_start = bio.tell()
        for body in self.chunk_index:
            bio.write(_record(0x08, body))
        meta_index_start = bio.tell()
        for body in self.metadata_index:
            bio.write(_record(0x0D, body))
        bio.write(_record(0x0D, _u64(meta_start) + _u64(meta_end - meta_start) + _str("rosbag2")))
        stats_start = bio.tell()
        counts = b"".join(_u16(c) + _u64(n) for c, n in sorted(self.counts.items()))
        total = sum(self.counts.values())
        bio.write(_record(0x0B, _u64(total) + _u16(len(self.schemas)) + _u32(len(self.channels))
                          + _u32(0) + _u32(1 + len(self.metadata_index)) + _u32(len(self.chunk_index))
                          + _u64(self.t_min if total else 0) + _u64(self.t_max if total else 0)
                          + _u32(len(counts)) + counts))
        offsets_start = bio.tell()
        groups = [(0x03, summary_start, channel_start), (0x04, channel_start, chunk_start),
                  (0x08, chunk_start, meta_index_start), (0x0D, meta_index_start, stats_start),
                  (0x0B, stats_start, offsets_start)]
        for op, start, end in groups:
            if end > start:
                bio.write(_record(0x0E, bytes((op,)) + _u64(start) + _u64(end - start)))
        bio.write(_record(0x02, _u64(summary_start) + _u64(offsets_start) + _u32(0)))
        bio.write(b"\x89MCAP0\r\n")
        bio.close()

    def abort(self) -> None:
        self.bio.close()


class McapUnsupported(Exception):
    """An MCAP feature the fast reader leaves to rosbags."""


# reading: one record walker (:func:`_records`) and one chunk decoder (:func:`_chunk`) serve the
# reader, the scan and the order check
_MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, body length
# the head of a record in a chunk read as a message: opcode, body length, channel id, (sequence), log
# time. Every record a chunk may hold (schema, channel, message) has a body at least this long.
_MESSAGE_HEAD = struct.Struct("<BQH4xQ")


def _records(buf: bytes, pos: int, end: int, head: struct.Struct = _RECORD_HEAD
             ) -> Iterator[tuple[tuple[int, ...], int]]:
    """``(head fields, record end)`` of the records lying one after the other in ``buf`` from ``pos``, as
    long as a record's opcode and length fit before ``end``; the body starts at ``record end - length``.
    ``head`` unpacks the start of each record: opcode and body length first (:data:`_RECORD_HEAD`), or
    more (:data:`_MESSAGE_HEAD`: one unpack per message on the reader's hot path). A record end past
    ``end`` (a record cut off) is yielded as it is: the caller decides what that means."""
    unpack = head.unpack_from
    while pos + 9 <= end:
        fields = unpack(buf, pos)
        pos += 9 + fields[1]
        yield fields, pos


@dataclass(frozen=True)
class _Chunk:
    """A chunk record's fields and its records, uncompressed: ``data[start:stop]`` (``data`` is the file
    itself when the records are stored uncompressed, so nothing is copied)."""

    t_start: int
    t_end: int
    size_records: int  # uncompressed, as the chunk says
    crc: int
    compression: str
    size_stored: int
    stored_end: int  # where the stored records end in the file
    data: bytes
    start: int
    stop: int


def _chunk(buf: bytes, body: int) -> _Chunk:
    """The chunk whose record body starts at ``body`` in ``buf`` (the file), its records decompressed;
    sizes and CRC are not checked here (:func:`_scan_chunk` does). McapUnsupported for a compression
    other than none, zstd or lz4."""
    t_start, t_end, usize, crc, clen = struct.unpack_from("<QQQII", buf, body)
    comp = buf[body + 32:body + 32 + clen].decode()
    (stored,) = struct.unpack_from("<Q", buf, body + 32 + clen)
    rec0 = body + 40 + clen
    if comp == "":
        data, start, stop = buf, rec0, rec0 + stored
    elif comp in _DECOMPRESSORS:
        data = _DECOMPRESSORS[comp](memoryview(buf)[rec0:rec0 + stored])
        start, stop = 0, len(data)
    else:
        raise McapUnsupported(f"chunk compression {comp!r}")
    return _Chunk(t_start, t_end, usize, crc, comp, stored, rec0 + stored, data, start, stop)


def read_mcap_messages(file: Path, wanted: set[str] | None) -> tuple[dict[str, str], dict[str, list[int]],
                                                                  dict[str, list[bytes]]] | None:
    """Messages of an indexed MCAP file (chunk indexes in the summary), in file order per topic.

    A plain loop over the records of each chunk (``struct.unpack_from``), about 20x faster than
    rosbags' reader; None when the file has no summary/chunk index, so the caller falls back.
    """
    buf = file.read_bytes()
    if buf[:8] != _MAGIC or buf[-8:] != _MAGIC or len(buf) < 45:
        return None
    foot = len(buf) - 8 - 29
    if buf[foot] != 0x02:
        return None
    (summary_start,) = struct.unpack_from("<Q", buf, foot + 9)
    if not summary_start:
        return None
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, int]] = {}
    chunks: list[int] = []
    for (op, length), end in _records(buf, summary_start, foot):
        body = end - length
        if op == 0x03:
            (sid,) = struct.unpack_from("<H", buf, body)
            (n,) = struct.unpack_from("<I", buf, body + 2)
            schemas[sid] = buf[body + 6:body + 6 + n].decode()
        elif op == 0x04:
            cid, sid = struct.unpack_from("<HH", buf, body)
            (n,) = struct.unpack_from("<I", buf, body + 4)
            channels[cid] = (buf[body + 8:body + 8 + n].decode(), sid)
        elif op == 0x08:
            (chunk_start,) = struct.unpack_from("<Q", buf, body + 16)
            chunks.append(chunk_start)
    if not chunks:
        return None
    types: dict[str, str] = {}
    keep: dict[int, str] = {}
    for cid, (topic, sid) in channels.items():
        if wanted is None or topic in wanted:
            types[topic] = schemas.get(sid, "")
            keep[cid] = topic
    times: dict[str, list[int]] = {t: [] for t in types}
    raws: dict[str, list[bytes]] = {t: [] for t in types}
    for chunk_start in chunks:
        if buf[chunk_start] != 0x06:
            raise McapUnsupported("chunk index does not point at a chunk")
        ch = _chunk(buf, chunk_start + 9)
        records = ch.data  # bytes: a slice is the payload, copied once
        for (op, length, cid, log_time), end in _records(records, ch.start, ch.stop, _MESSAGE_HEAD):
            if op == 0x05 and cid in keep:
                topic = keep[cid]
                times[topic].append(log_time)
                raws[topic].append(records[end - length + 22:end])
    return types, times, raws


@dataclass
class McapScan:
    """What :func:`scan_mcap` found in a file, record by record (the state to finish it)."""

    schemas: dict[int, tuple[str, bytes]]  # id -> (name, record body)
    channels: dict[int, tuple[str, int, str, bytes]]  # id -> (topic, schema id, offered_qos_profiles, body)
    chunk_index: list[bytes]
    counts: dict[int, int]
    t_min: int
    t_max: int
    metadata: dict[str, dict[str, str]]
    metadata_index: list[bytes]
    good_end: int  # the file is whole up to here
    tail_index: bytes  # message index records to append at good_end for the last chunk (its own were cut)
    tail_chunk: bytes  # its chunk index body without the index length (added when written)
    finished: bool  # data end, summary and footer present
    size: int
    # channel id -> (messages logged before the previous one of the channel in file order, the first
    # offender's predecessor time, its time); over the whole chunks
    order: dict[int, tuple[int, int, int]] = field(default_factory=dict)

    def order_violations(self) -> dict[str, tuple[int, int, int]]:
        """:attr:`order` by topic name (the channel id's string for a channel the scan did not see)."""
        out: dict[str, tuple[int, int, int]] = {}
        for cid, (n, prev, t) in sorted(self.order.items()):
            topic = self.channels[cid][0] if cid in self.channels else str(cid)
            n0, p0, t0 = out.get(topic, (0, prev, t))
            out[topic] = (n0 + n, p0, t0)
        return out


def _has_footer(buf: bytes) -> bool:
    return len(buf) >= 45 and buf[-8:] == _MAGIC and buf[len(buf) - 37] == 0x02


def _map(buf: bytes, pos: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    end, pos, out = pos + 4 + n, pos + 4, {}
    while pos < end:
        (kl,) = struct.unpack_from("<I", buf, pos)
        key = buf[pos + 4:pos + 4 + kl].decode()
        pos += 4 + kl
        (vl,) = struct.unpack_from("<I", buf, pos)
        out[key] = buf[pos + 4:pos + 4 + vl].decode()
        pos += 4 + vl
    return out, end


def scan_mcap(file: Path) -> McapScan:
    """Scan an MCAP file record by record (no summary needed): schemas, channels, complete chunks
    (CRC checked) with their message counts and times, and each channel's log-time order in file
    order (:attr:`McapScan.order`). Stops at the first record that is cut off or not valid (a process
    killed while writing); ``good_end`` is where the whole part ends."""
    buf = file.read_bytes()
    if buf[:8] != _MAGIC:
        raise McapUnsupported(f"{file}: not an MCAP file (no magic)")
    size = len(buf)
    scan = McapScan({}, {}, [], {}, 2**64 - 1, 0, {}, [], 8, b"", b"", False, size)
    last: dict[int, int] = {}  # channel id -> log time of its last message so far
    for (op, length), end in _records(buf, 8, size):
        body = end - length
        pos = body - 9
        if end > size or op == 0x00:
            break
        if op == 0x0F:  # data end: the summary follows, written at close
            scan.finished = _has_footer(buf)
            break
        if op == 0x03:
            (sid,) = struct.unpack_from("<H", buf, body)
            (n,) = struct.unpack_from("<I", buf, body + 2)
            scan.schemas[sid] = (buf[body + 6:body + 6 + n].decode(), buf[body:end])
        elif op == 0x04:
            cid, sid = struct.unpack_from("<HH", buf, body)
            (n,) = struct.unpack_from("<I", buf, body + 4)
            topic = buf[body + 8:body + 8 + n].decode()
            p = body + 8 + n
            (n2,) = struct.unpack_from("<I", buf, p)
            meta, _ = _map(buf, p + 4 + n2)
            scan.channels[cid] = (topic, sid, meta.get("offered_qos_profiles", ""), buf[body:end])
            scan.counts.setdefault(cid, 0)
        elif op == 0x0C:
            (n,) = struct.unpack_from("<I", buf, body)
            name = buf[body + 4:body + 4 + n].decode()
            if name == "rosbag2":  # the closing metadata record (written at close): rewritten on repair
                scan.finished = _has_footer(buf)
                break
            scan.metadata[name], _ = _map(buf, body + 4 + n)
            scan.metadata_index.append(_u64(pos) + _u64(end - pos) + _str(name))
        elif op == 0x06:
            got = _scan_chunk(buf, body, end)
            if got is None:
                break
            entries, t_start, t_end, tail_fields = got
            for cid, (t, _) in entries.items():
                _note_order(scan.order, last, cid, t)
            for cid, (t, off) in entries.items():  # index entries in log-time order (stable)
                if t.size > 1 and bool(np.any(t[1:] < t[:-1])):
                    order = np.argsort(t, kind="stable")
                    entries[cid] = (t[order], off[order])
            index_records = b"".join(_record(0x07, _u16(cid) + _u32(16 * t.size) + _index_entries(t, off))
                                     for cid, (t, off) in sorted(entries.items()))
            nxt, offsets = end, []
            # the chunk's own message indexes, complete or not (the file may end before the last)
            for cid, ((iop, _), iend) in zip(sorted(entries), _records(buf, end, size), strict=False):
                if iop != 0x07 or iend > size:
                    break
                offsets.append((cid, nxt))
                nxt = iend
            for cid, (t, _) in entries.items():
                scan.counts[cid] = scan.counts.get(cid, 0) + t.size
            scan.t_min, scan.t_max = min(scan.t_min, t_start), max(scan.t_max, t_end)
            head = _u64(t_start) + _u64(t_end) + _u64(pos) + _u64(end - pos)
            if len(offsets) == len(entries):
                omap = b"".join(_u16(c) + _u64(o) for c, o in offsets)
                scan.chunk_index.append(head + _u32(len(omap)) + omap + _u64(nxt - end) + tail_fields)
                scan.good_end = nxt  # the index records come next in this loop, as whole records
                continue
            # the indexes were cut: the file ends after this chunk, whose indexes are written anew
            scan.good_end = end
            scan.tail_index = index_records
            omap = b""
            at = end
            for cid, (t, _) in sorted(entries.items()):
                omap += _u16(cid) + _u64(at)
                at += 9 + 6 + 16 * t.size
            scan.tail_chunk = head + _u32(len(omap)) + omap + tail_fields
            break
        elif op not in (0x01, 0x07, 0x0D):  # unexpected in a data section this project writes
            break
        scan.good_end = end
    return scan


def _index_entries(t: NDArray[np.uint64], off: NDArray[np.uint64]) -> bytes:
    entries = np.empty(t.size, dtype=_INDEX_DTYPE)
    entries["t"] = t
    entries["off"] = off
    return entries.tobytes()


def _note_order(order: dict[int, tuple[int, int, int]], last: dict[int, int], cid: int,
                t: NDArray[np.uint64]) -> None:
    """Count the messages of channel ``cid`` (log times ``t`` in file order, after ``last[cid]``) logged
    before the previous one into ``order[cid]``: (how many, the first offender's predecessor time, its time)."""
    prev = last.get(cid)
    full = t if prev is None else np.concatenate((np.array([prev], dtype=np.uint64), t))
    down = full[1:] < full[:-1]
    if bool(down.any()):
        i = int(np.argmax(down))
        n, p0, t0 = order.get(cid, (0, int(full[i]), int(full[i + 1])))
        order[cid] = (n + int(np.count_nonzero(down)), p0, t0)
    last[cid] = int(t[-1])


def _scan_chunk(buf: bytes, body: int, end: int
                ) -> tuple[dict[int, tuple[NDArray[np.uint64], NDArray[np.uint64]]], int, int, bytes] | None:
    """Per channel of a complete chunk (record body at ``body``, record end ``end`` in ``buf``): the log
    times and record offsets of its messages in file order; the chunk's times and the chunk index's
    trailing fields (compression, stored and record sizes). None when the chunk is damaged."""
    try:
        ch = _chunk(buf, body)
    except (McapUnsupported, zstd.ZstdError, RuntimeError):  # lz4.frame raises RuntimeError  # an unknown compression, a damaged compressed block: lost
        return None
    records, start, stop = ch.data, ch.start, ch.stop
    if (ch.stored_end != end or stop - start != ch.size_records
            or (ch.crc and _crc32(memoryview(records)[start:stop]) != ch.crc)):
        return None
    times: dict[int, list[int]] = defaultdict(list)
    offs: dict[int, list[int]] = defaultdict(list)
    p = start  # where the last record ends: ``stop`` when the records fill the chunk exactly
    for (op, length, cid, log_time), p in _records(records, start, stop, _MESSAGE_HEAD):  # noqa: B007
        if op == 0x05:
            times[cid].append(log_time)
            offs[cid].append(p - length - 9 - start)
    if p != stop or not times:
        return None
    entries = {cid: (np.array(t, dtype=np.uint64), np.array(offs[cid], dtype=np.uint64)) for cid, t in times.items()}
    return entries, ch.t_start, ch.t_end, _str(ch.compression) + _u64(ch.size_stored) + _u64(ch.size_records)


def finish_scanned(file: Path, scan: McapScan, metadata: str, version: int = 9) -> None:
    """Finish a scanned file in place: cut it at ``scan.good_end``, add the last chunk's message
    indexes if they were cut, then the closing metadata, data end, summary and footer."""
    st = McapStorage.reopen_scanned(file, scan)
    if scan.tail_index:
        st.bio.write(scan.tail_index)
        st.chunk_index.append(_insert_index_len(scan.tail_chunk, len(scan.tail_index)))
    st.close(version, metadata)


def _insert_index_len(chunk_index_body: bytes, index_len: int) -> bytes:
    """Put the message index length into a chunk index body built without it (after the offsets map)."""
    (n,) = struct.unpack_from("<I", chunk_index_body, 32)
    cut = 36 + n
    return chunk_index_body[:cut] + _u64(index_len) + chunk_index_body[cut:]


def topic_order_violations(file: Path) -> dict[str, tuple[int, int, int]]:
    """Topics whose message log times decrease somewhere in file order (the records of every chunk in
    sequence, up to where :func:`scan_mcap` finds the file damaged): topic -> (how many messages, the
    first offender's predecessor time, its time)."""
    return scan_mcap(file).order_violations()
