"""Communication faults on the digital signal of one bus transfer (FPGA paper eq. 23-25, 27).

``apply_bus_faults`` takes the bytes of one transfer on one line at one sim time and returns the
faulted bytes. Each fault selects bits: bytes ``byte_offset .. byte_offset + byte_count`` (0 = to the
end) and, in each, the bits of ``bit_mask``. Modes, applied in the order of eq. 27:

- ``noise`` (eq. 23): each selected bit flips with probability ``ber`` (param, else the magnitude;
  scaled by the magnitude profile). A random *level* as in eq. 23 equals a flip with probability
  1/2, so ``ber = 0.5`` reproduces rand([0, 1]) exactly.
- ``open`` (eq. 24): selected bits AND 0.
- ``short`` (eq. 25): selected bits OR 1.

The ``line`` param restricts a fault to one line (``catalog.LINES``; 0 = all). Bit errors are a pure
function of (fault seed, target, line, transfer time, bit index), vectorised over the transfer.
Bits are numbered bit 0 = LSB of byte 0; ``bytes_to_bits``/``bits_to_bytes`` convert to the wire order.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_faults.errors import FaultError
from hil_faults.models import catalog, profile
from hil_faults.models.fault import FaultCase

__all__ = ["BUS_ORDER", "apply_bus_faults", "bits_to_bytes", "bytes_to_bits", "selection_mask"]

U8 = NDArray[np.uint8]
BUS_ORDER: tuple[str, ...] = ("noise", "open", "short")


def _as_u8(data: bytes | bytearray | memoryview | ArrayLike) -> U8:
    if isinstance(data, bytes | bytearray | memoryview):
        return np.frombuffer(bytes(data), dtype=np.uint8).copy()
    arr = np.asarray(data)
    if arr.ndim != 1 or (arr.size and (arr.dtype.kind not in "ui" or arr.min() < 0 or arr.max() > 255)):
        raise FaultError("field 'data': must be bytes or a 1-D array of values 0..255", field="data")
    return arr.astype(np.uint8)


def bytes_to_bits(data: bytes | ArrayLike, bitorder: str = "big") -> U8:
    """(8n,) array of 0/1; 'big' = MSB first (SPI, I2C), 'little' = LSB first (UART)."""
    return np.unpackbits(_as_u8(data), bitorder=bitorder)  # type: ignore[arg-type, call-overload]


def bits_to_bytes(bits: ArrayLike, bitorder: str = "big") -> U8:
    """Inverse of bytes_to_bits; the bit count must be a multiple of 8."""
    b = np.asarray(bits, dtype=np.uint8)
    if b.ndim != 1 or b.size % 8 or np.any(b > 1):
        raise FaultError("field 'bits': must be a 1-D 0/1 array whose length is a multiple of 8",
                         field="bits")
    return np.packbits(b, bitorder=bitorder)  # type: ignore[arg-type, call-overload]


def selection_mask(fault: FaultCase, n_bytes: int) -> U8:
    """(n_bytes,) uint8: the bits of the transfer the fault acts on."""
    sel = np.zeros(n_bytes, dtype=np.uint8)
    start = int(fault.param("byte_offset"))
    count = int(fault.param("byte_count"))
    stop = n_bytes if count == 0 else min(start + count, n_bytes)
    if start < n_bytes:
        sel[start:stop] = np.uint8(int(fault.param("bit_mask")) & 0xFF)
    return sel


def apply_bus_faults(data: bytes | bytearray | ArrayLike, faults: Iterable[FaultCase], t_ns: int,
                     line: str, *, target: str | None = None) -> tuple[U8, U8, list[str]]:
    """Communication faults on one transfer: (faulted bytes, flip_mask = changed bits, acting ids).

    data: the transfer (n,) bytes; faults: any list (non-communication faults, other lines and,
    when ``target`` is given, other targets are ignored); t_ns: transfer sim time; line: one of
    catalog.LINES.
    """
    if line not in catalog.LINES:
        raise FaultError(f"field 'line': unknown bus line {line!r}; allowed: {catalog.allowed(catalog.LINES)}",
                         field="line")
    x = _as_u8(data)
    out = x.copy()
    code = catalog.LINES.index(line) + 1
    t = np.array([int(t_ns)], dtype=np.int64)
    chosen = [f for f in faults
              if f.layer == "communication" and f.mode in BUS_ORDER
              and (target is None or f.target == target)
              and int(f.param("line")) in (0, code)]
    chosen.sort(key=lambda f: (BUS_ORDER.index(f.mode), f.onset_ns, f.label()))
    acting: list[str] = []
    n = x.shape[0]
    for f in chosen:
        env = f.envelope_at(int(t_ns))
        if env == 0.0 and (f.profile or "step") == "step":
            continue  # outside the window or intermittently off
        if env == 0.0 and not bool(f.active(t)[0]):
            continue
        sel = selection_mask(f, n)
        if not sel.any():
            continue
        acting.append(f.label())
        if f.mode == "noise":
            ber = f.params["ber"] if "ber" in f.params else f.magnitude
            p = min(max(ber * env, 0.0), 1.0)
            if p > 0.0:
                key = profile.stream_key(f.seed, "bus", f.mode, f.target, line, f.onset_ns)
                hit = profile.uniform01(key, t, 8 * n)[0] < p  # bit i = bit (i % 8) of byte i // 8
                flips = np.packbits(hit.reshape(n, 8), axis=1, bitorder="little")[:, 0]
                out ^= flips & sel
        elif f.mode == "open":
            out &= ~sel
        else:
            out |= sel
    return out, out ^ x, acting
