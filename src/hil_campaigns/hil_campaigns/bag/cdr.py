"""Bulk CDR: N fixed-layout messages encoded and decoded with numpy, byte for byte as rosbags.

A fixed-layout message (every string and sequence length fixed, e.g. ``sensor_msgs/Imu`` with a
constant ``frame_id``) has the same byte layout for every sample. A :class:`CdrLayout` walks the
type once (XCDR1 little endian, the encoding rmw_fastrtps and rosbags use: 4-byte encapsulation
header, every primitive aligned to its size up to 8 relative to the end of the header, strings and
sequences as a ``uint32`` count then the items), takes the constant bytes from one template message
serialised by rosbags, and describes every numeric field by its offset in a numpy structured dtype.
Encoding N messages is then one ``np.tile`` of the template plus one column assignment per field;
decoding is ``np.frombuffer``. :func:`canonical_cdr` zeroes the alignment padding Fast CDR leaves
uninitialised, so a recorded bag is a pure function of the message content. Tests pin the bytes to
rosbags ``serialize_cdr`` and to rclpy ``serialize_message``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from rosbags.interfaces import Nodetype
from rosbags.typesys.store import Typestore

from hil_campaigns.bag.types import typestore as default_typestore
from hil_campaigns.errors import CampaignError

__all__ = ["CDR_HEADER", "CdrLayout", "blank", "canonical_cdr", "header_msg", "layout_of", "stamp_fields", "stamp_msg"]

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

    # the layout walk (once per type and template)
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

    # encoding and decoding N messages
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


def stamp_msg(t_ns: int, store: Typestore | None = None) -> Any:
    """``builtin_interfaces/Time`` of ``t_ns`` (a typestore message; negative times clamp to 0)."""
    t = max(int(t_ns), 0)
    return blank("builtin_interfaces/msg/Time", store, sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)


def header_msg(t_ns: int, frame_id: str = "", store: Typestore | None = None) -> Any:
    """``std_msgs/Header`` stamped ``t_ns`` with ``frame_id``."""
    return blank("std_msgs/msg/Header", store, stamp=stamp_msg(t_ns, store), frame_id=frame_id)


def stamp_fields(t_ns: ArrayLike, prefix: str = "header.stamp") -> dict[str, NDArray[Any]]:
    """``{prefix.sec, prefix.nanosec}`` of ``builtin_interfaces/Time`` from ``t_ns (N,)`` >= 0."""
    t = np.asarray(t_ns, dtype=np.int64)
    if t.size and t.min() < 0:
        raise CampaignError(f"stamp_fields: t_ns must be >= 0, got {int(t.min())}")
    sec, nsec = np.divmod(t, 1_000_000_000)
    return {f"{prefix}.sec": sec.astype(np.int32), f"{prefix}.nanosec": nsec.astype(np.uint32)}
