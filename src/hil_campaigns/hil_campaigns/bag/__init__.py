"""rosbag2 writing and reading for campaign runs: bulk CDR with numpy, a fast MCAP storage.

Design
------
* **Bulk CDR.** A fixed-layout message (every string and sequence length fixed, e.g.
  ``sensor_msgs/Imu`` with a constant ``frame_id``) has the same byte layout for every sample. A
  :class:`CdrLayout` walks the type once (XCDR1 little endian, the encoding rmw_fastrtps and
  rosbags use: 4-byte encapsulation header, every primitive aligned to its size up to 8 relative to
  the end of the header, strings and sequences as a ``uint32`` count then the items), takes the
  constant bytes from one template message serialised by rosbags, and describes every numeric field
  by its offset in a numpy structured dtype. Encoding N messages is then one ``np.tile`` of the
  template plus one column assignment per field; decoding is ``np.frombuffer``. Tests pin the bytes
  to rosbags ``serialize_cdr`` and to rclpy ``serialize_message``.
* **Storage.** :class:`BagWriter` wraps the rosbags ``Writer`` (it writes ``metadata.yaml``, the
  message definitions and type hashes, the QoS profiles). For MCAP (the default) the storage plugin
  is :class:`McapStorage`, written here from the MCAP specification: message records of a
  fixed-size block are laid out with one numpy structured array, message indexes are numpy arrays,
  and chunks are cut by time window, so writing costs a few ``memcpy`` per block instead of Python
  work per message. The file has the layout rosbag2's MCAP plugin writes (chunks with message
  indexes, the ``rosbag2`` metadata record, summary with schemas, channels, chunk indexes and
  statistics, summary offsets). sqlite3 goes through rosbags' own storage, one row per message.
* **Run metadata.** The campaign file text, the seed and the run parameters are stored as rosbag2
  ``custom_data`` (``metadata.yaml`` and the MCAP ``rosbag2`` metadata record), which rosbags
  (``Writer.set_custom_data``) and rosbag2 (bag format >= 6) both support; :func:`read_bag`
  returns them. No sidecar file is needed.
"""

from __future__ import annotations

import functools
import math
import struct
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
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
    Nodetype,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import CompressionMode, StoragePlugin
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys.store import Typestore

from hil_campaigns.bag.types import typestore as default_typestore
from hil_campaigns.errors import CampaignError

try:  # zlib-ng's SIMD CRC-32 is ~6x zlib's on this machine; same values
    from zlib_ng.zlib_ng import crc32 as _crc32
except ImportError:  # pragma: no cover - zlib-ng is in src/hil_faults/requirements.txt
    from zlib import crc32 as _crc32

try:  # Python 3.14 has it in the standard library; rosbags depends on the backport before
    from compression import zstd  # type: ignore[import-not-found]
except ImportError:  # pragma: no cover - depends on the interpreter
    from backports import zstd  # type: ignore[no-redef]

__all__ = [
    "QOS_LATCHED",
    "QOS_RELIABLE",
    "QOS_SENSOR",
    "STORAGES",
    "BagData",
    "BagWriter",
    "CdrLayout",
    "McapStorage",
    "TopicData",
    "bag_custom_data",
    "blank",
    "canonical_cdr",
    "layout_of",
    "read_bag",
    "stamp_fields",
]

STORAGES = ("mcap", "sqlite3")
CDR_HEADER = b"\x00\x01\x00\x00"  # XCDR1, little endian, no options

_SIZES = {
    "bool": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2, "uint16": 2,
    "int32": 4, "uint32": 4, "int64": 8, "uint64": 8, "float32": 4, "float64": 8,
}
_DTYPES = {
    "bool": "?", "byte": "u1", "char": "u1", "int8": "i1", "uint8": "u1", "int16": "<i2",
    "uint16": "<u2", "int32": "<i4", "uint32": "<u4", "int64": "<i8", "uint64": "<u8",
    "float32": "<f4", "float64": "<f8",
}

# rmw's "infinite" duration as rosbag2 writes it in offered_qos_profiles
_INFINITE = QosTime(9223372036, 854775807)


def _qos(reliability: QosReliability, durability: QosDurability, depth: int) -> Qos:
    return Qos(QosHistory.KEEP_LAST, depth, reliability, durability, _INFINITE, _INFINITE,
               QosLiveliness.AUTOMATIC, _INFINITE, False)


QOS_RELIABLE = _qos(QosReliability.RELIABLE, QosDurability.VOLATILE, 100)
"""The project's default for /hil/* topics (contracts: reliable, depth 100)."""
QOS_LATCHED = _qos(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, 1)
"""Latched state, e.g. /hil/faults/set (transient local)."""
QOS_SENSOR = _qos(QosReliability.BEST_EFFORT, QosDurability.VOLATILE, 5)
"""The sensor-data profile (best effort, depth 5)."""


# ====================================================================== bulk CDR
def _align(pos: int, size: int) -> int:
    a = min(size, 8)
    return (pos + a - 1) // a * a


@dataclass(frozen=True)
class _Leaf:
    path: str
    offset: int  # in the whole buffer (CDR header included)
    dtype: str
    shape: tuple[int, ...]


class CdrLayout:
    """Byte layout of one message type whose strings and sequence lengths are fixed.

    ``size`` bytes per message (header included), ``template`` the bytes of the template message,
    ``dtype`` a numpy structured dtype with one field per numeric leaf, named by its dotted path
    (``header.stamp.sec``, ``linear_acceleration.x``, ``pos_ned_m``, ``points[2].x``); fixed-size
    arrays and fixed-length numeric sequences are one field with a subarray shape.
    """

    def __init__(self, store: Typestore, msgtype: str, template: object) -> None:
        self.msgtype = msgtype
        leaves: list[_Leaf] = []
        self._pads: list[tuple[int, int]] = []
        end = self._walk(store, msgtype, template, "", 0, leaves)
        self.size = 4 + end
        data = bytes(store.serialize_cdr(template, msgtype))
        if len(data) != self.size:  # pragma: no cover - would mean the walker disagrees with rosbags
            raise CampaignError(
                f"CdrLayout({msgtype}): computed {self.size} bytes, rosbags serialises {len(data)}"
            )
        self.template = data
        self.leaves = tuple(leaves)
        self.dtype = np.dtype({
            "names": [leaf.path for leaf in leaves],
            "formats": [(leaf.dtype, leaf.shape) if leaf.shape else leaf.dtype for leaf in leaves],
            "offsets": [leaf.offset for leaf in leaves],
            "itemsize": self.size,
        })
        mask = np.ones(self.size, dtype=bool)  # True = constant byte (taken from the template)
        for leaf in leaves:
            n = int(np.dtype(leaf.dtype).itemsize * math.prod(leaf.shape))
            mask[leaf.offset:leaf.offset + n] = False
        self._const_mask = mask
        self._template_arr = np.frombuffer(data, dtype=np.uint8)
        self._prefixed_cache: dict[np.dtype, np.dtype] = {}
        pad = np.zeros(self.size, dtype=bool)
        for a, b in self._pads:
            pad[a:b] = True
        self.pad_mask = pad
        """True at the alignment padding bytes (which Fast CDR leaves uninitialised)."""
        # constant, meaningful byte runs (strings, lengths, header): what canonical() must see equal
        keep = mask & ~pad
        edges = np.flatnonzero(np.diff(np.concatenate(([0], keep.astype(np.int8), [0]))))
        self._const_runs = [(int(a), int(b), data[a:b]) for a, b in zip(edges[::2], edges[1::2], strict=True)]

    # ------------------------------------------------------------------ layout walk
    def _pad(self, pos: int, size: int) -> int:
        new = _align(pos, size)
        if new > pos:
            self._pads.append((4 + pos, 4 + new))
        return new

    def _walk(self, store: Typestore, typename: str, msg: object, prefix: str, pos: int,
              out: list[_Leaf]) -> int:
        for name, desc in store.get_msgdef(typename).fields:
            pos = self._field(store, desc, getattr(msg, name), f"{prefix}{name}", pos, out)
        return pos

    def _field(self, store: Typestore, desc: Any, value: Any, path: str, pos: int, out: list[_Leaf]) -> int:
        kind = desc[0]
        if kind == Nodetype.BASE:
            base = desc[1][0]
            if base == "string":
                return self._pad(pos, 4) + 4 + len(str(value).encode()) + 1
            if base not in _SIZES:
                raise CampaignError(f"CdrLayout({self.msgtype}).{path}: type {base} not supported")
            pos = self._pad(pos, _SIZES[base])
            out.append(_Leaf(path, 4 + pos, _DTYPES[base], ()))
            return pos + _SIZES[base]
        if kind == Nodetype.NAME:
            return self._walk(store, desc[1], value, path + ".", pos, out)
        sub, count = desc[1]
        if kind == Nodetype.SEQUENCE:
            count = len(value)
            pos = self._pad(pos, 4) + 4
            if count == 0:
                return pos
        if sub[0] == Nodetype.BASE and sub[1][0] != "string":
            base = sub[1][0]
            if base not in _SIZES:
                raise CampaignError(f"CdrLayout({self.msgtype}).{path}: type {base} not supported")
            pos = self._pad(pos, _SIZES[base])
            out.append(_Leaf(path, 4 + pos, _DTYPES[base], (int(count),)))
            return pos + _SIZES[base] * int(count)
        for i in range(int(count)):
            pos = self._field(store, sub, value[i], f"{path}[{i}]", pos, out)
        return pos

    # ------------------------------------------------------------------ encode / decode
    @property
    def fields(self) -> tuple[str, ...]:
        return tuple(leaf.path for leaf in self.leaves)

    def _resolve(self, key: str) -> list[_Leaf]:
        exact = [leaf for leaf in self.leaves if leaf.path == key]
        if exact:
            return exact
        found = [leaf for leaf in self.leaves if leaf.path.startswith((key + ".", key + "["))]
        if not found:
            raise CampaignError(
                f"CdrLayout({self.msgtype}): unknown field {key!r}; fields: {', '.join(self.fields)}"
            )
        return found

    def encode(self, values: Mapping[str, ArrayLike], n: int | None = None) -> NDArray[np.uint8]:
        """``(n, size)`` uint8: n messages, the template with ``values`` written in.

        Keys are leaf paths (value ``(n,)`` or ``(n, *shape)``) or a nested message / array prefix
        (``linear_acceleration`` with ``(n, 3)``: its leaves in definition order). A value without
        the leading ``n`` axis is broadcast to all rows. ``n`` defaults to the first value's length.
        """
        return self.encode_records(values, n)[0]

    def _prefixed(self, prefix: np.dtype | None) -> np.dtype:
        if prefix is None:
            return self.dtype
        if prefix not in self._prefixed_cache:
            names = list(prefix.names or ())
            self._prefixed_cache[prefix] = np.dtype({
                "names": names + [leaf.path for leaf in self.leaves],
                "formats": [prefix.fields[k][0] for k in names]
                + [(leaf.dtype, leaf.shape) if leaf.shape else leaf.dtype for leaf in self.leaves],
                "offsets": [prefix.fields[k][1] for k in names] + [prefix.itemsize + leaf.offset for leaf in self.leaves],
                "itemsize": prefix.itemsize + self.size,
            })
        return self._prefixed_cache[prefix]

    def encode_records(self, values: Mapping[str, ArrayLike], n: int | None = None,
                       prefix: np.dtype | None = None) -> tuple[NDArray[np.uint8], NDArray[np.void]]:
        """Like :meth:`encode`, each message behind a ``prefix`` structured header (left for the caller).

        Returns ``(buf (n, prefix.itemsize + size) uint8, rec (n,) structured)``: ``rec`` has the
        prefix's fields and the message's; the storage fills its record header through it, so the
        messages are built where they are written, with no copy.
        """
        arrays = {k: np.asarray(v) for k, v in values.items()}
        if n is None:
            n = next((a.shape[0] for a in arrays.values() if a.ndim > 0), None)
            if n is None:
                raise CampaignError(f"CdrLayout({self.msgtype}).encode: give n or one array with a time axis")
        dt = self._prefixed(prefix)
        p = prefix.itemsize if prefix is not None else 0
        buf = np.empty((n, p + self.size), dtype=np.uint8)
        buf[:, p:] = self._template_arr
        rec = buf.view(dt).reshape(n)
        for key, arr in arrays.items():
            leaves = self._resolve(key)
            if len(leaves) == 1 and leaves[0].path == key:
                rec[key] = arr
                continue
            width = [math.prod(leaf.shape) for leaf in leaves]
            flat = arr.reshape(arr.shape[0], -1) if arr.ndim > 1 else arr.reshape(1, -1)
            if flat.shape[-1] != sum(width):
                raise CampaignError(
                    f"CdrLayout({self.msgtype}).encode: {key!r} needs {sum(width)} values per message "
                    f"({', '.join(leaf.path for leaf in leaves)}), got shape {arr.shape}"
                )
            col = 0
            for leaf, w in zip(leaves, width, strict=True):
                part = flat[:, col:col + w]
                rec[leaf.path] = part.reshape((part.shape[0], *leaf.shape)) if leaf.shape else part[:, 0]
                col += w
        return buf, rec

    def decode(self, payloads: NDArray[np.uint8] | bytes | Sequence[bytes]) -> NDArray[np.void]:
        """Structured array ``(n,)`` of ``dtype`` from ``(n, size)`` bytes (array, bytes or list)."""
        buf = self._as_rows(payloads)
        return buf.view(self.dtype).reshape(buf.shape[0])

    def matches(self, payloads: NDArray[np.uint8] | bytes | Sequence[bytes]) -> NDArray[np.bool_]:
        """Per row: do the constant bytes (strings, lengths, padding) equal the template's?"""
        buf = self._as_rows(payloads)
        return np.all(buf[:, self._const_mask] == self._template_arr[self._const_mask], axis=1)

    def canonical(self, raw: bytes | memoryview) -> bytes | None:
        """``raw`` with its padding bytes zeroed, or None when ``raw`` does not have this layout."""
        if len(raw) != self.size:
            return None
        for a, b, const in self._const_runs:
            if raw[a:b] != const:
                return None
        if not self._pads:
            return bytes(raw)
        out = bytearray(raw)
        for a, b in self._pads:
            out[a:b] = bytes(b - a)
        return bytes(out)

    def _as_rows(self, payloads: NDArray[np.uint8] | bytes | Sequence[bytes]) -> NDArray[np.uint8]:
        if isinstance(payloads, np.ndarray):
            buf = payloads
        else:
            joined = payloads if isinstance(payloads, bytes | bytearray | memoryview) else b"".join(payloads)
            buf = np.frombuffer(joined, dtype=np.uint8)
        if buf.size % self.size:
            raise CampaignError(f"CdrLayout({self.msgtype}): {buf.size} bytes is not a multiple of {self.size}")
        return buf.reshape(-1, self.size)


def _blank_value(store: Typestore, desc: Any) -> Any:
    kind = desc[0]
    if kind == Nodetype.BASE:
        base = desc[1][0]
        if base == "string":
            return ""
        if base == "bool":
            return False
        return 0.0 if base.startswith("float") else 0
    if kind == Nodetype.NAME:
        return blank(desc[1], store)
    sub, count = desc[1]
    n = int(count) if kind == Nodetype.ARRAY else 0
    if sub[0] == Nodetype.BASE and sub[1][0] != "string":
        return np.zeros(n, dtype=np.dtype(_DTYPES[sub[1][0]]).newbyteorder("="))
    return [_blank_value(store, sub) for _ in range(n)]


def blank(msgtype: str, store: Typestore | None = None, **values: Any) -> Any:
    """A rosbags message object of ``msgtype`` with every field zero / empty, then ``values`` set."""
    store = store or default_typestore()
    if msgtype not in store.fielddefs:
        raise CampaignError(f"msgtype: {msgtype!r} is not in the typestore (Jazzy + hil_msgs)")
    fields_ = store.get_msgdef(msgtype).fields
    names = {name for name, _ in fields_}
    unknown = set(values) - names
    if unknown:
        raise CampaignError(f"blank({msgtype}): unknown fields {sorted(unknown)}; fields: {', '.join(sorted(names))}")
    kwargs = {name: values[name] if name in values else _blank_value(store, desc) for name, desc in fields_}
    return store.types[msgtype](**kwargs)


_LAYOUTS: dict[tuple[int, str, bytes], CdrLayout] = {}


def layout_of(msgtype: str, template: object, store: Typestore | None = None) -> CdrLayout:
    """The (cached) :class:`CdrLayout` of ``template``; cached by type and template bytes."""
    store = store or default_typestore()
    key = (id(store), msgtype, bytes(store.serialize_cdr(template, msgtype)))
    if key not in _LAYOUTS:
        _LAYOUTS[key] = CdrLayout(store, msgtype, template)
    return _LAYOUTS[key]


_CANON: dict[tuple[int, str], dict[int, list[CdrLayout]]] = {}
_CANON_PER_SIZE = 16


def canonical_cdr(raw: bytes | memoryview, msgtype: str, store: Typestore | None = None) -> bytes:
    """The CDR bytes of ``raw`` with every alignment padding byte set to zero.

    rmw_fastrtps (Fast CDR) does not initialise padding, so the bytes a publisher sends carry
    arbitrary memory there; rosbags and :class:`CdrLayout` write zeros. Canonical bytes make a
    recorded bag a pure function of the message content (and equal to the offline run's bytes).
    Known layouts are patched in place; anything else is re-serialised by rosbags.
    """
    store = store or default_typestore()
    by_size = _CANON.setdefault((id(store), msgtype), {})
    for layout in by_size.get(len(raw), ()):
        out = layout.canonical(raw)
        if out is not None:
            return out
    msg = store.deserialize_cdr(raw, msgtype)
    out = bytes(store.serialize_cdr(msg, msgtype))
    if len(out) == len(raw):
        known = by_size.setdefault(len(raw), [])
        if len(known) < _CANON_PER_SIZE:
            known.append(CdrLayout(store, msgtype, msg))
    return out


def stamp_fields(t_ns: ArrayLike, prefix: str = "header.stamp") -> dict[str, NDArray[Any]]:
    """``{prefix.sec, prefix.nanosec}`` of ``builtin_interfaces/Time`` from ``t_ns (N,)`` >= 0."""
    t = np.asarray(t_ns, dtype=np.int64)
    if t.size and t.min() < 0:
        raise CampaignError(f"stamp_fields: t_ns must be >= 0, got {int(t.min())}")
    sec, nsec = np.divmod(t, 1_000_000_000)
    return {f"{prefix}.sec": sec.astype(np.int32), f"{prefix}.nanosec": nsec.astype(np.uint32)}


# ====================================================================== MCAP storage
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


_MSG_HEADER = 31  # opcode 1 + length 8 + channel 2 + sequence 4 + log_time 8 + publish_time 8
_MSG_HDR_DTYPE = np.dtype({
    "names": ["\0op", "\0len", "\0chan", "\0seq", "\0log", "\0pub"],  # names no message field has
    "formats": ["u1", "<u8", "<u2", "<u4", "<u8", "<u8"],
    "offsets": [0, 1, 9, 11, 15, 23],
    "itemsize": _MSG_HEADER,
})
_INDEX_DTYPE = np.dtype([("t", "<u8"), ("off", "<u8")])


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
    about ``chunk_bytes`` (cut by time window); chunks carry a CRC32 and optional zstd compression.
    """

    CHUNK_BYTES = 4 << 20
    FLUSH_BYTES = 64 << 20

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        self.path = path / f"{path.name}.mcap"
        self.bio = self.path.open("xb")
        self.compression = "zstd" if compression == CompressionMode.STORAGE else ""
        self.chunk_bytes = self.CHUNK_BYTES
        self.flush_bytes = self.FLUSH_BYTES
        self.bio.write(b"\x89MCAP0\r\n")
        self.bio.write(_record(0x01, _str("ros2") + _str("hil_campaigns.bag")))
        self.schemas: list[bytes] = []  # schema record bodies
        self.schema_ids: dict[str, int] = {}
        self.channels: list[bytes] = []  # channel record bodies
        self.pending: dict[int, _Pending] = defaultdict(_Pending)
        self.pending_bytes = 0
        self.chunk_index: list[bytes] = []
        self.counts: dict[int, int] = {}
        self.t_min = 2**64 - 1
        self.t_max = 0

    # ---------------------------------------------------------------- protocol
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
        pend.singles_t.append(int(timestamp))
        pend.singles.append(bytes(data))
        self.pending_bytes += _MSG_HEADER + len(data)
        if self.pending_bytes >= self.flush_bytes:
            self.flush()

    def write_block(self, cid: int, t_ns: NDArray[np.int64], payload: NDArray[np.uint8]) -> None:
        """Queue ``payload (N, S)`` (N messages of S bytes) with log times ``t_ns (N,)``."""
        n, size = payload.shape
        rows = np.empty((n, _MSG_HEADER + size), dtype=np.uint8)
        rows[:, _MSG_HEADER:] = payload
        rec = rows.view(np.dtype({"names": list(_MSG_HDR_DTYPE.names or ()),
                                  "formats": [_MSG_HDR_DTYPE.fields[k][0] for k in _MSG_HDR_DTYPE.names or ()],
                                  "offsets": [_MSG_HDR_DTYPE.fields[k][1] for k in _MSG_HDR_DTYPE.names or ()],
                                  "itemsize": _MSG_HEADER + size})).reshape(n)
        self.write_rows(cid, t_ns, rows, rec)

    def write_rows(self, cid: int, t_ns: NDArray[np.int64], rows: NDArray[np.uint8], rec: NDArray[np.void]) -> None:
        """Queue message records ``rows (N, 31 + S)`` whose payload is in place; ``rec`` views them with
        the record header fields (of :data:`_MSG_HDR_DTYPE`), which are filled here."""
        rec["\0op"] = 0x05
        rec["\0len"] = rows.shape[1] - 9
        rec["\0chan"] = cid
        rec["\0seq"] = 0
        rec["\0log"] = t_ns
        rec["\0pub"] = t_ns
        self.pending[cid].blocks.append((t_ns, rows))
        self.pending_bytes += rows.nbytes
        if self.pending_bytes >= self.flush_bytes:
            self.flush()

    # ---------------------------------------------------------------- chunks
    def flush(self) -> None:
        """Write everything pending as chunks of about ``chunk_bytes`` each, cut by time."""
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

    def _write_chunk(self, parts: list[tuple[int, NDArray[np.int64], NDArray[np.uint8] | list[bytes]]]) -> None:
        blobs: list[bytes | NDArray[np.uint8]] = []
        index: dict[int, list[tuple[NDArray[np.int64], NDArray[np.uint64]]]] = defaultdict(list)
        pos = 0
        for cid, t, payload in parts:
            n = t.shape[0]
            if isinstance(payload, np.ndarray):  # record rows, headers filled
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
        if self.compression == "zstd":
            blobs = [zstd.compress(b"".join(bytes(b) for b in blobs))]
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
            entries = np.empty(ts.shape[0], dtype=_INDEX_DTYPE)
            if ts.size > 1 and bool(np.any(ts[1:] < ts[:-1])):  # several blocks of one channel: sort
                order = np.argsort(ts, kind="stable")
                ts, offs = ts[order], offs[order]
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

    # ---------------------------------------------------------------- close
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
        bio.write(_record(0x0D, _u64(meta_start) + _u64(meta_end - meta_start) + _str("rosbag2")))
        stats_start = bio.tell()
        counts = b"".join(_u16(c) + _u64(n) for c, n in sorted(self.counts.items()))
        total = sum(self.counts.values())
        bio.write(_record(0x0B, _u64(total) + _u16(len(self.schemas)) + _u32(len(self.channels))
                          + _u32(0) + _u32(1) + _u32(len(self.chunk_index))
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


class _MetaDumper(yaml.CSafeDumper if hasattr(yaml, "CSafeDumper") else yaml.SafeDumper):  # type: ignore[misc]
    """PyYAML's C emitter: metadata.yaml of a run in milliseconds (the pure-Python one takes ~1 s)."""


def _dump(data: Any) -> str:
    return yaml.dump(data, Dumper=_MetaDumper, default_flow_style=False, sort_keys=False, allow_unicode=True,
                     width=1 << 16)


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


@functools.lru_cache(maxsize=256)
def _qos_text(profiles: tuple[Qos, ...]) -> str:
    """The ``offered_qos_profiles`` YAML of an MCAP channel (the same text for the same profiles)."""
    return _dump(dump_qos_v9(list(profiles))).strip() if profiles else ""


# ====================================================================== BagWriter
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
                from rosbags.rosbag2.enums import CompressionFormat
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
            self._mcap.add_connection(conn, _qos_text(tuple(profiles)))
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
        rows, rec = layout.encode_records(values, t.shape[0], _MSG_HDR_DTYPE)  # encoded in place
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
            self._mcap.close(self.VERSION, _dump(info).strip())
            tmp = self.path / "metadata.yaml.tmp"
            tmp.write_text(_dump({"rosbag2_bagfile_information": info}), encoding="utf-8")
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


# ====================================================================== reading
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


def bag_custom_data(path: str | Path) -> dict[str, str]:
    """The ``custom_data`` map of a rosbag2 directory's ``metadata.yaml`` (empty when absent)."""
    meta_path = Path(path) / "metadata.yaml"
    if not meta_path.is_file():
        raise CampaignError(f"bag: {path} is not a rosbag2 directory (no metadata.yaml)")
    info = (yaml.safe_load(meta_path.read_text(encoding="utf-8")) or {}).get("rosbag2_bagfile_information", {})
    return {str(k): str(v) for k, v in (info.get("custom_data") or {}).items()}


class _Unsupported(Exception):
    """An MCAP feature the fast reader leaves to rosbags."""


def _mcap_messages(file: Path, wanted: set[str] | None) -> tuple[dict[str, str], dict[str, list[int]],
                                                                  dict[str, list[bytes]]] | None:
    """Messages of an indexed MCAP file (chunk indexes in the summary), in file order per topic.

    A plain loop over the records of each chunk (``struct.unpack_from``), about 20x faster than
    rosbags' reader; None when the file has no summary/chunk index, so the caller falls back.
    """
    buf = file.read_bytes()
    mv = memoryview(buf)
    if buf[:8] != b"\x89MCAP0\r\n" or buf[-8:] != b"\x89MCAP0\r\n" or len(buf) < 45:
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
    pos = summary_start
    while pos < foot:
        op = buf[pos]
        (length,) = struct.unpack_from("<Q", buf, pos + 1)
        body = pos + 9
        if op == 0x03:
            (sid,) = struct.unpack_from("<H", buf, body)
            (n,) = struct.unpack_from("<I", buf, body + 2)
            schemas[sid] = bytes(mv[body + 6:body + 6 + n]).decode()
        elif op == 0x04:
            cid, sid = struct.unpack_from("<HH", buf, body)
            (n,) = struct.unpack_from("<I", buf, body + 4)
            channels[cid] = (bytes(mv[body + 8:body + 8 + n]).decode(), sid)
        elif op == 0x08:
            (chunk_start,) = struct.unpack_from("<Q", buf, body + 16)
            chunks.append(chunk_start)
        pos = body + length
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
    unpack = struct.Struct("<BQHIQ").unpack_from
    for chunk_start in chunks:
        if buf[chunk_start] != 0x06:
            raise _Unsupported("chunk index does not point at a chunk")
        body = chunk_start + 9
        (usize,) = struct.unpack_from("<Q", buf, body + 16)
        (clen,) = struct.unpack_from("<I", buf, body + 28)
        comp = bytes(mv[body + 32:body + 32 + clen]).decode()
        (rsize,) = struct.unpack_from("<Q", buf, body + 32 + clen)
        rec0 = body + 40 + clen
        if comp == "":
            records, base, end = mv, rec0, rec0 + rsize
        elif comp == "zstd":
            records, base = memoryview(zstd.decompress(bytes(mv[rec0:rec0 + rsize]))), 0
            end = usize
        else:
            raise _Unsupported(f"chunk compression {comp!r}")
        pos = base
        while pos < end:
            op, length, cid, _seq, log_time = unpack(records, pos)
            if op == 0x05 and cid in keep:
                topic = keep[cid]
                times[topic].append(log_time)
                raws[topic].append(bytes(records[pos + 31:pos + 9 + length]))
            pos += 9 + length
    return types, times, raws


def read_bag(path: str | Path, topics: Iterable[str] | None = None, *, engine: str = "auto") -> BagData:
    """Read a rosbag2 (MCAP or sqlite3) into memory, messages in log-time order per topic.

    ``engine``: ``auto`` (the fast MCAP reader for indexed MCAP files, else rosbags) or ``rosbags``.
    """
    if engine not in ("auto", "rosbags"):
        raise CampaignError(f"engine: {engine!r} is not one of auto, rosbags")
    path = Path(path)
    custom = bag_custom_data(path)
    info = yaml.safe_load((path / "metadata.yaml").read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
    storage = str(info.get("storage_identifier", ""))
    wanted = None if topics is None else set(topics)
    files = [path / Path(f).name for f in info.get("relative_file_paths", [])]
    fast = None
    if engine == "auto" and storage == "mcap" and not info.get("compression_mode") and len(files) == 1:
        try:
            fast = _mcap_messages(files[0], wanted)
        except (_Unsupported, struct.error, IndexError, UnicodeDecodeError):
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
