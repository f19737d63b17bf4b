"""Virtual SPI/I2C bus over a local socket (Unix socket or TCP on 127.0.0.1), see docs/bus_socket.md.

Design: a small binary request/response protocol served by one thread with ``selectors``; every
transaction runs under one lock (the node feeding samples into the chips takes the same
:attr:`VirtualBusServer.lock`). Requests carry the sim time ``t_ns`` or ``CLOCK_NOW`` to use the
server's clock callable. A malformed request gets ``BAD_REQUEST`` and the connection is closed; it
changes no chip state.

Peers cannot hurt the server or each other: sockets are non-blocking both ways, replies wait in a
bounded per-connection queue (a peer that does not read stops being read), connections take turns
(at most ``TURN_REQUESTS`` answered before the next one's), a reset or broken pipe
closes only that connection, a peer that leaves a request or its replies hanging for
``stall_timeout_s`` or sends nothing for ``idle_timeout_s`` is closed, at most ``max_clients`` are
served. Time is per connection (a connection's stamps must not decrease) and the chips' time is
shared (a request stamped before it is served at it, the reply says when); with a clock, a
request more than ``max_ahead_s`` ahead of it is refused for that client alone. Every such event is
counted in :attr:`VirtualBusServer.stats`.
"""

from __future__ import annotations

import errno
import json
import os
import selectors
import socket
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import BridgeError
from .i2c import I2cBus
from .spi import SpiBus

__all__ = ['VirtualBusServer', 'VirtualBusClient', 'VirtualBusStats', 'Reply', 'OP', 'STATUS', 'CLOCK_NOW',
           'REQ', 'REP', 'pack_request']

MAGIC = b'VB'
VERSION = 1
REQ = struct.Struct('<2sBBHBBQHH')     # magic, version, op, seq, bus, target, t_ns, n_read, length
REP = struct.Struct('<2sBBHBBQH')      # magic, version, op|0x80, seq, status, 0, t_ns, length
OP = {'SPI_TRANSFER': 1, 'I2C_WRITE': 2, 'I2C_READ': 3, 'I2C_WRITE_READ': 4, 'DESCRIBE': 5, 'CLOCK': 6}
STATUS = {'OK': 0, 'NACK': 1, 'NO_DEVICE': 2, 'BAD_REQUEST': 3, 'ERROR': 4}
CLOCK_NOW = 0xFFFF_FFFF_FFFF_FFFF
OUT_LIMIT_BYTES = 256 * 1024           # replies queued per connection before it is no longer read
IN_LIMIT_BYTES = 128 * 1024            # request bytes buffered per connection before it is no longer read
TURN_REQUESTS = 32                     # requests of one connection answered before the others get a turn
_RESET_ERRNOS = (errno.ECONNRESET, errno.EPIPE, errno.ECONNABORTED, errno.ENOTCONN, errno.ETIMEDOUT)


def pack_request(op: int, seq: int = 1, bus: int = 0, target: int = 0, t_ns: int = CLOCK_NOW, n_read: int = 0,
                 payload: bytes = b'') -> bytes:
    """One request on the wire: the header (this protocol's magic and version) and ``payload``."""
    return REQ.pack(MAGIC, VERSION, op, seq, bus, target, t_ns, n_read, len(payload)) + payload


@dataclass(frozen=True)
class Reply:
    op: int
    seq: int
    status: int
    t_ns: int
    payload: bytes


@dataclass
class VirtualBusStats:
    """What the server did with its peers (all counts since start)."""

    connections: int = 0      # accepted and served
    refused: int = 0          # closed at once: max_clients were being served
    closed: int = 0           # orderly closes by the peer
    resets: int = 0           # connection reset / broken pipe / closed with replies unread
    timeouts: int = 0         # closed by the server: idle, or a request / replies left hanging
    bad_requests: int = 0     # bad magic or version (connection closed), unknown op
    backwards: int = 0        # refused: stamped before the same connection's previous request
    ahead: int = 0            # refused: stamped more than max_ahead_s beyond the clock
    internal_errors: int = 0  # an unexpected exception in a chip or hook (answered ERROR)


class _Conn:
    """One peer: its socket, the bytes not yet parsed, the replies not yet sent and its own time."""

    __slots__ = ('sock', 'inbuf', 'outbuf', 'last_t_ns', 'last_io', 'eof', 'closing')

    def __init__(self, sock: socket.socket | None, now: float) -> None:
        self.sock = sock
        self.inbuf = bytearray()
        self.outbuf = bytearray()
        self.last_t_ns = 0                 # this connection's latest explicit stamp
        self.last_io = now                 # last byte in or out
        self.eof = False                   # the peer will send no more
        self.closing = False               # bad request answered: close once the reply is out


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError('virtual bus: connection closed')
        buf += chunk
    return bytes(buf)


class VirtualBusServer:
    """Serves ``spi`` and ``i2c`` buses (dicts bus index -> bus) on ``address``.

    ``address`` is ``('127.0.0.1', port)`` (port 0 = any free port) or a filesystem path for a Unix
    socket. ``clock_ns`` gives the time for requests with ``t_ns = CLOCK_NOW`` and for CLOCK;
    ``before`` is called with ``t_ns`` before each transaction (e.g. to push samples up to then).
    ``max_ahead_s`` (with ``clock_ns``): requests stamped further ahead of the clock are refused;
    ``clock_name`` names that clock in the refusal. ``max_clients`` peers are served at once (more
    are closed at once); a peer silent for ``idle_timeout_s`` with nothing pending, or leaving a
    request unfinished or its replies unread for ``stall_timeout_s``, is closed (0 = never).
    """

    def __init__(self, spi: dict[int, SpiBus] | None = None, i2c: dict[int, I2cBus] | None = None,
                 address: tuple[str, int] | str = ('127.0.0.1', 0), clock_ns: Callable[[], int] | None = None,
                 before: Callable[[int], None] | None = None, *, max_ahead_s: float | None = None,
                 clock_name: str = 'server', max_clients: int = 32, idle_timeout_s: float = 60.0,
                 stall_timeout_s: float = 5.0, mono_s: Callable[[], float] = time.monotonic) -> None:
        if max_ahead_s is not None and not 0.0 <= float(max_ahead_s) <= 3600.0:
            raise BridgeError(f'max_ahead_s: {max_ahead_s!r} not allowed (allowed: 0..3600 s, or None = no limit)')
        if not 1 <= int(max_clients) <= 1024:
            raise BridgeError(f'max_clients: {max_clients!r} not allowed (allowed: 1..1024)')
        for name, v in (('idle_timeout_s', idle_timeout_s), ('stall_timeout_s', stall_timeout_s)):
            if not 0.0 <= float(v) <= 86400.0:
                raise BridgeError(f'{name}: {v!r} not allowed (allowed: 0..86400 s, 0 = never)')
        self.spi = dict(spi or {})
        self.i2c = dict(i2c or {})
        self.clock_ns = clock_ns
        self.before = before
        self.max_ahead_ns = None if max_ahead_s is None else int(float(max_ahead_s) * 1e9)
        self.clock_name = clock_name
        self.max_clients = int(max_clients)
        self.idle_timeout_s = float(idle_timeout_s)
        self.stall_timeout_s = float(stall_timeout_s)
        self._mono = mono_s
        self.lock = threading.Lock()
        self.stats = VirtualBusStats()
        self._last_t_ns = 0                  # the chips' time: the latest time a transaction used
        self._direct = _Conn(None, 0.0)      # the time of callers of handle() without a connection
        self._conns: dict[socket.socket, _Conn] = {}
        self._ready: dict[_Conn, None] = {}  # connections with whole requests left over from their turn
        self._next_expire = 0.0
        if isinstance(address, str):
            if os.path.exists(address):
                raise BridgeError(f'address: {address} exists; remove it or choose another socket path')
            self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            self._sock.bind(address)
            self._unix_path: str | None = address
        else:
            host, port = address
            if host not in ('127.0.0.1', 'localhost'):
                raise BridgeError(f'address: host {host!r} refused; the virtual bus binds 127.0.0.1 only')
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._sock.bind(('127.0.0.1', int(port)))
            self._unix_path = None
        self._sock.listen(8)
        self._sock.setblocking(False)
        self.address = self._sock.getsockname()
        self._sel = selectors.DefaultSelector()
        self._sel.register(self._sock, selectors.EVENT_READ, None)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def bad_requests(self) -> int:
        return self.stats.bad_requests

    @property
    def clients(self) -> int:
        """Connections being served now."""
        return len(self._conns)

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> VirtualBusServer:
        self._thread = threading.Thread(target=self._run, name='virtual-bus', daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        for key in list(self._sel.get_map().values()):
            try:
                key.fileobj.close()  # type: ignore[union-attr]
            except OSError:
                pass
        self._conns.clear()
        self._sel.close()
        if self._unix_path and os.path.exists(self._unix_path):
            os.unlink(self._unix_path)

    def __enter__(self) -> VirtualBusServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ serving
    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                events = self._sel.select(timeout=0.0 if self._ready else 0.05)
            except InterruptedError:
                continue
            except (OSError, ValueError):    # the selector was closed under us
                return
            now = self._mono()
            turns = [(key.data, mask) for key, mask in events if key.data is not None]
            if len(turns) < len(events):
                self._accept(now)
            seen = {c for c, _ in turns}
            turns += [(c, 0) for c in list(self._ready) if c not in seen]
            for c, mask in turns:
                try:
                    self._service(c, mask, now)
                except OSError as exc:      # reset, broken pipe: this peer is gone, the others are not
                    self._drop(c, 'resets' if exc.errno in _RESET_ERRNOS else 'internal_errors')
                except Exception:  # noqa: BLE001 - no peer may stop the serving thread
                    self._drop(c, 'internal_errors')
            if now >= self._next_expire:
                self._next_expire = now + 0.05
                self._expire(now)

    def _accept(self, now: float) -> None:
        while True:
            try:
                sock, _ = self._sock.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:                  # e.g. out of file descriptors: try again next round
                return
            if len(self._conns) >= self.max_clients:
                self.stats.refused += 1
                sock.close()
                continue
            sock.setblocking(False)
            if sock.family == socket.AF_INET:
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            c = _Conn(sock, now)
            self._conns[sock] = c
            self._sel.register(sock, selectors.EVENT_READ, c)
            self.stats.connections += 1

    def _service(self, c: _Conn, mask: int, now: float) -> None:
        self._ready.pop(c, None)
        if c.sock is None:
            return
        if mask & selectors.EVENT_READ and not (c.eof or c.closing) and len(c.inbuf) < IN_LIMIT_BYTES:
            try:
                chunk = c.sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                chunk = None
            if chunk == b'':
                c.eof = True                 # the peer sends no more; its queued requests are still answered
            elif chunk:
                c.inbuf += chunk
                c.last_io = now
        self._drain(c)
        if c.outbuf:
            try:
                n = c.sock.send(c.outbuf)
            except (BlockingIOError, InterruptedError):
                n = 0
            if n:
                del c.outbuf[:n]
                c.last_io = now
        if not c.outbuf and (c.closing or (c.eof and not self._complete(c.inbuf))):
            self._drop(c, None if c.closing else 'closed')
            return
        full = len(c.outbuf) >= OUT_LIMIT_BYTES
        if not (full or c.closing) and self._complete(c.inbuf):
            self._ready[c] = None            # more whole requests: its next turn comes after the others'
        reading = not (c.eof or c.closing or full) and len(c.inbuf) < IN_LIMIT_BYTES
        events = (selectors.EVENT_READ if reading else 0) | (selectors.EVENT_WRITE if c.outbuf else 0)
        if events and events != self._sel.get_key(c.sock).events:   # 0: it is in _ready, served next round
            self._sel.modify(c.sock, events, c)

    @staticmethod
    def _complete(buf: bytearray) -> bool:
        """True when ``buf`` holds at least one whole request (or a header that will be refused)."""
        if len(buf) < REQ.size:
            return False
        if buf[:2] != MAGIC or buf[2] != VERSION:
            return True
        return len(buf) >= REQ.size + struct.unpack_from('<H', buf, 18)[0]

    def _drain(self, c: _Conn) -> None:
        """Answer up to TURN_REQUESTS whole requests in ``c.inbuf`` while its reply queue has room."""
        buf = c.inbuf
        for _ in range(TURN_REQUESTS):
            if c.closing or len(c.outbuf) >= OUT_LIMIT_BYTES or len(buf) < REQ.size:
                return
            magic, ver, op, seq, bus, target, t_ns, n_read, length = REQ.unpack_from(buf)
            if magic != MAGIC or ver != VERSION:
                self.stats.bad_requests += 1
                c.outbuf += REP.pack(MAGIC, VERSION, 0x80, 0, STATUS['BAD_REQUEST'], 0, 0, 0)
                c.closing = True
                buf.clear()
                return
            if len(buf) < REQ.size + length:
                return
            payload = bytes(buf[REQ.size:REQ.size + length])
            del buf[:REQ.size + length]
            status, t_used, out = self.handle(op, bus, target, t_ns, n_read, payload, c)
            c.outbuf += REP.pack(MAGIC, VERSION, (op | 0x80) & 0xFF, seq, status, 0, t_used, len(out)) + out

    def _expire(self, now: float) -> None:
        for c in list(self._conns.values()):
            quiet = now - c.last_io
            pending = bool(c.outbuf) or bool(c.inbuf)
            if pending and self.stall_timeout_s > 0 and quiet > self.stall_timeout_s:
                self._drop(c, 'timeouts')
            elif not pending and self.idle_timeout_s > 0 and quiet > self.idle_timeout_s:
                self._drop(c, 'timeouts')

    def _drop(self, c: _Conn, counter: str | None) -> None:
        self._ready.pop(c, None)
        if c.sock is None:
            return
        self._conns.pop(c.sock, None)
        try:
            self._sel.unregister(c.sock)
        except (KeyError, ValueError):
            pass
        try:
            c.sock.close()
        except OSError:
            pass
        c.sock = None
        if counter is not None:
            setattr(self.stats, counter, getattr(self.stats, counter) + 1)

    # ------------------------------------------------------------------ one request
    def handle(self, op: int, bus: int, target: int, t_ns: int, n_read: int, payload: bytes,
               conn: _Conn | None = None) -> tuple[int, int, bytes]:
        """Execute one request of connection ``conn`` (None: a caller without one):
        (status, t_ns used, reply payload). Never raises."""
        c = conn if conn is not None else self._direct
        with self.lock:
            try:
                return self._execute(c, op, bus, target, t_ns, n_read, payload)
            except BridgeError as exc:
                return STATUS['ERROR'], self._last_t_ns, str(exc).encode()[:1024]
            except Exception as exc:  # noqa: BLE001 - a chip or hook failing answers ERROR, counted
                self.stats.internal_errors += 1
                return STATUS['ERROR'], self._last_t_ns, f'internal error: {type(exc).__name__}'.encode()

    def _clock(self) -> int:
        return int(self.clock_ns()) if self.clock_ns is not None else self._last_t_ns

    def _execute(self, c: _Conn, op: int, bus: int, target: int, t_ns: int, n_read: int, payload: bytes
                 ) -> tuple[int, int, bytes]:
        if op == OP['CLOCK']:
            return STATUS['OK'], self._clock(), b''
        if op == OP['DESCRIBE']:
            desc = {'version': VERSION,
                    'spi': {str(k): {'mode': b.mode, 'clock_hz': b.clock_hz, 'chip_selects': b.chip_selects}
                            for k, b in self.spi.items()},
                    'i2c': {str(k): {'clock_hz': b.clock_hz, 'addresses': b.addresses}
                            for k, b in self.i2c.items()}}
            return STATUS['OK'], self._clock() if t_ns == CLOCK_NOW else t_ns, json.dumps(desc).encode()
        if op not in (OP['SPI_TRANSFER'], OP['I2C_WRITE'], OP['I2C_READ'], OP['I2C_WRITE_READ']):
            self.stats.bad_requests += 1
            return STATUS['BAD_REQUEST'], self._last_t_ns if t_ns == CLOCK_NOW else t_ns, b'unknown op'
        if t_ns == CLOCK_NOW:
            t = self._clock()
        else:
            t = int(t_ns)
            if t < c.last_t_ns:
                self.stats.backwards += 1
                return (STATUS['ERROR'], t, f'time went backwards: t_ns {t} before {c.last_t_ns}, the previous '
                        'request of this connection'.encode())
            if self.max_ahead_ns is not None and self.clock_ns is not None:
                clock = int(self.clock_ns())
                if t > clock + self.max_ahead_ns:
                    self.stats.ahead += 1
                    return (STATUS['ERROR'], t, f't_ns {t} more than {self.max_ahead_ns / 1e9:g} s ahead of the '
                            f'{self.clock_name} clock ({clock} ns); this request changed nothing'.encode())
            c.last_t_ns = t
        t = max(t, self._last_t_ns)             # the chips' time is shared: no earlier than the last transaction
        if self.before is not None:
            self.before(t)
        if op == OP['SPI_TRANSFER']:
            b = self.spi.get(bus)
            if b is None or target not in b.chip_selects:
                return STATUS['NO_DEVICE'], t, b''
            out = b.transfer(target, payload, t)
            self._last_t_ns = t
            return STATUS['OK'], t, out
        ib = self.i2c.get(bus)
        if ib is None:
            return STATUS['NO_DEVICE'], t, b''
        if op == OP['I2C_WRITE']:
            r = ib.write(target, payload, t)
        elif op == OP['I2C_READ']:
            r = ib.read(target, n_read, t)
        else:
            r = ib.write_read(target, payload, n_read, t)
        self._last_t_ns = t
        body = r.data if op != OP['I2C_WRITE'] else struct.pack('<H', r.acked_bytes)
        return (STATUS['OK'] if r.ack else STATUS['NACK']), t, body


class VirtualBusClient:
    """Blocking client for the protocol (tests, Python drivers, and a reference for C clients)."""

    def __init__(self, address: tuple[str, int] | str, timeout_s: float = 5.0) -> None:
        if isinstance(address, str):
            self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        else:
            if address[0] not in ('127.0.0.1', 'localhost'):
                raise BridgeError('address: the virtual bus client connects to 127.0.0.1 only')
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            address = ('127.0.0.1', int(address[1]))
        self._sock.settimeout(timeout_s)
        self._sock.connect(address)
        self._seq = 0

    def request(self, op: int, bus: int = 0, target: int = 0, t_ns: int = CLOCK_NOW, n_read: int = 0,
                payload: bytes = b'') -> Reply:
        self._seq = (self._seq + 1) & 0xFFFF
        self._sock.sendall(pack_request(op, self._seq, bus, target, t_ns, n_read, payload))
        magic, ver, rop, seq, status, _, t_used, length = REP.unpack(_recv_exact(self._sock, REP.size))
        body = _recv_exact(self._sock, length) if length else b''
        return Reply(rop & 0x7F, seq, status, t_used, body)

    def spi_transfer(self, bus: int, cs: int, mosi: bytes, t_ns: int = CLOCK_NOW) -> bytes:
        r = self.request(OP['SPI_TRANSFER'], bus, cs, t_ns, 0, mosi)
        if r.status != STATUS['OK']:
            raise BridgeError(f'spi_transfer: status {r.status} {r.payload!r}')
        return r.payload

    def i2c_write(self, bus: int, address: int, data: bytes, t_ns: int = CLOCK_NOW) -> Reply:
        return self.request(OP['I2C_WRITE'], bus, address, t_ns, 0, data)

    def i2c_read(self, bus: int, address: int, n: int, t_ns: int = CLOCK_NOW) -> Reply:
        return self.request(OP['I2C_READ'], bus, address, t_ns, n)

    def i2c_write_read(self, bus: int, address: int, data: bytes, n: int, t_ns: int = CLOCK_NOW) -> Reply:
        return self.request(OP['I2C_WRITE_READ'], bus, address, t_ns, n, data)

    def describe(self) -> dict:
        return json.loads(self.request(OP['DESCRIBE']).payload)

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> VirtualBusClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
