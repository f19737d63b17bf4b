"""u-blox NEO-M8N GNSS receiver on UART: configuration state machine and UBX/NMEA output.

Design: a pure state machine with explicit time. ``receive(data, t_ns)`` takes the bytes the chip's
UART receiver decoded (the UART link decides whether they arrived intact at the chip's baud);
``transmit(t_ns)`` returns the chunks whose transmission finished by ``t_ns``, each tagged with the
baud it was sent at, so the link can garble chunks the host samples at another baud.

Behaviour (u-blox 8 / M8 protocol 18, what PX4, ArduPilot and gpsd rely on):
- power-on: 9600 baud, UBX + NMEA in and out, NMEA GGA/GLL/GSA/GSV/RMC/VTG at 1 Hz, TXT banner;
- CFG-VALSET/VALGET/VALDEL (generation 9) -> ACK-NAK (PX4 then falls back to CFG-PRT);
- CFG-PRT: ACK at the old baud, then the new baud and protocol masks take effect (also for a
  baud change, where PX4 expects no ACK but reads the buffer anyway); polls answered; while chunks
  at the old baud are still queued, ``tx_baud_settled`` is False (the FPGA path sends the new baud
  only after them);
- CFG-MSG 2-byte poll, 3-byte (current port) and 8-byte (per port) forms; rate 0 turns a message off;
  a rate > 0 for a message it does not send is NAKed (every ACKed message is sent at its rate:
  NAV-PVT/POSECEF/POSLLH/SOL/VELECEF/VELNED/STATUS/DOP/TIMEGPS/TIMEUTC/TIMELS/SAT/SVINFO/EOE, MON-HW,
  the NMEA set);
- CFG-RATE (measRate >= 25 ms, navRate >= 1), CFG-NAV5, CFG-GNSS, CFG-SBAS, other CFG: stored + ACK;
- MON-VER / MON-HW / NAV-* polls answered; $PUBX,41 (port config) and $PUBX,40 (NMEA rates);
- navigation epochs at multiples of measRate x navRate on the sim clock; each enabled message is
  sent every ``rate`` epochs from the latest solution at or before the epoch;
- the TX buffer holds 4 KiB: a message that does not fit behind the backlog is dropped (counted).
"""

from __future__ import annotations

import dataclasses
import struct
from dataclasses import dataclass
from datetime import UTC, datetime

from ..errors import BridgeError
from . import nmea, ubx
from .ubx import MSG, GnssSolution, UbxParser, ubx_frame

__all__ = ['UbloxM8n', 'TxChunk', 'STANDARD_BAUDS']

STANDARD_BAUDS = (4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)
PROTO_UBX, PROTO_NMEA, PROTO_RTCM3 = 0x01, 0x02, 0x20
TX_BUFFER_BYTES = 4096
BITS_PER_CHAR = 10                                  # 8N1
NMEA_CLASS = 0xF0
UART1 = 1
# the epoch's output order (NAV-EOE closes the navigation messages of an epoch, as on the receiver)
_UBX_OUTPUT_ORDER = ('NAV-PVT', 'NAV-POSECEF', 'NAV-POSLLH', 'NAV-SOL', 'NAV-VELECEF', 'NAV-VELNED',
                     'NAV-STATUS', 'NAV-DOP', 'NAV-TIMEGPS', 'NAV-TIMEUTC', 'NAV-TIMELS', 'NAV-SAT', 'NAV-SVINFO',
                     'NAV-EOE', 'MON-HW')
_UBX_BUILDERS = {
    'NAV-PVT': ubx.nav_pvt, 'NAV-STATUS': ubx.nav_status, 'NAV-DOP': ubx.nav_dop, 'NAV-SAT': ubx.nav_sat,
    'NAV-SVINFO': ubx.nav_svinfo, 'NAV-POSLLH': ubx.nav_posllh, 'NAV-SOL': ubx.nav_sol,
    'NAV-VELNED': ubx.nav_velned, 'NAV-TIMEUTC': ubx.nav_timeutc, 'NAV-TIMEGPS': ubx.nav_timegps,
    'NAV-POSECEF': ubx.nav_posecef, 'NAV-VELECEF': ubx.nav_velecef, 'NAV-TIMELS': ubx.nav_timels,
    'NAV-EOE': ubx.nav_eoe,
}
_UBX_PERIODIC = {MSG[m] for m in _UBX_OUTPUT_ORDER}
_NAV5_DEFAULT = struct.pack('<HBBiIbBHHHHBBBB2sHB5s', 0xFFFF, 0, 3, 0, 10000, 5, 0, 250, 250, 100, 300,
                            0, 60, 0, 0, b'\0\0', 0, 0, b'\0' * 5)
_GNSS_DEFAULT = bytes([0, 32, 32, 4]) + b''.join(
    struct.pack('<BBBBI', gid, res, mx, 0, flags) for gid, res, mx, flags in
    ((0, 8, 16, 0x01010001), (1, 1, 3, 0x01010001), (5, 0, 3, 0x01010001), (6, 8, 14, 0x01010001)))


@dataclass(frozen=True)
class TxChunk:
    """Bytes the chip put on its TX line: transmission ends at ``t_ns`` [ns], sent at ``baud``."""

    t_ns: int
    data: bytes
    baud: int


class UbloxM8n:
    """NEO-M8N emulator (UART1).

    Parameters
    ----------
    utc_start: UTC time at sim time 0 (GPS time = UTC + 18 s).
    baud: power-on baud rate (9600 on an M8N with default configuration).
    """

    def __init__(self, utc_start: datetime = datetime(2025, 6, 1, 12, 0, 0, tzinfo=UTC),
                 baud: int = 9600) -> None:
        if baud not in STANDARD_BAUDS:
            raise BridgeError(f'baud: {baud} not supported; allowed {STANDARD_BAUDS}')
        if utc_start.tzinfo is None:
            raise BridgeError('utc_start: must be timezone-aware (UTC)')
        self.utc_start = utc_start
        self.baud = baud
        self.in_proto = PROTO_UBX | PROTO_NMEA
        self.out_proto = PROTO_UBX | PROTO_NMEA
        self.meas_rate_ms, self.nav_rate, self.time_ref = 1000, 1, 1
        self.rates: dict[tuple[int, int], int] = {(NMEA_CLASS, i): 1 for i in nmea.NMEA_MSG_IDS.values()}
        self.cfg_store: dict[tuple[int, int], bytes] = {MSG['CFG-NAV5']: _NAV5_DEFAULT,
                                                        MSG['CFG-GNSS']: _GNSS_DEFAULT}
        self._solutions: list[GnssSolution] = []
        self._report = ubx.ReceiverReport()
        self._parser = UbxParser()
        self._line = bytearray()
        self._tx: list[TxChunk] = []
        self._line_free_ns = 0
        self._epoch_index: int | None = None
        self._t_last_ns = 0  # the chip's clock: the latest time it was driven at
        self._banner_sent = False
        self.tx_dropped = 0
        self.log: list[tuple[int, str]] = []        # (t_ns, event) of configuration traffic

    # ------------------------------------------------------------------ inputs
    def set_solution(self, sol: GnssSolution) -> None:
        """The receiver's latest navigation solution (kept in order; used from its ``t_ns`` on). An
        epoch without fix (NaN lat/lon too) is reported as the receiver does (``ubx.receiver_report``)."""
        sol = self._report.report(sol)
        if self._solutions and sol.t_ns < self._solutions[-1].t_ns:
            self._solutions = [s for s in self._solutions if s.t_ns <= sol.t_ns]
        self._solutions.append(sol)
        if len(self._solutions) > 64:
            del self._solutions[:-64]

    def receive(self, data: bytes, t_ns: int) -> None:
        """Bytes decoded by the chip's UART receiver at ``t_ns`` (UBX frames and NMEA lines); a stamp
        before the chip's clock is taken at it (the UART is one stream, its clock never goes back)."""
        t_ns = self._advance(t_ns)
        for cls, mid, payload in self._parser.feed(bytes(data)):
            if self.in_proto & PROTO_UBX:
                self._on_ubx(cls, mid, payload, t_ns)
        self._line += self._parser.take_other()
        while True:
            i = self._line.find(b'\n')
            if i < 0:
                if len(self._line) > 256:
                    self._line.clear()
                break
            raw = bytes(self._line[:i + 1])
            del self._line[:i + 1]
            j = raw.find(b'$')
            if j >= 0 and self.in_proto & PROTO_NMEA:
                self._on_nmea(raw[j:].strip(), t_ns)

    # ------------------------------------------------------------------ output
    def transmit(self, t_ns: int) -> list[TxChunk]:
        """Chunks whose transmission ended at or before ``t_ns`` (epochs up to ``t_ns`` included); a
        time before the chip's clock is taken at it."""
        t_ns = self._advance(t_ns)
        if not self._banner_sent:
            self._banner_sent = True
            if self.out_proto & PROTO_NMEA:
                for text in ('u-blox AG - www.u-blox.com', 'HW UBX-M8030 00080000',
                             'ROM CORE 3.01 (107888)', 'PROTVER=18.00'):
                    self._queue(nmea.txt(text), 0)          # power-on at sim time 0
        self._run_epochs(int(t_ns))
        ready = [c for c in self._tx if c.t_ns <= t_ns]
        self._tx = [c for c in self._tx if c.t_ns > t_ns]
        return ready

    def transmit_bytes(self, t_ns: int) -> bytes:
        """Convenience: the payload of :meth:`transmit`, concatenated (baud ignored)."""
        return b''.join(c.data for c in self.transmit(t_ns))

    @property
    def tx_baud_settled(self) -> bool:
        """No queued output at a baud other than the current one (a baud change has reached the line)."""
        return all(c.baud == self.baud for c in self._tx)

    @property
    def epoch_period_ns(self) -> int:
        return self.meas_rate_ms * self.nav_rate * 1_000_000

    # ------------------------------------------------------------------ internals
    def _advance(self, t_ns: int) -> int:
        """The chip's clock moved to ``t_ns`` (never back): the time the call is taken at."""
        self._t_last_ns = max(int(t_ns), self._t_last_ns)
        return self._t_last_ns

    def _queue(self, data: bytes, t_ns: int) -> None:
        start = max(t_ns, self._line_free_ns)
        char_ns = BITS_PER_CHAR * 1_000_000_000 // self.baud
        backlog = (start - t_ns) // char_ns
        if backlog + len(data) > TX_BUFFER_BYTES:
            self.tx_dropped += 1
            return
        end = start + len(data) * char_ns
        self._line_free_ns = end
        self._tx.append(TxChunk(end, data, self.baud))

    def _solution_at(self, t_ns: int, drop_older: bool = False) -> GnssSolution:
        best = None
        i_best = 0
        for i, s in enumerate(self._solutions):
            if s.t_ns <= t_ns:
                best, i_best = s, i
        if drop_older:
            del self._solutions[:i_best]
        if best is None:
            return GnssSolution(t_ns=t_ns, fix_type=0, fix_ok=False, num_sv=0)
        return dataclasses.replace(best, t_ns=t_ns)

    def _run_epochs(self, t_ns: int) -> None:
        period = self.epoch_period_ns
        k1 = t_ns // period
        k0 = 0 if self._epoch_index is None else self._epoch_index + 1
        k0 = max(k0, k1 - 10)
        for k in range(k0, k1 + 1):
            self._epoch(k, k * period)
        self._epoch_index = k1 if self._epoch_index is None else max(self._epoch_index, k1)

    def _epoch(self, k: int, t_ns: int) -> None:
        sol = self._solution_at(t_ns, drop_older=True)
        if self.out_proto & PROTO_UBX:
            for name in _UBX_OUTPUT_ORDER:
                rate = self.rates.get(MSG[name], 0)
                if rate and k % rate == 0:
                    self._queue(self._ubx_message(name, sol), t_ns)
        if self.out_proto & PROTO_NMEA:
            for name, mid in nmea.NMEA_MSG_IDS.items():
                rate = self.rates.get((NMEA_CLASS, mid), 0)
                if rate and k % rate == 0:
                    self._queue(nmea.NMEA_BUILDERS[name](sol, self.utc_start), t_ns)

    def _ubx_message(self, name: str, sol: GnssSolution) -> bytes:
        payload = ubx.mon_hw(sol) if name == 'MON-HW' else _UBX_BUILDERS[name](sol, self.utc_start)
        return ubx_frame(*MSG[name], payload)

    def _ack(self, cls: int, mid: int, ok: bool, t_ns: int) -> None:
        self._queue(ubx.ack(cls, mid, ok), t_ns)
        self.log.append((t_ns, f'{"ACK" if ok else "NAK"} {cls:02x} {mid:02x}'))

    def _set_port(self, baud: int, in_proto: int, out_proto: int, t_ns: int) -> None:
        self.in_proto, self.out_proto = in_proto, out_proto
        if baud != self.baud:
            # The new baud applies after the queued output (incl. the ACK) has left the UART.
            self._line_free_ns = max(self._line_free_ns, t_ns)
            self.baud = baud
            self.log.append((t_ns, f'baud {baud}'))

    def _prt_payload(self) -> bytes:
        return struct.pack('<BBHIIHHH2s', UART1, 0, 0, 0x08D0, self.baud, self.in_proto, self.out_proto, 0,
                           b'\0\0')

    def _on_ubx(self, cls: int, mid: int, p: bytes, t_ns: int) -> None:
        key = (cls, mid)
        n = len(p)
        self.log.append((t_ns, f'rx {cls:02x} {mid:02x} len {n}'))
        if cls == 0x06:
            if mid in (0x8A, 0x8B, 0x8C):
                self._ack(cls, mid, False, t_ns)
            elif key == MSG['CFG-PRT']:
                self._on_cfg_prt(p, t_ns)
            elif key == MSG['CFG-MSG']:
                self._on_cfg_msg(p, t_ns)
            elif key == MSG['CFG-RATE']:
                if n == 0:
                    self._queue(ubx_frame(cls, mid, struct.pack('<HHH', self.meas_rate_ms, self.nav_rate,
                                                                self.time_ref)), t_ns)
                    return
                if n != 6:
                    self._ack(cls, mid, False, t_ns)
                    return
                meas, nav, ref = struct.unpack('<HHH', p)
                if meas < 25 or nav < 1 or ref > 5:
                    self._ack(cls, mid, False, t_ns)
                    return
                self.meas_rate_ms, self.nav_rate, self.time_ref = meas, nav, ref
                self._epoch_index = None if self._epoch_index is None else t_ns // self.epoch_period_ns
                self._ack(cls, mid, True, t_ns)
            elif key == MSG['CFG-RST']:
                self.log.append((t_ns, 'reset (not acknowledged)'))
            elif n == 0:
                stored = self.cfg_store.get(key)
                if stored is None:
                    self._ack(cls, mid, False, t_ns)
                else:
                    self._queue(ubx_frame(cls, mid, stored), t_ns)
            else:
                if key == MSG['CFG-NAV5'] and n != 36:
                    self._ack(cls, mid, False, t_ns)
                    return
                self.cfg_store[key] = p
                self._ack(cls, mid, True, t_ns)
        elif n == 0 and key == MSG['MON-VER']:
            self._queue(ubx_frame(*MSG['MON-VER'], ubx.mon_ver()), t_ns)
        elif n == 0 and key in {MSG[m] for m in _UBX_OUTPUT_ORDER}:
            name = next(m for m in _UBX_OUTPUT_ORDER if MSG[m] == key)
            self._queue(self._ubx_message(name, self._solution_at(t_ns)), t_ns)

    def _on_cfg_prt(self, p: bytes, t_ns: int) -> None:
        cls, mid = MSG['CFG-PRT']
        if len(p) in (0, 1):
            if len(p) == 0 or p[0] == UART1:
                self._queue(ubx_frame(cls, mid, self._prt_payload()), t_ns)
            else:
                self._queue(ubx_frame(cls, mid, bytes([p[0]]) + bytes(19)), t_ns)
            return
        if len(p) % 20:
            self._ack(cls, mid, False, t_ns)
            return
        blocks = [p[i:i + 20] for i in range(0, len(p), 20)]
        uart = [b for b in blocks if b[0] == UART1]
        if uart:
            port_id, _, _, mode, baud, in_p, out_p, _, _ = struct.unpack('<BBHIIHHH2s', uart[0])
            if baud not in STANDARD_BAUDS:
                self._ack(cls, mid, False, t_ns)
                return
            self._ack(cls, mid, True, t_ns)
            self._set_port(baud, in_p, out_p, t_ns)
        else:
            self._ack(cls, mid, True, t_ns)

    def _on_cfg_msg(self, p: bytes, t_ns: int) -> None:
        cls, mid = MSG['CFG-MSG']
        if len(p) == 2:
            rate = self.rates.get((p[0], p[1]), 0)
            self._queue(ubx_frame(cls, mid, bytes([p[0], p[1], 0, rate, 0, 0, 0, 0])), t_ns)
            return
        if len(p) == 3:
            rate = p[2]
        elif len(p) == 8:
            rate = p[2 + UART1]
        else:
            self._ack(cls, mid, False, t_ns)
            return
        key = (p[0], p[1])
        known = key in _UBX_PERIODIC or (p[0] == NMEA_CLASS and p[1] in nmea.NMEA_MSG_IDS.values())
        if rate and not known:  # a message this emulator does not produce: refused, never a silent ACK
            self._ack(cls, mid, False, t_ns)
            return
        self.rates[key] = rate
        self._ack(cls, mid, True, t_ns)

    def _on_nmea(self, line: bytes, t_ns: int) -> None:
        try:
            text = line.decode('ascii')
        except UnicodeDecodeError:
            return
        star = text.rfind('*')
        if not text.startswith('$') or star < 0 or nmea.nmea_checksum(text[1:star]) != text[star + 1:star + 3].upper():
            self.log.append((t_ns, f'nmea bad checksum {text!r}'))
            return
        f = text[1:star].split(',')
        self.log.append((t_ns, f'rx nmea {f[0]},{f[1] if len(f) > 1 else ""}'))
        if f[0] != 'PUBX' or len(f) < 2:
            return
        try:
            if f[1] == '41' and len(f) >= 7 and int(f[2]) == UART1:
                baud = int(f[5])
                if baud in STANDARD_BAUDS:
                    self._set_port(baud, int(f[3], 16), int(f[4], 16), t_ns)
            elif f[1] == '40' and len(f) >= 9:
                name = f[2].upper()[-3:]
                if name in nmea.NMEA_MSG_IDS:
                    self.rates[(NMEA_CLASS, nmea.NMEA_MSG_IDS[name])] = int(f[4])
        except ValueError:
            self.log.append((t_ns, f'nmea bad field {text!r}'))
