"""Communication faults on the wire (FPGA paper eq. 23-25, 27) and the raw-frame record.

Design: buses call :meth:`BusFaultInjector.apply` on the bytes of one transfer on the line that
leaves the chip (MISO, SDA, TX). The injector applies the semantics of
``hil_faults.models.communication.apply_bus_faults`` (or of any callable with its signature given
as ``apply_fn``) and records a :class:`RawFrameRecord` (the plain-data twin of ``hil_msgs/RawFrame``)
for every transfer a fault acted on (or every transfer with ``record_all``). With no faults the
bytes pass through untouched, without numpy work.

By default (no ``apply_fn``, hil_faults ``FaultCase`` faults) the faults of a (line, target) are
compiled once into a plan: the faults ``apply_bus_faults`` would choose, in its order, with their
byte selection, bit-error rate and hil_faults stream key; a transfer then costs one compiled call per
acting fault on the whole transfer (``_kernels.apply_fault_bits``), with the same bits as
``apply_bus_faults`` (the tests compare the two on every mode, window, profile and selection).

:func:`ber_from_noise` is the optional electrical model of Fig. 5: Gaussian noise on a logic level
against the input thresholds V_off(max) / V_on(min); a level in the non-usable band between them
reads as 0 or 1 at random.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hil_adapter_bridge.buses._kernels import MODE_CODES, apply_fault_bits
from hil_adapter_bridge.errors import BridgeError
from hil_faults.models import catalog, profile
from hil_faults.models.communication import BUS_ORDER, apply_bus_faults
from hil_faults.models.fault import FaultCase

__all__ = ['RawFrameRecord', 'BusFaultInjector', 'ApplyFn', 'ber_from_noise', 'LOGIC_FAMILIES',
           'DIR_TO_CHIP', 'DIR_FROM_CHIP']

DIR_TO_CHIP = 0
DIR_FROM_CHIP = 1
# (Vcc, V_off(max) = VIL max, V_on(min) = VIH min) [V]
LOGIC_FAMILIES: dict[str, tuple[float, float, float]] = {
    'lvcmos33': (3.3, 0.8, 2.0),
    'lvcmos18': (1.8, 0.63, 1.17),
    'ttl5': (5.0, 0.8, 2.0),
    'cmos5': (5.0, 1.5, 3.5),
}
ApplyFn = Callable[..., tuple[np.ndarray, np.ndarray, Sequence[str]]]
# hil_faults' line codes (params 'line' = 1 + index in catalog.LINES; 0 = all)
LINE_CODES = {'miso': 1, 'mosi': 2, 'sda': 3, 'tx': 4, 'rx': 5, 'udp': 6}
OUTPUT_LINES = frozenset({'miso', 'sda', 'tx', 'udp'})
_TWO53 = float(1 << 53)


@dataclass(slots=True)
class RawFrameRecord:
    """One transfer as it crossed the wire (fields as hil_msgs/RawFrame, without the header)."""

    t_ns: int
    chip: str
    instance: int
    bus: str
    direction: int
    sequence: int
    data: bytes
    clean_data: bytes
    fault_mask: bytes
    fault_ids: tuple[str, ...] = field(default_factory=tuple)


def _default_apply_fn() -> ApplyFn:
    return apply_bus_faults


class BusFaultInjector:
    """Communication faults for the chips of one bus, plus the raw-frame log.

    Parameters
    ----------
    faults: fault cases (hil_faults FaultCase or whatever ``apply_fn`` accepts); swap with
        :meth:`set_faults`.
    apply_fn: ``fn(data_u8, faults, t_ns, line, target=...) -> (faulted, flip_mask, acting_ids)``;
        default ``hil_faults.models.communication.apply_bus_faults``.
    record_all: record every transfer, not only the faulted ones.
    on_record: called with each new record (e.g. the node publishing hil_msgs/RawFrame).
    max_records: records kept in :attr:`records` (oldest dropped).
    """

    def __init__(self, faults: Iterable[Any] = (), apply_fn: ApplyFn | None = None, record_all: bool = False,
                 on_record: Callable[[RawFrameRecord], None] | None = None, max_records: int = 10000) -> None:
        self._apply_fn = apply_fn
        self.faults: tuple[Any, ...] = tuple(faults)
        self.record_all = record_all
        self.on_record = on_record
        self.max_records = max_records
        self._records: list[RawFrameRecord] = []
        self.sequence = 0
        self._relevant: dict[tuple[str, str | None], bool] = {}
        self._plans: dict[tuple[str, str | None], list[_Step] | None] = {}
        self._plan_for: tuple[Any, ...] = self.faults

    @property
    def records(self) -> list[RawFrameRecord]:
        """The newest ``max_records`` records, oldest first (the log is trimmed in batches, so
        recording stays O(1); every read sees at most ``max_records``)."""
        r = self._records
        if len(r) > self.max_records:
            del r[:len(r) - self.max_records]
        return r

    @records.setter
    def records(self, value: list[RawFrameRecord]) -> None:
        self._records = value

    def set_faults(self, faults: Iterable[Any]) -> None:
        self.faults = tuple(faults)
        self._relevant.clear()
        self._plans.clear()

    def _plan(self, line: str, target: str | None) -> list[_Step] | None:
        """The compiled faults acting on ``line`` of ``target`` ([] when none is :meth:`relevant`;
        None: use ``apply_fn``), cached until the fault set changes."""
        if self._plan_for is not self.faults:
            self._plan_for = self.faults
            self._relevant.clear()
            self._plans.clear()
        key = (line, target)
        try:
            return self._plans[key]
        except KeyError:
            pass
        if not self.relevant(line, target):
            plan: list[_Step] | None = []
        else:
            plan = _compile(self.faults, line, target) if self._apply_fn is None else None
        self._plans[key] = plan
        return plan

    def relevant(self, line: str, target: str | None) -> bool:
        """Whether any fault can act on ``line`` of ``target`` (a cheap pre-filter, cached).

        A fault is skipped when it is not a communication fault, names another target, or selects
        another line. "All lines" (line 0) means the lines leaving the chip (miso, sda, tx, udp);
        the chip's inputs (mosi, rx) are faulted only by a fault that names them.
        """
        key = (line, target)
        hit = self._relevant.get(key)
        if hit is None:
            code = LINE_CODES.get(line, 0)
            hit = False
            for f in self.faults:
                if getattr(f, 'layer', 'communication') != 'communication':
                    continue
                ft = getattr(f, 'target', '')
                if target is not None and ft and ft != target:
                    continue
                params = getattr(f, 'params', {}) or {}
                fl = int(params.get('line', 0)) if hasattr(params, 'get') else 0
                if fl == code or (fl == 0 and line in OUTPUT_LINES):
                    hit = True
                    break
            self._relevant[key] = hit
        return hit

    def apply(self, data: bytes, t_ns: int, line: str, *, chip: str, instance: int = 0, bus: str = '',
              direction: int = DIR_FROM_CHIP, target: str | None = None) -> bytes:
        """The bytes of one transfer after the faults acting on ``line`` at ``t_ns``."""
        seq = self.sequence
        self.sequence = seq + 1
        plan = (self._plans.get((line, target)) if self._plan_for is self.faults else None) if self.faults else ()
        if plan is None:
            plan = self._plan(line, target)
        if plan:                                      # the compiled faults (the usual path)
            clean, t = bytes(data), int(t_ns)
            out, m, acting = _run_plan(plan, clean, t)
            if acting:
                self._record(RawFrameRecord(t, chip, instance, bus, direction, seq, out, clean, m, tuple(acting)))
            elif self.record_all:
                self._record(RawFrameRecord(t, chip, instance, bus, direction, seq, out, clean, b'', ()))
            return out
        if plan is not None:                          # no fault can act here: the bytes pass through
            if self.record_all:
                self._record(RawFrameRecord(int(t_ns), chip, instance, bus, direction, seq, bytes(data),
                                            bytes(data), b'', ()))
            return data
        fn = self._apply_fn or _default_apply_fn()      # a custom fault function (or non-FaultCase faults)
        arr = np.frombuffer(bytes(data), dtype=np.uint8)
        faulted, mask, ids = fn(arr, self.faults, int(t_ns), line, target=target)
        out = np.asarray(faulted, dtype=np.uint8).tobytes()
        if ids or self.record_all:
            m = np.asarray(mask, dtype=np.uint8).tobytes() if ids else b''
            self._record(RawFrameRecord(int(t_ns), chip, instance, bus, direction, seq, out, bytes(data), m,
                                        tuple(ids)))
        return out

    def _record(self, rec: RawFrameRecord) -> None:
        r = self._records
        r.append(rec)
        if len(r) > 2 * self.max_records:
            del r[:len(r) - self.max_records]
        if self.on_record is not None:
            self.on_record(rec)


@dataclass(frozen=True)
class _Step:
    """One fault of a plan, with what apply_bus_faults derives from it per transfer precomputed."""

    fault: FaultCase
    label: str
    mode: int                      # _kernels.MODE_CODES
    step_profile: bool             # profile 'step': envelope 0 means off (no intermittency look-up)
    window: tuple[int, float] | None   # (onset, end) [ns] of a plain step fault (envelope 1 inside)
    start: int
    count: int                     # 0 = to the end of the transfer
    bit_mask: int
    ber: float
    threshold: int                 # _threshold(ber): the bit-error threshold at envelope 1
    key: int                       # hil_faults stream key of the bit errors (uint64 bits as int64)


def _compile(faults: tuple[Any, ...], line: str, target: str | None) -> list[_Step] | None:
    """apply_bus_faults' choice and order of the faults for ``line``/``target``; None when a fault
    is not a hil_faults FaultCase (or the line is unknown: apply_bus_faults says so)."""
    if line not in catalog.LINES or not all(isinstance(f, FaultCase) for f in faults):
        return None
    code = catalog.LINES.index(line) + 1
    chosen = [f for f in faults
              if f.layer == 'communication' and f.mode in BUS_ORDER
              and (target is None or f.target == target)
              and int(f.param('line')) in (0, code)]
    chosen.sort(key=lambda f: (BUS_ORDER.index(f.mode), f.onset_ns, f.label()))
    steps = []
    for f in chosen:
        ber = float(f.params['ber'] if 'ber' in f.params else f.magnitude)
        steps.append(_Step(f, f.label(), MODE_CODES[f.mode], (f.profile or 'step') == 'step', _plain_window(f),
                           int(f.param('byte_offset')), int(f.param('byte_count')), int(f.param('bit_mask')) & 0xFF,
                           ber, _threshold(ber),
                           _as_int64(profile.stream_key(f.seed, 'bus', f.mode, f.target, line, f.onset_ns))))
    return steps


def _threshold(p: float) -> int:
    """Bit-error probability clipped to [0, 1] as the kernel's integer threshold ceil(p 2**53)
    (0: no bit can flip, as apply_bus_faults skips p <= 0)."""
    p = min(max(p, 0.0), 1.0)
    return math.ceil(p * _TWO53) if p > 0.0 else 0


def _as_int64(u: int) -> int:
    return u - (1 << 64) if u >= 1 << 63 else u


def _plain_window(f: FaultCase) -> tuple[int, float] | None:
    """FaultCase.envelope_at of a step fault without intermittency is 1 in [onset, end), else 0."""
    if (f.profile or 'step') != 'step' or (f.intermittency or 'none') != 'none':
        return None
    return f.onset_ns, math.inf if f.end_ns is None else f.end_ns


def _run_plan(plan: list[_Step], data: bytes, t_ns: int) -> tuple[bytes, bytes, list[str]]:
    """(faulted bytes, flip mask, acting fault ids) of one transfer, as apply_bus_faults."""
    n = len(data)
    out: bytearray | None = None
    mask = bytearray()
    acting: list[str] = []
    for st in plan:
        w = st.window
        env = (1.0 if w[0] <= t_ns < w[1] else 0.0) if w is not None else st.fault.envelope_at(t_ns)
        if env == 0.0 and (st.step_profile or not bool(st.fault.active(np.array([t_ns]))[0])):
            continue                                  # outside the window or intermittently off
        if st.start >= n or not st.bit_mask:
            continue                                  # selects no bit of this transfer
        acting.append(st.label)
        threshold = st.threshold if env == 1.0 else _threshold(st.ber * env)
        if st.mode == 0 and not threshold:
            continue
        if out is None:
            out, mask = bytearray(data), bytearray(n)
        apply_fault_bits(out, mask, data, st.start, n if st.count == 0 else min(st.start + st.count, n),
                         st.bit_mask, st.mode, st.key, t_ns, threshold)
    if out is None:
        return data, bytes(n), acting
    return bytes(out), bytes(mask), acting


def _q(x: np.ndarray) -> np.ndarray:
    """Gaussian tail probability P(N(0,1) > x)."""
    return 0.5 * np.vectorize(math.erfc)(np.asarray(x, dtype=np.float64) / math.sqrt(2.0))


def ber_from_noise(noise_rms_v: float | np.ndarray, family: str = 'lvcmos33', *,
                   vcc_v: float | None = None, v_off_max_v: float | None = None,
                   v_on_min_v: float | None = None) -> np.ndarray:
    """Bit error rate of a line whose levels (0 V and Vcc) carry Gaussian noise of ``noise_rms_v``.

    A high level is misread when it drops below V_on(min): fully below V_off(max), at random
    (probability 1/2) inside the non-usable band; a low level symmetrically. Equiprobable bits:
    ``BER = (P_high_err + P_low_err) / 2``. Thresholds from ``family`` (:data:`LOGIC_FAMILIES`)
    unless given. Scalar or array input; returns an array of the same shape.
    """
    if family not in LOGIC_FAMILIES:
        raise BridgeError(f'family: unknown logic family {family!r}; allowed {sorted(LOGIC_FAMILIES)}')
    vcc, v_off, v_on = LOGIC_FAMILIES[family]
    vcc = vcc if vcc_v is None else vcc_v
    v_off = v_off if v_off_max_v is None else v_off_max_v
    v_on = v_on if v_on_min_v is None else v_on_min_v
    if not 0.0 < v_off < v_on < vcc:
        raise BridgeError('thresholds: need 0 < V_off(max) < V_on(min) < Vcc')
    sigma = np.asarray(noise_rms_v, dtype=np.float64)
    if np.any(sigma < 0):
        raise BridgeError('noise_rms_v: must be >= 0 V')
    s = np.where(sigma > 0, sigma, 1e-300)           # no noise: every tail probability is 0
    # high level: below v_off -> error; between v_off and v_on -> error with probability 1/2
    p_hi_below_off = _q((vcc - v_off) / s)
    p_hi_band = _q((vcc - v_on) / s) - p_hi_below_off
    p_lo_above_on = _q(v_on / s)
    p_lo_band = _q(v_off / s) - p_lo_above_on
    return 0.5 * ((p_hi_below_off + 0.5 * p_hi_band) + (p_lo_above_on + 0.5 * p_lo_band))
