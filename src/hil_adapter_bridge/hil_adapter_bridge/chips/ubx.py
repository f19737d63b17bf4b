"""UBX protocol: frame codec, streaming parser and the M8 message payloads the emulator sends.

Frame: ``B5 62 class id len(u16 LE) payload CK_A CK_B``, 8-bit Fletcher checksum over class..payload.
Payload builders take a :class:`GnssSolution` and follow the u-blox 8 / M8 protocol specification
(protocol 18) field by field; scaling is done once here with named factors. The checksum and
the parser are the driver's (``hil_drivers.ubx``), re-exported here.
"""

from __future__ import annotations

import dataclasses
import math
import struct
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from typing import Any

import numpy as np

from hil_drivers.ubx import SYNC, UbxParser, ubx_checksum
from hil_sensors.models.gnss_constellation.geometry import lla_to_ecef

from ..errors import BridgeError

__all__ = ['GnssSolution', 'solution_from_gnss_sample', 'receiver_report', 'ReceiverReport', 'NO_FIX_ACC_M', 'NO_FIX_SPEED_ACC_MPS', 'UbxParser', 'ubx_checksum', 'ubx_frame', 'nav_pvt', 'nav_status', 'nav_dop',
           'nav_sat', 'nav_svinfo', 'nav_posllh', 'nav_sol', 'nav_velned', 'nav_timeutc', 'nav_timegps',
           'nav_posecef', 'nav_velecef', 'nav_timels', 'nav_eoe', 'mon_hw', 'mon_ver', 'ack',
           'gps_time', 'CLS', 'MSG']

CLS = {'NAV': 0x01, 'RXM': 0x02, 'INF': 0x04, 'ACK': 0x05, 'CFG': 0x06, 'MON': 0x0A, 'TIM': 0x0D}
MSG = {
    'NAV-PVT': (0x01, 0x07), 'NAV-STATUS': (0x01, 0x03), 'NAV-DOP': (0x01, 0x04), 'NAV-SAT': (0x01, 0x35),
    'NAV-SVINFO': (0x01, 0x30), 'NAV-POSLLH': (0x01, 0x02), 'NAV-SOL': (0x01, 0x06),
    'NAV-VELNED': (0x01, 0x12), 'NAV-TIMEGPS': (0x01, 0x20), 'NAV-TIMEUTC': (0x01, 0x21),
    'NAV-POSECEF': (0x01, 0x01), 'NAV-VELECEF': (0x01, 0x11), 'NAV-TIMELS': (0x01, 0x26), 'NAV-EOE': (0x01, 0x61),
    'MON-HW': (0x0A, 0x09), 'MON-VER': (0x0A, 0x04), 'ACK-ACK': (0x05, 0x01), 'ACK-NAK': (0x05, 0x00),
    'CFG-PRT': (0x06, 0x00), 'CFG-MSG': (0x06, 0x01), 'CFG-RATE': (0x06, 0x08), 'CFG-CFG': (0x06, 0x09),
    'CFG-RST': (0x06, 0x04), 'CFG-NAV5': (0x06, 0x24), 'CFG-GNSS': (0x06, 0x3E), 'CFG-SBAS': (0x06, 0x16),
    'CFG-VALSET': (0x06, 0x8A), 'CFG-VALGET': (0x06, 0x8B), 'CFG-VALDEL': (0x06, 0x8C),
}
GPS_EPOCH = datetime(1980, 1, 6, tzinfo=UTC)
GPS_LEAP_S = 18                                   # GPS - UTC since 2017-01-01
DEG_1E7 = 1e7
HEAD_1E5 = 1e5
DOP_SCALE = 100.0
MM = 1000.0


@dataclass
class GnssSolution:
    """One receiver solution, the input of the M8N emulator (NED, WGS84, SI units).

    This is the bridge's own record; the GNSS sensor model's sample maps onto it field by field
    (see docs/chips.md). Per-satellite arrays share one length K.
    """

    t_ns: int = 0
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    height_m: float = 0.0                         # above the WGS84 ellipsoid
    hmsl_m: float = 0.0                           # above mean sea level
    vel_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fix_type: int = 3                             # 0 none, 1 DR, 2 2D, 3 3D, 4 GNSS+DR, 5 time only
    fix_ok: bool = True
    num_sv: int = 12
    h_acc_m: float = 1.0
    v_acc_m: float = 1.5
    s_acc_mps: float = 0.2
    head_acc_deg: float = 1.0
    t_acc_ns: int = 20
    gdop: float = 1.4
    pdop: float = 1.2
    tdop: float = 0.7
    vdop: float = 0.9
    hdop: float = 0.8
    ndop: float = 0.5
    edop: float = 0.6
    mag_dec_deg: float = 0.0
    noise_per_ms: int = 80
    agc_cnt: int = 5000
    jam_ind: int = 10
    antenna_status: int = 2                       # MON-HW aStatus: 0 init, 1 unknown, 2 OK, 3 short, 4 open
    sv_gnss_id: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.uint8))
    sv_id: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.uint8))
    sv_cno_dbhz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sv_elev_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sv_azim_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sv_used: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    sv_pr_res_m: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_sats(self) -> int:
        return int(np.size(self.sv_id))


def solution_from_gnss_sample(sample: Any, i: int, faulted: bool = True, geoid_sep_m: float = 0.0,
                              gnss_id: int = 0) -> GnssSolution:
    """Row ``i`` of a ``hil_sensors.models.gnss.GnssSample`` (duck-typed) as a :class:`GnssSolution`.

    Uses ``sample.faulted`` (or ``.clean``): lat/lon/alt (ellipsoid), NED velocity, fix type (same
    codes as UBX 0..3), satellites used, DOPs, accuracies, and the per-slot satellite arrays (PRN 0
    = empty slot, skipped). ``hMSL = alt - geoid_sep_m``.
    """
    s = sample.faulted if faulted else sample.clean
    used = np.asarray(s.sv_used[i], dtype=bool)
    prn = np.asarray(s.sv_prn[i])
    keep = prn > 0
    fix = int(s.fix_type[i])
    return GnssSolution(
        t_ns=int(sample.t_ns[i]), lat_deg=float(s.lat_deg[i]), lon_deg=float(s.lon_deg[i]),
        height_m=float(s.alt_m[i]), hmsl_m=float(s.alt_m[i]) - geoid_sep_m,
        vel_ned_mps=(float(s.vel_ned_mps[i][0]), float(s.vel_ned_mps[i][1]), float(s.vel_ned_mps[i][2])), fix_type=fix, fix_ok=fix >= 2,
        num_sv=int(s.satellites_used[i]), h_acc_m=float(s.h_acc_m[i]), v_acc_m=float(s.v_acc_m[i]),
        s_acc_mps=float(s.s_acc_mps[i]), gdop=float(s.gdop[i]), pdop=float(s.pdop[i]), tdop=float(s.tdop[i]),
        vdop=float(s.vdop[i]), hdop=float(s.hdop[i]), ndop=float(s.hdop[i]) / np.sqrt(2.0),
        edop=float(s.hdop[i]) / np.sqrt(2.0),
        sv_gnss_id=np.full(int(keep.sum()), gnss_id, dtype=np.uint8), sv_id=prn[keep].astype(np.uint8),
        sv_cno_dbhz=np.asarray(s.sv_cn0_dbhz[i])[keep], sv_elev_deg=np.asarray(s.sv_elevation_deg[i])[keep],
        sv_azim_deg=np.asarray(s.sv_azimuth_deg[i])[keep], sv_used=used[keep],
        sv_pr_res_m=np.zeros(int(keep.sum())))


NO_FIX_ACC_M = (2**32 - 1) / MM                  # hAcc / vAcc of a receiver without fix (u4 mm saturated)
NO_FIX_SPEED_ACC_MPS = 20.0                       # sAcc a cold M8 reports before its first fix
NO_FIX_DOP = 99.99
_POS_FIELDS = ('lat_deg', 'lon_deg', 'height_m', 'hmsl_m')


def receiver_report(sol: GnssSolution, last_fix: GnssSolution | None = None) -> GnssSolution:
    """The solution as a u-blox receiver reports it: unchanged with a valid fix; otherwise (fix type
    below 2D, or a non-finite position / velocity, e.g. NaN lat/lon of an epoch without fix) fixType
    0 (1 = dead reckoning is kept only with a finite position), gnssFixOK 0, the position of the last
    fix (0 before the first one), velocity 0, hAcc/vAcc saturated (4294967 m), sAcc 20 m/s, DOPs
    99.99: what an M8 without fix sends. Never raises; NaN never reaches a payload builder."""
    pos_ok = all(map(math.isfinite, (sol.lat_deg, sol.lon_deg, sol.height_m, sol.hmsl_m)))
    vel_ok = all(map(math.isfinite, sol.vel_ned_mps))
    if sol.fix_type >= 2 and pos_ok and vel_ok and all(map(math.isfinite, (sol.h_acc_m, sol.v_acc_m, sol.s_acc_mps))):
        return sol
    fix_type = 1 if sol.fix_type == 1 and pos_ok else 0
    if fix_type == 1:
        pos = {k: getattr(sol, k) for k in _POS_FIELDS}
    elif last_fix is not None:
        pos = {k: getattr(last_fix, k) for k in _POS_FIELDS}
    else:
        pos = dict.fromkeys(_POS_FIELDS, 0.0)
    return dataclasses.replace(
        sol, **pos, vel_ned_mps=(0.0, 0.0, 0.0), fix_type=fix_type, fix_ok=False,
        h_acc_m=NO_FIX_ACC_M, v_acc_m=NO_FIX_ACC_M, s_acc_mps=NO_FIX_SPEED_ACC_MPS, head_acc_deg=180.0,
        gdop=NO_FIX_DOP, pdop=NO_FIX_DOP, tdop=NO_FIX_DOP, vdop=NO_FIX_DOP, hdop=NO_FIX_DOP, ndop=NO_FIX_DOP,
        edop=NO_FIX_DOP)


class ReceiverReport:
    """One receiver's reports: each solution as :func:`receiver_report` makes it, with the last fix
    (fix type 2D or better) this receiver reported as the position of its epochs without fix."""

    def __init__(self) -> None:
        self.last_fix: GnssSolution | None = None

    def report(self, sol: GnssSolution) -> GnssSolution:
        sol = receiver_report(sol, self.last_fix)
        if sol.fix_type >= 2:
            self.last_fix = sol
        return sol


def gps_time(t_ns: int, utc_start: datetime) -> tuple[datetime, int, int, int]:
    """UTC datetime, GPS week, iTOW [ms] and UTC nano residual [ns] at sim time ``t_ns``.

    The datetime is truncated to the whole UTC second; ``nano`` is the fraction [ns, 0..1e9-1].
    """
    utc = utc_start + timedelta(microseconds=int(t_ns) // 1000)
    ns_in_s = (int(t_ns) + int(utc_start.microsecond) * 1000) % 1_000_000_000
    gps_s = (utc - GPS_EPOCH).total_seconds() + GPS_LEAP_S
    week = int(gps_s // 604800)
    itow_ms = int(round((gps_s - week * 604800) * 1000.0))
    return utc.replace(microsecond=0), week, itow_ms, ns_in_s


def ubx_frame(cls: int, msg_id: int, payload: bytes = b'') -> bytes:
    body = struct.pack('<BBH', cls, msg_id, len(payload)) + payload
    return SYNC + body + ubx_checksum(body)


# ---------------------------------------------------------------------- payload builders
def _rint_clip(x: float, lo: int, hi: int) -> int:
    """``int(np.clip(np.rint(x), lo, hi))`` for a scalar without numpy's per-call cost: the same
    half-to-even rounding (bounds are integers, so clipping before rounding is the same); NaN -> 0
    clipped (a last line of defence: :func:`receiver_report` keeps NaN out of the payloads)."""
    if x != x:
        return min(max(0, lo), hi)
    if x >= hi:
        return hi
    if x <= lo:
        return lo
    return int(round(x))


def _i4(x: float) -> int:
    return _rint_clip(x, -2**31, 2**31 - 1)


def _u4(x: float) -> int:
    return _rint_clip(x, 0, 2**32 - 1)


def _u2(x: float) -> int:
    return _rint_clip(x, 0, 65535)


def nav_pvt(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-PVT (0x01 0x07), 92 bytes."""
    utc, _, itow, nano = gps_time(sol.t_ns, utc_start)
    has_fix = sol.fix_type >= 2
    valid = 0x07 if has_fix else 0x00               # validDate, validTime, fullyResolved
    vn, ve, vd = sol.vel_ned_mps
    g_speed = float(np.hypot(vn, ve))
    head = float(np.degrees(np.arctan2(ve, vn)) % 360.0)
    flags = (0x01 if sol.fix_ok and has_fix else 0x00)
    flags2 = 0x20 | 0x40 | 0x80 if has_fix else 0x00   # confirmedAvai, confirmedDate, confirmedTime
    flags3 = 0x00 if has_fix else 0x01                 # invalidLlh
    return struct.pack(
        '<IHBBBBBBIiBBBBiiiiIIiiiiiIIHBBBBBBihH',
        itow, utc.year, utc.month, utc.day, utc.hour, utc.minute, utc.second, valid,
        _u4(sol.t_acc_ns), nano,
        int(sol.fix_type), flags, flags2, int(min(sol.num_sv, 255)),
        _i4(sol.lon_deg * DEG_1E7), _i4(sol.lat_deg * DEG_1E7), _i4(sol.height_m * MM), _i4(sol.hmsl_m * MM),
        _u4(sol.h_acc_m * MM), _u4(sol.v_acc_m * MM),
        _i4(vn * MM), _i4(ve * MM), _i4(vd * MM), _i4(g_speed * MM), _i4(head * HEAD_1E5),
        _u4(sol.s_acc_mps * MM), _u4(sol.head_acc_deg * HEAD_1E5), _u2(sol.pdop * DOP_SCALE),
        flags3, 0, 0, 0, 0, 0, _i4(head * HEAD_1E5),
        _rint_clip(sol.mag_dec_deg * 100, -32768, 32767), 100)


def nav_status(sol: GnssSolution, utc_start: datetime, ttff_ms: int = 25_000) -> bytes:
    """NAV-STATUS (0x01 0x03), 16 bytes."""
    _, _, itow, _ = gps_time(sol.t_ns, utc_start)
    fix = int(sol.fix_type)
    flags = (0x01 if sol.fix_ok and fix >= 2 else 0) | 0x04 | 0x08     # gpsFixOk, wknSet, towSet
    msss = int(sol.t_ns // 1_000_000) & 0xFFFFFFFF
    return struct.pack('<IBBBBII', itow, fix, flags, 0x00, 0x00, ttff_ms if fix >= 2 else 0, msss)


def nav_dop(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-DOP (0x01 0x04), 18 bytes, DOPs scaled by 0.01."""
    _, _, itow, _ = gps_time(sol.t_ns, utc_start)
    return struct.pack('<I7H', itow, *(_u2(v * DOP_SCALE) for v in
                                       (sol.gdop, sol.pdop, sol.tdop, sol.vdop, sol.hdop, sol.ndop, sol.edop)))


def nav_sat(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-SAT (0x01 0x35), 8 + 12 K bytes."""
    _, _, itow, _ = gps_time(sol.t_ns, utc_start)
    out = bytearray(struct.pack('<IBBH', itow, 1, sol.n_sats, 0))
    for k in range(sol.n_sats):
        used = bool(sol.sv_used[k])
        cno = _rint_clip(sol.sv_cno_dbhz[k], 0, 255)
        quality = 7 if used else (4 if cno > 0 else 1)
        flags = quality | (0x08 if used else 0) | (1 << 4) | (0x0900 if used else 0)   # healthy, eph orbit
        out += struct.pack('<BBBbhhI', int(sol.sv_gnss_id[k]), int(sol.sv_id[k]), cno,
                           _rint_clip(sol.sv_elev_deg[k], -90, 90),
                           int(np.rint(sol.sv_azim_deg[k])) % 360,
                           _rint_clip(sol.sv_pr_res_m[k] * 10, -32768, 32767), flags)
    return bytes(out)


def nav_svinfo(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-SVINFO (0x01 0x30), 8 + 12 K bytes (chipGen 4 = u-blox 8)."""
    _, _, itow, _ = gps_time(sol.t_ns, utc_start)
    out = bytearray(struct.pack('<IBBH', itow, sol.n_sats, 4, 0))
    for k in range(sol.n_sats):
        used = bool(sol.sv_used[k])
        cno = _rint_clip(sol.sv_cno_dbhz[k], 0, 255)
        flags = (0x01 if used else 0) | 0x04 | 0x08                       # svUsed, orbitAvail, orbitEph
        quality = 7 if used else (4 if cno > 0 else 1)
        out += struct.pack('<BBBBBbhi', k, int(sol.sv_id[k]), flags, quality, cno,
                           _rint_clip(sol.sv_elev_deg[k], -90, 90),
                           int(np.rint(sol.sv_azim_deg[k])) % 360, _i4(sol.sv_pr_res_m[k] * 100))
    return bytes(out)


CM = 100.0


def _ecef_vel(sol: GnssSolution) -> tuple[float, float, float]:
    lat, lon = np.radians(sol.lat_deg), np.radians(sol.lon_deg)
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    vn, ve, vd = sol.vel_ned_mps
    return (float(-sl * co * vn - so * ve - cl * co * vd), float(-sl * so * vn + co * ve - cl * so * vd),
            float(cl * vn - sl * vd))


def _ecef(sol: GnssSolution) -> tuple[float, float, float]:
    """ECEF of the solution; (0, 0, 0) for a receiver that never had a fix (LLH reported as 0)."""
    if sol.fix_type < 2 and sol.lat_deg == 0.0 and sol.lon_deg == 0.0 and sol.height_m == 0.0:
        return (0.0, 0.0, 0.0)
    x, y, z = lla_to_ecef(sol.lat_deg, sol.lon_deg, sol.height_m)
    return (float(x), float(y), float(z))


def _gps_fix_flags(sol: GnssSolution) -> int:
    return (0x01 if sol.fix_ok and sol.fix_type >= 2 else 0) | 0x04 | 0x08    # gpsFixOk, WKNSET, TOWSET


def nav_posllh(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-POSLLH (0x01 0x02), 28 bytes."""
    _, _, itow, _ = gps_time(sol.t_ns, utc_start)
    return struct.pack('<IiiiiII', itow, _i4(sol.lon_deg * DEG_1E7), _i4(sol.lat_deg * DEG_1E7),
                       _i4(sol.height_m * MM), _i4(sol.hmsl_m * MM), _u4(sol.h_acc_m * MM), _u4(sol.v_acc_m * MM))


def _ftow_week(sol: GnssSolution, utc_start: datetime) -> tuple[int, int, int]:
    _, week, itow, nano = gps_time(sol.t_ns, utc_start)
    ftow = nano % 1_000_000 if nano % 1_000_000 < 500_000 else nano % 1_000_000 - 1_000_000
    return itow, ftow, week


def nav_sol(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-SOL (0x01 0x06), 52 bytes: ECEF position / velocity [cm, cm/s]."""
    itow, ftow, week = _ftow_week(sol, utc_start)
    x, y, z = _ecef(sol)
    vx, vy, vz = _ecef_vel(sol)
    p_acc = float(np.hypot(sol.h_acc_m, sol.v_acc_m))
    return struct.pack('<IihBBiiiIiiiIHBB4s', itow, ftow, week, int(sol.fix_type), _gps_fix_flags(sol),
                       _i4(x * CM), _i4(y * CM), _i4(z * CM), _u4(p_acc * CM), _i4(vx * CM), _i4(vy * CM),
                       _i4(vz * CM), _u4(sol.s_acc_mps * CM), _u2(sol.pdop * DOP_SCALE), 0,
                       int(min(sol.num_sv, 255)), bytes(4))


def nav_velned(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-VELNED (0x01 0x12), 36 bytes [cm/s, 1e-5 deg]."""
    _, _, itow, _ = gps_time(sol.t_ns, utc_start)
    vn, ve, vd = sol.vel_ned_mps
    head = float(np.degrees(np.arctan2(ve, vn)) % 360.0)
    return struct.pack('<IiiiIIiII', itow, _i4(vn * CM), _i4(ve * CM), _i4(vd * CM),
                       _u4(float(np.sqrt(vn * vn + ve * ve + vd * vd)) * CM), _u4(float(np.hypot(vn, ve)) * CM),
                       _i4(head * HEAD_1E5), _u4(sol.s_acc_mps * CM), _u4(sol.head_acc_deg * HEAD_1E5))


def nav_timeutc(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-TIMEUTC (0x01 0x21), 20 bytes."""
    utc, _, itow, nano = gps_time(sol.t_ns, utc_start)
    return struct.pack('<IIiHBBBBBB', itow, _u4(sol.t_acc_ns), nano, utc.year, utc.month, utc.day, utc.hour,
                       utc.minute, utc.second, 0x07)


def nav_timegps(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-TIMEGPS (0x01 0x20), 16 bytes: leap seconds valid (the receiver has the almanac)."""
    itow, ftow, week = _ftow_week(sol, utc_start)
    return struct.pack('<IihbBI', itow, ftow, week, GPS_LEAP_S, 0x07, _u4(sol.t_acc_ns))


def nav_posecef(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-POSECEF (0x01 0x01), 20 bytes [cm]."""
    _, _, itow, _ = gps_time(sol.t_ns, utc_start)
    x, y, z = _ecef(sol)
    return struct.pack('<IiiiI', itow, _i4(x * CM), _i4(y * CM), _i4(z * CM),
                       _u4(float(np.hypot(sol.h_acc_m, sol.v_acc_m)) * CM))


def nav_velecef(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-VELECEF (0x01 0x11), 20 bytes [cm/s]."""
    _, _, itow, _ = gps_time(sol.t_ns, utc_start)
    vx, vy, vz = _ecef_vel(sol)
    return struct.pack('<IiiiI', itow, _i4(vx * CM), _i4(vy * CM), _i4(vz * CM), _u4(sol.s_acc_mps * CM))


def nav_timels(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-TIMELS (0x01 0x26), 24 bytes: current leap seconds 18 from GPS navigation data, no
    announced change (source 2 = GPS, lsChange 0, timeToLsEvent and date invalid)."""
    _, _, itow, _ = gps_time(sol.t_ns, utc_start)
    return struct.pack('<IB3sBbBbiHH3sB', itow, 0, bytes(3), 2, GPS_LEAP_S, 2, 0, 0, 0, 0, bytes(3), 0x01)


def nav_eoe(sol: GnssSolution, utc_start: datetime) -> bytes:
    """NAV-EOE (0x01 0x61), 4 bytes: end of the epoch's navigation messages."""
    _, _, itow, _ = gps_time(sol.t_ns, utc_start)
    return struct.pack('<I', itow)


def mon_hw(sol: GnssSolution) -> bytes:
    """MON-HW (0x0A 0x09), 60 bytes: noise level, AGC, antenna status, jamming indicator."""
    return struct.pack('<IIIIHHBBBBI17BB2BIII', 0, 0, 0, 0, _u2(sol.noise_per_ms), _u2(sol.agc_cnt),
                       int(sol.antenna_status), 1, 0x01, 0, 0, *range(17),
                       int(np.clip(sol.jam_ind, 0, 255)), 0, 0, 0, 0, 0)


def mon_ver(sw: str = 'ROM CORE 3.01 (107888)', hw: str = '00080000',
            extensions: tuple[str, ...] = ('FWVER=SPG 3.01', 'PROTVER=18.00', 'GPS;GLO;GAL;BDS',
                                           'SBAS;IMES;QZSS')) -> bytes:
    """MON-VER (0x0A 0x04): swVersion CH[30], hwVersion CH[10], extension CH[30] x N."""
    def pad(s: str, n: int) -> bytes:
        b = s.encode('ascii')
        if len(b) >= n:
            raise BridgeError(f'mon_ver: string {s!r} longer than {n - 1} characters')
        return b + bytes(n - len(b))
    return pad(sw, 30) + pad(hw, 10) + b''.join(pad(e, 30) for e in extensions)


def ack(cls: int, msg_id: int, ok: bool = True) -> bytes:
    """ACK-ACK / ACK-NAK frame for the message (cls, msg_id)."""
    return ubx_frame(0x05, 0x01 if ok else 0x00, bytes([cls, msg_id]))
