"""Virtual SPI/I2C bus over a local socket (Unix socket or TCP on 127.0.0.1), see docs/bus_socket.md.

Design: a small binary request/response protocol, one request in flight per connection, served
by one thread with ``selectors``; every transaction runs under one lock (the node feeding samples
into the chips takes the same :attr:`VirtualBusServer.lock`). Requests carry the sim time ``t_ns``
or ``CLOCK_NOW`` to use the server's clock callable. A malformed request gets ``BAD_REQUEST`` and
the connection is closed; it changes no chip state.
"""

from __future__ import annotations

import json
import os
import selectors
import socket
import struct
import threading
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import BridgeError
from .i2c import I2cBus
from .spi import SpiBus

__all__ = ['VirtualBusServer', 'VirtualBusClient', 'Reply', 'OP', 'STATUS', 'CLOCK_NOW', 'REQ', 'REP']

MAGIC = b'VB'
VERSION = 1
REQ = struct.Struct('<2sBBHBBQHH')     # magic, version, op, seq, bus, target, t_ns, n_read, length
REP = struct.Struct('<2sBBHBBQH')      # magic, version, op|0x80, seq, status, 0, t_ns, length
OP = {'SPI_TRANSFER': 1, 'I2C_WRITE': 2, 'I2C_READ': 3, 'I2C_WRITE_READ': 4, 'DESCRIBE': 5, 'CLOCK': 6}
STATUS = {'OK': 0, 'NACK': 1, 'NO_DEVICE': 2, 'BAD_REQUEST': 3, 'ERROR': 4}
CLOCK_NOW = 0xFFFF_FFFF_FFFF_FFFF


@dataclass(frozen=True)
class Reply:
    op: int
    seq: int
    status: int
    t_ns: int
    payload: bytes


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
    """

    def __init__(self, spi: dict[int, SpiBus] | None = None, i2c: dict[int, I2cBus] | None = None,
                 address: tuple[str, int] | str = ('127.0.0.1', 0), clock_ns: Callable[[], int] | None = None,
                 before: Callable[[int], None] | None = None) -> None:
        self.spi = dict(spi or {})
        self.i2c = dict(i2c or {})
        self.clock_ns = clock_ns
        self.before = before
        self.lock = threading.Lock()
        self._last_t_ns = 0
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
        self.bad_requests = 0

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
        self._sel.close()
        if self._unix_path and os.path.exists(self._unix_path):
            os.unlink(self._unix_path)

    def __enter__(self) -> VirtualBusServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ serving
    def _run(self) -> None:
        buffers: dict[socket.socket, bytearray] = {}
        while not self._stop.is_set():
            for key, _ in self._sel.select(timeout=0.05):
                if key.data is None:
                    try:
                        conn, _ = self._sock.accept()
                    except BlockingIOError:
                        continue
                    conn.setblocking(False)
                    self._sel.register(conn, selectors.EVENT_READ, 'client')
                    buffers[conn] = bytearray()
                    continue
                conn = key.fileobj  # type: ignore[assignment]
                try:
                    chunk = conn.recv(65536)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    chunk = b''
                if not chunk:
                    self._close(conn, buffers)
                    continue
                buf = buffers[conn]
                buf += chunk
                if not self._drain(conn, buf):
                    self._close(conn, buffers)

    def _close(self, conn: socket.socket, buffers: dict[socket.socket, bytearray]) -> None:
        self._sel.unregister(conn)
        buffers.pop(conn, None)
        conn.close()

    def _drain(self, conn: socket.socket, buf: bytearray) -> bool:
        while len(buf) >= REQ.size:
            magic, ver, op, seq, bus, target, t_ns, n_read, length = REQ.unpack_from(buf)
            if magic != MAGIC or ver != VERSION:
                self.bad_requests += 1
                self._send(conn, REP.pack(MAGIC, VERSION, 0x80, 0, STATUS['BAD_REQUEST'], 0, 0, 0))
                return False
            if len(buf) < REQ.size + length:
                return True
            payload = bytes(buf[REQ.size:REQ.size + length])
            del buf[:REQ.size + length]
            status, t_used, out = self.handle(op, bus, target, t_ns, n_read, payload)
            self._send(conn, REP.pack(MAGIC, VERSION, op | 0x80, seq, status, 0, t_used, len(out)) + out)
        return True

    @staticmethod
    def _send(conn: socket.socket, data: bytes) -> None:
        conn.setblocking(True)
        try:
            conn.sendall(data)
        finally:
            conn.setblocking(False)

    def handle(self, op: int, bus: int, target: int, t_ns: int, n_read: int, payload: bytes
               ) -> tuple[int, int, bytes]:
        """Execute one request: (status, t_ns used, reply payload). Never raises."""
        with self.lock:
            if t_ns == CLOCK_NOW:
                t_ns = int(self.clock_ns()) if self.clock_ns is not None else self._last_t_ns
            if op == OP['CLOCK']:
                return STATUS['OK'], t_ns, b''
            if op == OP['DESCRIBE']:
                desc = {'version': VERSION,
                        'spi': {str(k): {'mode': b.mode, 'clock_hz': b.clock_hz, 'chip_selects': b.chip_selects}
                                for k, b in self.spi.items()},
                        'i2c': {str(k): {'clock_hz': b.clock_hz, 'addresses': b.addresses}
                                for k, b in self.i2c.items()}}
                return STATUS['OK'], t_ns, json.dumps(desc).encode()
            if t_ns < self._last_t_ns:
                return STATUS['ERROR'], t_ns, b'time went backwards'
            try:
                if self.before is not None:
                    self.before(t_ns)
                if op == OP['SPI_TRANSFER']:
                    b = self.spi.get(bus)
                    if b is None or target not in b.chip_selects:
                        return STATUS['NO_DEVICE'], t_ns, b''
                    out = b.transfer(target, payload, t_ns)
                    self._last_t_ns = t_ns
                    return STATUS['OK'], t_ns, out
                ib = self.i2c.get(bus)
                if op not in (OP['I2C_WRITE'], OP['I2C_READ'], OP['I2C_WRITE_READ']):
                    self.bad_requests += 1
                    return STATUS['BAD_REQUEST'], t_ns, b'unknown op'
                if ib is None:
                    return STATUS['NO_DEVICE'], t_ns, b''
                if op == OP['I2C_WRITE']:
                    r = ib.write(target, payload, t_ns)
                elif op == OP['I2C_READ']:
                    r = ib.read(target, n_read, t_ns)
                else:
                    r = ib.write_read(target, payload, n_read, t_ns)
                self._last_t_ns = t_ns
                body = r.data if op != OP['I2C_WRITE'] else struct.pack('<H', r.acked_bytes)
                return (STATUS['OK'] if r.ack else STATUS['NACK']), t_ns, body
            except BridgeError as exc:
                return STATUS['ERROR'], t_ns, str(exc).encode()[:1024]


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
        self._sock.sendall(REQ.pack(MAGIC, VERSION, op, self._seq, bus, target, t_ns, n_read, len(payload))
                           + payload)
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
