"""u-blox M8N: PX4's baud scan and configuration, ArduPilot's PUBX,41, UBX/NMEA output decoded by
pyubx2 and pynmea2 (independent decoders)."""

import struct
from datetime import UTC, datetime
from io import BytesIO

import numpy as np
import pynmea2
import pytest
from pyubx2 import UBXReader

from hil_adapter_bridge.buses import UartLink
from hil_adapter_bridge.chips import GnssSolution, UbloxM8n, UbxParser, ubx_frame
from hil_adapter_bridge.chips.ubx import ubx_checksum
from hil_adapter_bridge.errors import BridgeError

MS = 1_000_000
UTC0 = datetime(2025, 6, 1, 12, 0, 0, tzinfo=UTC)


def solution(t_ns: int = 0) -> GnssSolution:
    return GnssSolution(
        t_ns=t_ns, lat_deg=47.3977419, lon_deg=8.5455938, height_m=535.123, hmsl_m=488.456,
        vel_ned_mps=(1.25, -0.5, 0.1), fix_type=3, num_sv=8, h_acc_m=0.9, v_acc_m=1.4, pdop=1.3, hdop=0.7,
        vdop=1.1, sv_gnss_id=np.zeros(4, np.uint8), sv_id=np.array([2, 5, 13, 29], np.uint8),
        sv_cno_dbhz=np.array([42.0, 38.0, 33.0, 0.0]), sv_elev_deg=np.array([60.0, 35.0, 20.0, 5.0]),
        sv_azim_deg=np.array([45.0, 130.0, 250.0, 310.0]), sv_used=np.array([True, True, True, False]),
        sv_pr_res_m=np.array([0.3, -0.8, 1.1, 0.0]))


class Host:
    """A serial port on the host side of the link, with its own clock and UBX parser."""

    def __init__(self, link: UartLink) -> None:
        self.link, self.t, self.parser, self.rx = link, 0, UbxParser(), bytearray()

    def send(self, data: bytes) -> None:
        self.link.host_write(data, self.t)

    def wait(self, ms: float) -> list[tuple[int, int, bytes]]:
        self.t += int(ms * MS)
        data = self.link.host_read(self.t)
        self.rx += data
        return self.parser.feed(data)

    def wait_ack(self, cls: int, mid: int, ms: float = 250) -> bool | None:
        for c, i, p in self.wait(ms):
            if c == 0x05 and p[:2] == bytes([cls, mid]):
                return i == 0x01
        return None


def cfg_prt(baud: int) -> bytes:
    blk = [struct.pack('<BBHIIHHH2s', port, 0, 0, 0x08D0, baud, 0x21, 0x01, 0, b'\0\0') for port in (1, 3)]
    return ubx_frame(0x06, 0x00, b''.join(blk))


@pytest.fixture
def link():
    chip = UbloxM8n(utc_start=UTC0, baud=9600)
    chip.set_solution(solution(0))
    return UartLink(chip, host_baud=38400, name='ubx_m8n', target='gnss0')


def px4_configure(h: Host) -> int:
    """PX4's GPS driver: configure() is retried until it succeeds (here at most 3 times)."""
    for _ in range(3):
        baud = px4_configure_once(h)
        if baud:
            return baud
    pytest.fail('baud scan failed three times')


def px4_configure_once(h: Host) -> int:
    """PX4 GPSDriverUBX::configure for an M8 (pre protocol 27); the final baud, 0 if the scan failed.

    The CFG-PRT ACK can miss PX4's 250 ms window when it queues behind a 9600-baud NMEA burst,
    as on a real receiver; the next attempt then finds the port already set to UBX only.
    """
    for baud in (38400, 57600, 9600, 115200, 230400, 460800, 921600):
        h.link.host_baud = baud
        h.wait(20)
        h.parser = UbxParser()
        h.send(ubx_frame(0x06, 0x8A, bytes([0, 1, 0, 0]) + struct.pack('<IB', 0x20520002, 1)))
        if h.wait_ack(0x06, 0x8A, 2000) is True:
            pytest.fail('an M8 must not ACK CFG-VALSET')
        h.send(cfg_prt(baud))
        if h.wait_ack(0x06, 0x00) is not True:
            continue
        h.send(cfg_prt(38400))                       # UBX_TX_CFG_PRT_BAUDRATE, no ACK expected
        h.wait(250)
        h.link.host_baud = 38400
        h.wait(20)
        break
    else:
        return 0
    h.send(ubx_frame(0x0A, 0x04))
    ver = [p for c, i, p in h.wait(250) if (c, i) == (0x0A, 0x04)]
    assert ver and ver[0][30:38] == b'00080000'
    h.send(cfg_prt(115200))
    h.wait(250)
    h.link.host_baud = 115200
    h.send(ubx_frame(0x06, 0x08, struct.pack('<HHH', 100, 1, 0)))
    assert h.wait_ack(0x06, 0x08) is True
    nav5 = struct.pack('<HBBiIbBHHHHBBBB2sHB5s', 0x0005, 7, 3, 0, 10000, 5, 0, 250, 250, 100, 300, 0, 60, 0, 0,
                       b'\0\0', 0, 0, b'\0' * 5)
    h.send(ubx_frame(0x06, 0x24, nav5))
    assert h.wait_ack(0x06, 0x24) is True
    h.send(ubx_frame(0x06, 0x3E, bytes([0, 0, 0xFF, 1]) + struct.pack('<BBBBI', 0, 8, 16, 0, 0x01010001)))
    assert h.wait_ack(0x06, 0x3E) is True
    for cls, mid, rate in ((0x01, 0x07, 1), (0x01, 0x03, 1), (0x01, 0x04, 1), (0x01, 0x30, 5), (0x0A, 0x09, 1)):
        h.send(ubx_frame(0x06, 0x01, bytes([cls, mid, rate])))
        assert h.wait_ack(0x06, 0x01) is True, (cls, mid)
    return h.link.host_baud


def test_px4_baud_scan_finds_9600_and_wrong_bauds_read_garbage(link):
    h = Host(link)
    h.link.host_baud = 38400
    h.wait(1500)                                     # NMEA at 9600 read at 38400
    assert b'$GPGGA' not in bytes(h.rx) and len(h.rx) > 0
    assert px4_configure(h) == 115200
    assert link.chip.baud == 115200 and link.chip.out_proto == 0x01
    assert link.chip.log.count((0, 'NAK 06 8a')) == 0 and any('NAK 06 8a' in e for _, e in link.chip.log)


def test_px4_configured_output_decodes_with_pyubx2_to_the_configured_solution(link):
    h = Host(link)
    px4_configure(h)
    h.rx.clear()
    h.wait(1000)
    msgs = {}
    for _, parsed in UBXReader(BytesIO(bytes(h.rx)), protfilter=2):
        msgs.setdefault(parsed.identity, parsed)
    assert {'NAV-PVT', 'NAV-STATUS', 'NAV-DOP', 'NAV-SVINFO', 'MON-HW'} <= set(msgs)
    pvt = msgs['NAV-PVT']
    sol = solution()
    assert abs(pvt.lat - sol.lat_deg) <= 1e-7 and abs(pvt.lon - sol.lon_deg) <= 1e-7
    assert pvt.hMSL == round(sol.hmsl_m * 1000) and pvt.height == round(sol.height_m * 1000)
    assert (pvt.velN, pvt.velE, pvt.velD) == (1250, -500, 100)
    assert pvt.fixType == 3 and pvt.gnssFixOk == 1 and pvt.numSV == 8
    assert pvt.validDate == 1 and pvt.validTime == 1 and pvt.fullyResolved == 1
    assert (pvt.year, pvt.month, pvt.day, pvt.hour) == (2025, 6, 1, 12)
    assert pvt.hAcc == 900 and pvt.pDOP == pytest.approx(1.3)
    assert msgs['NAV-DOP'].hDOP == pytest.approx(0.7) and msgs['NAV-STATUS'].gpsFix == 3
    assert msgs['NAV-SVINFO'].numCh == 4 and msgs['MON-HW'].aStatus == 2
    n_pvt = sum(1 for _, p in UBXReader(BytesIO(bytes(h.rx)), protfilter=2) if p.identity == 'NAV-PVT')
    assert 9 <= n_pvt <= 10                          # CFG-RATE 100 ms


def test_nav_sat_and_polls_decode(link):
    h = Host(link)
    h.link.host_baud = 9600
    for cls, mid in ((0x01, 0x35), (0x06, 0x08), (0x06, 0x00), (0x06, 0x24)):
        h.send(ubx_frame(cls, mid))
    h.wait(600)
    got = {p.identity: p for _, p in UBXReader(BytesIO(bytes(h.rx)), protfilter=2)}
    assert got['NAV-SAT'].numSvs == 4 and got['NAV-SAT'].svId_01 == 2 and got['NAV-SAT'].cno_02 == 38
    assert got['CFG-RATE'].measRate == 1000 and got['CFG-PRT'].baudRate == 9600
    assert got['CFG-NAV5'].dynModel == 0


def test_power_on_nmea_decodes_with_pynmea2(link):
    h = Host(link)
    h.link.host_baud = 9600
    h.wait(2100)
    lines = [ln for ln in bytes(h.rx).decode('ascii').split('\r\n') if ln.startswith('$')]
    parsed = [pynmea2.parse(ln, check=True) for ln in lines]
    gga = next(p for p in parsed if p.sentence_type == 'GGA')
    assert abs(gga.latitude - 47.3977419) < 1e-6 and abs(gga.longitude - 8.5455938) < 1e-6
    assert gga.altitude == pytest.approx(488.5, abs=0.05) and gga.gps_qual == 1 and int(gga.num_sats) == 8
    rmc = next(p for p in parsed if p.sentence_type == 'RMC')
    assert rmc.status == 'A' and rmc.datestamp.isoformat() == '2025-06-01'
    assert {'GGA', 'GLL', 'GSA', 'GSV', 'RMC', 'VTG', 'TXT'} <= {p.sentence_type for p in parsed}


def test_ardupilot_pubx41_switches_to_115200_ubx_only(link):
    h = Host(link)
    h.link.host_baud = 9600
    h.send(b'$PUBX,41,1,0023,0001,115200,0*1C\r\n')
    h.wait(50)
    assert link.chip.baud == 115200 and link.chip.out_proto == 0x01
    h.link.host_baud = 115200
    h.send(ubx_frame(0x06, 0x01, bytes([0x01, 0x07, 1])))
    assert h.wait_ack(0x06, 0x01) is True
    h.rx.clear()
    h.wait(1100)
    assert b'$GP' not in bytes(h.rx)
    assert any(p.identity == 'NAV-PVT' for _, p in UBXReader(BytesIO(bytes(h.rx)), protfilter=2))


def test_cfg_rate_out_of_range_is_nakked_and_rate_zero_turns_a_message_off(link):
    h = Host(link)
    h.link.host_baud = 9600
    h.send(ubx_frame(0x06, 0x08, struct.pack('<HHH', 10, 1, 0)))
    assert h.wait_ack(0x06, 0x08, 1000) is False               # queued behind the power-on NMEA
    h.send(ubx_frame(0x06, 0x01, bytes([0xF0, 0x00, 0])))      # GGA off
    assert h.wait_ack(0x06, 0x01, 1000) is True
    h.rx.clear()
    h.wait(2000)
    assert b'GGA' not in bytes(h.rx) and b'RMC' in bytes(h.rx)


def test_a_frame_with_a_bad_checksum_is_ignored(link):
    h = Host(link)
    h.link.host_baud = 9600
    frame = bytearray(ubx_frame(0x0A, 0x04))
    frame[-1] ^= 0x01
    h.send(bytes(frame))
    h.wait(500)
    assert not any(p.identity == 'MON-VER' for _, p in UBXReader(BytesIO(bytes(h.rx)), protfilter=2))
    assert link.chip._parser.bad_checksum == 1


def test_ack_of_cfg_prt_matches_the_reference_bytes():
    assert ubx_frame(0x05, 0x01, b'\x06\x00') == bytes.fromhex('b562050102 0006000e37'.replace(' ', ''))
    assert ubx_checksum(bytes.fromhex('0a040000')) == bytes.fromhex('0e34')


def test_naive_utc_start_is_refused():
    with pytest.raises(BridgeError, match='timezone-aware'):
        UbloxM8n(utc_start=datetime(2025, 1, 1))


def test_a_gnss_sensor_sample_row_maps_onto_the_solution():
    from types import SimpleNamespace

    from hil_adapter_bridge.chips.ubx import solution_from_gnss_sample
    row = SimpleNamespace(lat_deg=np.array([47.1]), lon_deg=np.array([8.2]), alt_m=np.array([530.0]),
                          vel_ned_mps=np.array([[1.0, 2.0, 3.0]]), fix_type=np.array([3], np.uint8),
                          satellites_used=np.array([7], np.uint8), gdop=np.ones(1), pdop=np.ones(1) * 1.5,
                          tdop=np.ones(1), vdop=np.ones(1), hdop=np.ones(1) * 0.9, h_acc_m=np.ones(1) * 2,
                          v_acc_m=np.ones(1) * 3, s_acc_mps=np.ones(1) * 0.3,
                          sv_prn=np.array([[4, 0, 9]], np.uint8), sv_elevation_deg=np.array([[10.0, 0, 50]]),
                          sv_azimuth_deg=np.array([[20.0, 0, 90]]), sv_cn0_dbhz=np.array([[30.0, 0, 45]]),
                          sv_used=np.array([[True, False, True]]))
    sample = SimpleNamespace(t_ns=np.array([5 * MS]), faulted=row, clean=row)
    sol = solution_from_gnss_sample(sample, 0, geoid_sep_m=47.0)
    assert sol.hmsl_m == 483.0 and sol.fix_ok and list(sol.sv_id) == [4, 9] and sol.num_sv == 7
    payload = __import__('hil_adapter_bridge.chips.ubx', fromlist=['nav_pvt']).nav_pvt(sol, UTC0)
    parsed = UBXReader.parse(ubx_frame(0x01, 0x07, payload))
    assert abs(parsed.lat - 47.1) < 1e-7 and parsed.hMSL == 483000


def test_an_epoch_without_fix_is_reported_as_a_receiver_without_fix_does():
    """NaN lat/lon (the GNSS model without a fix) never raises; NAV-PVT says fixType 0, gnssFixOK 0,
    the last fix's position (0 before the first one) and saturated accuracies; NMEA has empty fields."""
    chip = UbloxM8n(utc_start=UTC0)
    h = Host(UartLink(chip, host_baud=9600))
    nan = float('nan')
    no_fix = GnssSolution(t_ns=0, lat_deg=nan, lon_deg=nan, height_m=nan, hmsl_m=nan, vel_ned_mps=(nan, nan, nan),
                          fix_type=0, fix_ok=False, num_sv=0, h_acc_m=nan, v_acc_m=nan)
    chip.set_solution(no_fix)
    h.send(ubx_frame(0x06, 0x01, bytes([0x01, 0x07, 1])))
    assert h.wait_ack(0x06, 0x01, 2000) is True
    t0 = h.t
    chip.set_solution(GnssSolution(**{**no_fix.__dict__, 't_ns': t0 + 500 * MS}))
    pvt = [UBXReader.parse(ubx_frame(c, i, p)) for c, i, p in h.wait(1100) if (c, i) == (0x01, 0x07)]
    assert pvt and pvt[-1].fixType == 0 and pvt[-1].gnssFixOk == 0 and pvt[-1].invalidLlh == 1
    assert (pvt[-1].lat, pvt[-1].lon, pvt[-1].hMSL) == (0, 0, 0) and pvt[-1].hAcc == 2**32 - 1
    chip.set_solution(solution(t0 + 1500 * MS))
    chip.set_solution(GnssSolution(**{**no_fix.__dict__, 't_ns': t0 + 2500 * MS}))  # fix lost again
    # epochs 3 s (no fix, still on the 9600-baud line at 3.1 s), 4 s (the fix), 5 s (lost again)
    pvt = [UBXReader.parse(ubx_frame(c, i, p)) for c, i, p in h.wait(2600) if (c, i) == (0x01, 0x07)]
    assert [m.fixType for m in pvt] == [0, 3, 0]
    assert abs(pvt[-1].lat - 47.3977419) < 1e-7 and abs(pvt[-1].lon - 8.5455938) < 1e-7  # the last fix
    assert b'$GPGGA,' in bytes(h.rx) and b'nan' not in bytes(h.rx).lower()


def test_cfg_msg_for_a_message_it_does_not_send_is_nakked(link):
    h = Host(link)
    link.host_baud = 9600
    h.send(ubx_frame(0x06, 0x01, bytes([0x02, 0x15, 1])))  # RXM-RAWX at rate 1: not produced
    assert h.wait_ack(0x06, 0x01, 2000) is False
    h.send(ubx_frame(0x06, 0x01, bytes([0x02, 0x15, 0])))  # turning it off is fine
    assert h.wait_ack(0x06, 0x01, 2000) is True
    h.send(ubx_frame(0x06, 0x01, bytes([0x01, 0x61, 1])))  # NAV-EOE: produced, ACKed, then sent
    assert h.wait_ack(0x06, 0x01, 2000) is True
    assert any((c, i) == (0x01, 0x61) for c, i, _ in h.wait(1100))


def test_a_call_stamped_before_the_chips_clock_is_taken_at_it():
    chip = UbloxM8n()
    assert chip.transmit(500 * MS)                          # the power-on banner
    assert chip.transmit(100 * MS) == []                    # the clock stays at 500 ms: nothing new, no error
    chip.receive(ubx_frame(0x0A, 0x04, b''), 200 * MS)      # a MON-VER poll stamped behind the chip's clock
    reply = chip.transmit(1500 * MS)                        # (9600 baud: ~1 ms a byte)
    assert reply and all(c.t_ns >= 500 * MS for c in reply)  # answered from the chip's time on
    assert b'\xb5\x62\x0a\x04' in b''.join(c.data for c in reply)  # the MON-VER answer
