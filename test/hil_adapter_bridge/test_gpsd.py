"""gpsd (the Debian package) reads the emulated M8N through the pty and reports the position.

gpsd is started in the foreground on the pty only, with its client port on loopback (no -G) and
a control socket in the test's temp dir; the test talks to it over 127.0.0.1. Skipped when gpsd is
not installed (.ci/apt-packages.txt installs it in CI).
"""

import json
import shutil
import socket
import subprocess
import threading
import time

import numpy as np
import pytest

from hil_adapter_bridge.buses import GpsPty, UartLink
from hil_adapter_bridge.chips import GnssSolution, UbloxM8n

GPSD = shutil.which('gpsd') or (shutil.which('gpsd', path='/usr/sbin:/sbin'))
pytestmark = pytest.mark.skipif(GPSD is None, reason='gpsd not installed (apt-get install gpsd gpsd-clients)')

LAT, LON, HMSL, HAE = 47.3977419, 8.5455938, 488.42, 535.12


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def listening_addresses(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp*) listening on ``port``."""
    found = set()
    for path in ('/proc/net/tcp', '/proc/net/tcp6'):
        try:
            lines = open(path).read().splitlines()[1:]
        except OSError:
            continue
        for ln in lines:
            local, state = ln.split()[1], ln.split()[3]
            addr, p = local.split(':')
            if int(p, 16) == port and state == '0A':
                found.add(addr)
    return found


@pytest.mark.parametrize('ubx_output', [False, True], ids=['nmea', 'ubx'])
def test_gpsd_reports_the_configured_position_through_the_pty(tmp_path, ubx_output):
    chip = UbloxM8n(baud=9600)
    if ubx_output:
        chip.rates[(0x01, 0x07)] = 1                 # NAV-PVT: gpsd switches to its u-blox driver
    chip.set_solution(GnssSolution(t_ns=0, lat_deg=LAT, lon_deg=LON, height_m=HAE, hmsl_m=HMSL, num_sv=9,
                                   vel_ned_mps=(0.0, 0.0, 0.0), sv_gnss_id=np.zeros(0, np.uint8)))
    pty = GpsPty(UartLink(chip, host_baud=9600, target='gnss0'))
    t0 = time.monotonic_ns()
    stop = threading.Event()
    pump = threading.Thread(target=pty.serve, args=(lambda: time.monotonic_ns() - t0, stop), daemon=True)
    pump.start()
    port = free_port()
    proc = subprocess.Popen([GPSD, '-N', '-n', '-S', str(port), '-F', str(tmp_path / 'gpsd.sock'), pty.path],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    tpv = None
    try:
        deadline = time.monotonic() + 20.0
        conn = None
        while conn is None and time.monotonic() < deadline:
            try:
                conn = socket.create_connection(('127.0.0.1', port), timeout=1.0)
            except OSError:
                time.sleep(0.05)
        assert conn is not None, 'gpsd did not listen'
        assert listening_addresses(port) <= {'0100007F', '00000000000000000000000001000000'}   # loopback only
        conn.sendall(b'?WATCH={"enable":true,"json":true};\n')
        buf = b''
        while time.monotonic() < deadline:
            try:
                chunk = conn.recv(65536)
            except TimeoutError:
                continue
            if not chunk:
                break
            buf += chunk
            *lines, buf = buf.split(b'\n')
            for ln in lines:
                msg = json.loads(ln)
                if msg.get('class') == 'TPV' and msg.get('mode', 0) >= 2 and 'lat' in msg:
                    tpv = msg
            ubx_seen = any('rx 0a 04' in e for _, e in chip.log)
            if tpv is not None and (not ubx_output or ubx_seen):
                break
        conn.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        stop.set()
        pump.join(timeout=5)
        pty.close()
    assert tpv is not None, 'no TPV with a fix from gpsd'
    assert abs(tpv['lat'] - LAT) < 1e-6 and abs(tpv['lon'] - LON) < 1e-6
    assert abs(tpv.get('altMSL', tpv.get('alt')) - HMSL) < 0.06
    if ubx_output:                                    # gpsd configured the receiver: MON-VER + CFG-MSG
        assert any('rx 0a 04' in e for _, e in chip.log)
        assert sum('rx 06 01' in e for _, e in chip.log) >= 5
