"""Per-sample fault labels (``hil_msgs/FaultLabel``) in bulk: encode for a bag, decode from one.

A label stream is ``fault_ids (F,)``, ``modes (F,)`` and ``active (F, N)`` (the shape of
``hil_sensors.models.chain.Labels``): which faults act on each of N samples. A FaultLabel lists the
active faults of one sample in that row order, so its layout depends only on the set of active
faults: samples are grouped by their active set (a few distinct sets per run), and each group is
encoded at once with one :class:`hil_campaigns.bag.CdrLayout`. Decoding does the reverse with one
layout per distinct message size and content, so a whole label topic becomes an ``(F, N)`` matrix.
The groups of one call interleave in time; they are written under ``BagWriter.grouped`` (no flush
between them) and the MCAP storage merges them into log-time order within a chunk, so the topic's
log times are non-decreasing through the file (strict readers require it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from rosbags.typesys.store import Typestore

from hil_campaigns.bag import BagWriter, CdrLayout, TopicData, blank, layout_of, stamp_fields
from hil_campaigns.bag.types import typestore as default_typestore
from hil_campaigns.errors import CampaignError

__all__ = ["LABEL_TYPE", "LabelTable", "encode_labels", "read_labels", "write_labels"]

LABEL_TYPE = "hil_msgs/msg/FaultLabel"


@dataclass(frozen=True)
class LabelTable:
    """Decoded labels of one topic: sample times ``t_ns (N,)``, ``active (F, N)`` per fault."""

    target: str
    quantity: str
    t_ns: NDArray[np.int64]
    fault_ids: tuple[str, ...]
    modes: tuple[str, ...]
    active: NDArray[np.bool_]

    def of(self, fault_id: str) -> NDArray[np.bool_]:
        """``(N,)`` samples on which ``fault_id`` acts (all False when it never does)."""
        if fault_id in self.fault_ids:
            return self.active[self.fault_ids.index(fault_id)]
        return np.zeros(self.t_ns.shape[0], dtype=bool)


def _groups(act: NDArray[np.bool_]) -> tuple[NDArray[Any], NDArray[np.intp], NDArray[np.intp]]:
    """Distinct columns of ``act (F, N)`` in the byte order of their ``packbits`` rows: ``(keys (G, ...),
    order (N,), bounds (G + 1,))``, group ``g`` being ``order[bounds[g]:bounds[g + 1]]`` (ascending)."""
    f, n = act.shape
    if f > 63:  # no 64-bit code: the distinct packed rows themselves
        keys, inverse = np.unique(np.packbits(act, axis=0).T, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        order = np.argsort(inverse, kind="stable")
        return keys, order, np.searchsorted(inverse[order], np.arange(keys.shape[0] + 1))
    # one integer per sample, fault 0 the most significant bit: sorted codes = sorted packed rows
    code = np.zeros(n, dtype=np.uint64)
    for j in range(f):
        code[act[j]] |= np.uint64(1 << (f - 1 - j))
    change = np.flatnonzero(code[1:] != code[:-1]) + 1
    keys = np.unique(code[np.concatenate([[0], change])])  # from the runs: few values per batch
    if keys.shape[0] <= 16:
        groups = [np.flatnonzero(code == key) for key in keys]
        order = np.concatenate(groups)
        bounds = np.concatenate([[0], np.cumsum([g.shape[0] for g in groups])])
        return keys, order, bounds
    order = np.argsort(code, kind="stable")
    return keys, order, np.searchsorted(code[order], np.concatenate([keys, [np.iinfo(np.uint64).max]]))


def _label_groups(t: NDArray[np.int64], fault_ids: Sequence[str], modes: Sequence[str], act: NDArray[np.bool_],
                  target: str, quantity: str, frame_id: str, store: Typestore
                  ) -> list[tuple[NDArray[np.intp], CdrLayout, dict[str, NDArray[Any]]]]:
    """Samples grouped by active set: ``(indices, layout, field values)`` per group."""
    if len(modes) != len(fault_ids):
        raise CampaignError(f"encode_labels: {len(modes)} modes for {len(fault_ids)} fault_ids")
    if t.size == 0:
        return []
    if act.shape[0] and act.any():
        keys, order, bounds = _groups(act)
    else:  # no fault acts on these samples (most segments): one healthy group
        keys, order = np.zeros((1, 0), dtype=np.uint8), np.arange(t.shape[0])
        bounds = np.array([0, t.shape[0]])
    out = []
    for k in range(keys.shape[0]):
        idx = order[bounds[k]:bounds[k + 1]]
        on = act[:, idx[0]]
        template = blank(
            LABEL_TYPE, store,
            header=blank("std_msgs/msg/Header", store, frame_id=frame_id),
            target=target, quantity=quantity,
            fault_ids=[f for f, a in zip(fault_ids, on, strict=True) if a],
            modes=[m for m, a in zip(modes, on, strict=True) if a],
        )
        out.append((idx, layout_of(LABEL_TYPE, template, store),
                    {**stamp_fields(t[idx]), "t_ns": t[idx].astype(np.uint64)}))
    return out


def encode_labels(t_ns: ArrayLike, fault_ids: Sequence[str], modes: Sequence[str], active: ArrayLike, *,
                  target: str, quantity: str, frame_id: str,
                  store: Typestore | None = None) -> list[tuple[NDArray[np.intp], NDArray[np.uint8]]]:
    """FaultLabel CDR for N samples, as ``(sample indices, payload (n, S))`` groups of one layout.

    ``header.stamp`` and ``t_ns`` are the sample time, ``header.frame_id`` is ``frame_id``.
    """
    store = store or default_typestore()
    t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
    act = np.asarray(active, dtype=bool).reshape(len(fault_ids), t.shape[0])
    return [(idx, layout.encode(vals, n=idx.size))
            for idx, layout, vals in _label_groups(t, fault_ids, modes, act, target, quantity, frame_id, store)]


def write_labels(bag: BagWriter, topic: str, t_ns: ArrayLike, fault_ids: Sequence[str], modes: Sequence[str],
                 active: ArrayLike, *, target: str, quantity: str, frame_id: str) -> int:
    """Encode and write the labels of N samples to ``topic`` (added if needed); returns N."""
    t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
    act = np.asarray(active, dtype=bool).reshape(len(fault_ids), t.shape[0])
    bag.add_topic(topic, LABEL_TYPE)
    with bag.grouped():  # the groups interleave in time: one flush orders them (per-topic log-time order)
        for idx, layout, vals in _label_groups(t, fault_ids, modes, act, target, quantity, frame_id, bag.store):
            bag.write_fields(topic, t[idx], layout, vals)
    return int(t.shape[0])


def read_labels(topic: TopicData, store: Typestore | None = None) -> LabelTable:
    """Decode a FaultLabel topic (messages in log-time order) into a :class:`LabelTable`."""
    if topic.msgtype != LABEL_TYPE:
        raise CampaignError(f"read_labels: topic {topic.topic} is {topic.msgtype}, not {LABEL_TYPE}")
    store = store or default_typestore()
    n = len(topic.raw)
    sizes = np.fromiter((len(r) for r in topic.raw), dtype=np.int64, count=n)
    t = np.zeros(n, dtype=np.int64)
    ids: list[str] = []
    modes: list[str] = []
    hits: dict[str, list[NDArray[np.intp]]] = {}
    target = quantity = ""
    todo = np.arange(n)
    while todo.size:  # one pass per distinct label content (few per run)
        msg: Any = store.deserialize_cdr(topic.raw[int(todo[0])], LABEL_TYPE)
        target, quantity = msg.target, msg.quantity
        layout = layout_of(LABEL_TYPE, msg, store)
        cand = todo[sizes[todo] == layout.size]
        buf = np.frombuffer(b"".join(topic.raw[int(i)] for i in cand), dtype=np.uint8).reshape(-1, layout.size)
        ok = layout.matches(buf)
        group = cand[ok]
        t[group] = layout.decode(buf[ok])["t_ns"].astype(np.int64)
        for fid, mode in zip(msg.fault_ids, msg.modes, strict=True):
            if fid not in hits:
                hits[fid] = []
                ids.append(fid)
                modes.append(mode)
            hits[fid].append(group)
        todo = np.setdiff1d(todo, group, assume_unique=True)
    active = np.zeros((len(ids), n), dtype=bool)
    for j, fid in enumerate(ids):
        for group in hits[fid]:
            active[j, group] = True
    return LabelTable(target, quantity, t, tuple(ids), tuple(modes), active)
