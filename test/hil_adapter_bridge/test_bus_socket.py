"""Virtual bus over a local socket: SPI and I2C transactions from an external client."""

import socket
import struct

import numpy as np
import pytest

from hil_adapter_bridge.buses import I2cBus, SpiBus, VirtualBusClient, VirtualBusServer
from hil_adapter_bridge.buses.socket_server import MAGIC, OP, REP, REQ, STATUS
from hil_adapter_bridge.chips import Icm20689, Ist8310, Ms5611
from hil_adapter_bridge.errors import BridgeError

MS = 1_000_000


def make_server(address):
    imu, baro, mag = Icm20689(), Ms5611(), Ist8310()
    spi = SpiBus(mode=3)
    spi.attach(0, imu, target='imu0')
    spi.attach(1, baro, target='baro0')
    i2c = I2cBus()
    i2c.attach(0x0E, mag, target='mag0')
    return VirtualBusServer(spi={0: spi}, i2c={1: i2c}, address=address), imu, mag


@pytest.mark.parametrize('kind', ['tcp', 'unix'])
def test_spi_and_i2c_transactions_round_trip(kind, tmp_path):
    address = ('127.0.0.1', 0) if kind == 'tcp' else str(tmp_path / 'vbus.sock')
    server, imu, mag = make_server(address)
    with server, VirtualBusClient(server.address if kind == 'tcp' else address) as c:
        assert c.spi_transfer(0, 0, b'\xf5\x00', t_ns=0) == b'\x00\x98'
        c.spi_transfer(0, 0, b'\x6b\x01', t_ns=0)
        imu.push_samples(0, np.tile([0.0, 0.0, 1.0], (16, 1)), np.zeros((8, 3)), 25.0)
        raw = c.spi_transfer(0, 0, b'\xc7\x00\x00', t_ns=MS)
        assert int.from_bytes(raw[1:], 'big', signed=True) == round(-np.degrees(1.0) * 131.072)
        r = c.i2c_write_read(1, 0x0E, b'\x00', 1, t_ns=MS)
        assert r.status == STATUS['OK'] and r.payload == b'\x10'
        assert c.i2c_read(1, 0x0C, 1, t_ns=MS).status == STATUS['NACK']
        w = c.i2c_write(1, 0x0E, b'\x0a\x01', t_ns=2 * MS)
        assert w.status == STATUS['OK'] and struct.unpack('<H', w.payload)[0] == 2
        d = c.describe()
        assert d['spi']['0']['chip_selects'] == [0, 1] and d['i2c']['1']['addresses'] == [0x0E]
        assert c.request(OP['SPI_TRANSFER'], bus=5, target=0, t_ns=3 * MS, payload=b'\x00').status == \
            STATUS['NO_DEVICE']
        back = c.request(OP['SPI_TRANSFER'], bus=0, target=0, t_ns=1, payload=b'\xf5\x00')
        assert back.status == STATUS['ERROR'] and b'backwards' in back.payload


def test_a_malformed_request_is_refused_and_changes_nothing():
    server, imu, _ = make_server(('127.0.0.1', 0))
    with server:
        s = socket.create_connection(server.address, timeout=5)
        s.sendall(b'XX' + bytes(REQ.size - 2))
        reply = s.recv(REP.size)
        magic, _, _, _, status, _, _, _ = REP.unpack(reply)
        assert magic == MAGIC and status == STATUS['BAD_REQUEST']
        assert s.recv(1) == b''                                 # connection closed
        s.close()
        assert server.bad_requests == 1 and imu.regs[0x6B] == 0x40


def test_the_server_binds_loopback_only():
    with pytest.raises(BridgeError, match='127.0.0.1 only'):
        VirtualBusServer(address=('0.0.0.0', 0))


def test_clock_now_uses_the_server_clock():
    server, imu, _ = make_server(('127.0.0.1', 0))
    server.clock_ns = lambda: 42 * MS
    with server, VirtualBusClient(server.address) as c:
        r = c.request(OP['SPI_TRANSFER'], 0, 0, payload=b'\xf5\x00')
        assert r.t_ns == 42 * MS and r.payload == b'\x00\x98'
