"""NMEA 0183 sentences of a u-blox M8 (talker GP/GN, NMEA 4.0 fields) from a GnssSolution.

Checksum: XOR of the characters between ``$`` and ``*``, two upper-case hex digits, CR LF.
Latitude/longitude as ddmm.mmmmm / dddmm.mmmmm (5 decimals, as the M8 prints them).
"""

from __future__ import annotations

from datetime import datetime
from functools import reduce

import numpy as np

from .ubx import GnssSolution, gps_time

__all__ = ['nmea_checksum', 'sentence', 'gga', 'rmc', 'gsa', 'gsv', 'vtg', 'gll', 'txt', 'NMEA_BUILDERS']

KNOTS_PER_MPS = 1.0 / 0.514444
KMH_PER_MPS = 3.6
_GGA_QUALITY = {0: 0, 1: 6, 2: 1, 3: 1, 4: 1, 5: 0}     # fixType -> GGA quality


def nmea_checksum(body: str) -> str:
    return f'{reduce(lambda a, c: a ^ ord(c), body, 0):02X}'


def sentence(body: str) -> bytes:
    """``$body*CS\\r\\n`` as ASCII bytes."""
    return f'${body}*{nmea_checksum(body)}\r\n'.encode('ascii')


def _lat(lat_deg: float) -> tuple[str, str]:
    a = abs(lat_deg)
    d = int(a)
    m = (a - d) * 60.0
    if round(m, 5) >= 60.0:
        d, m = d + 1, 0.0
    return f'{d:02d}{m:08.5f}', 'N' if lat_deg >= 0 else 'S'


def _lon(lon_deg: float) -> tuple[str, str]:
    a = abs(lon_deg)
    d = int(a)
    m = (a - d) * 60.0
    if round(m, 5) >= 60.0:
        d, m = d + 1, 0.0
    return f'{d:03d}{m:08.5f}', 'E' if lon_deg >= 0 else 'W'


def _hms(sol: GnssSolution, utc_start: datetime) -> tuple[str, str]:
    utc, _, _, nano = gps_time(sol.t_ns, utc_start)
    cs = nano // 10_000_000
    return f'{utc:%H%M%S}.{cs:02d}', f'{utc:%d%m%y}'


def _ground(sol: GnssSolution) -> tuple[float, float]:
    vn, ve, _ = sol.vel_ned_mps
    return float(np.hypot(vn, ve)), float(np.degrees(np.arctan2(ve, vn)) % 360.0)


def gga(sol: GnssSolution, utc_start: datetime, talker: str = 'GP') -> bytes:
    hms, _ = _hms(sol, utc_start)
    q = _GGA_QUALITY.get(int(sol.fix_type), 0) if sol.fix_ok else 0
    if q == 0:
        return sentence(f'{talker}GGA,{hms},,,,,0,{min(sol.num_sv, 99):02d},99.99,,,,,,')
    la, ns = _lat(sol.lat_deg)
    lo, ew = _lon(sol.lon_deg)
    sep = sol.height_m - sol.hmsl_m
    return sentence(f'{talker}GGA,{hms},{la},{ns},{lo},{ew},{q},{min(sol.num_sv, 99):02d},'
                    f'{sol.hdop:.2f},{sol.hmsl_m:.1f},M,{sep:.1f},M,,')


def rmc(sol: GnssSolution, utc_start: datetime, talker: str = 'GP') -> bytes:
    hms, dmy = _hms(sol, utc_start)
    ok = sol.fix_ok and sol.fix_type >= 2
    if not ok:
        return sentence(f'{talker}RMC,{hms},V,,,,,,,{dmy},,,N')
    la, ns = _lat(sol.lat_deg)
    lo, ew = _lon(sol.lon_deg)
    spd, cog = _ground(sol)
    return sentence(f'{talker}RMC,{hms},A,{la},{ns},{lo},{ew},{spd * KNOTS_PER_MPS:.3f},{cog:.2f},{dmy},,,A')


def gll(sol: GnssSolution, utc_start: datetime, talker: str = 'GP') -> bytes:
    hms, _ = _hms(sol, utc_start)
    if not (sol.fix_ok and sol.fix_type >= 2):
        return sentence(f'{talker}GLL,,,,,{hms},V,N')
    la, ns = _lat(sol.lat_deg)
    lo, ew = _lon(sol.lon_deg)
    return sentence(f'{talker}GLL,{la},{ns},{lo},{ew},{hms},A,A')


def vtg(sol: GnssSolution, utc_start: datetime, talker: str = 'GP') -> bytes:
    if not (sol.fix_ok and sol.fix_type >= 2):
        return sentence(f'{talker}VTG,,,,,,,,,N')
    spd, cog = _ground(sol)
    return sentence(f'{talker}VTG,{cog:.2f},T,,M,{spd * KNOTS_PER_MPS:.3f},N,{spd * KMH_PER_MPS:.3f},K,A')


def gsa(sol: GnssSolution, utc_start: datetime, talker: str = 'GP') -> bytes:
    mode = {2: 2, 3: 3, 4: 3}.get(int(sol.fix_type), 1) if sol.fix_ok else 1
    used = [int(s) for s, u in zip(sol.sv_id, sol.sv_used, strict=True) if u][:12]
    ids = ','.join([str(s) for s in used] + [''] * (12 - len(used)))
    return sentence(f'{talker}GSA,A,{mode},{ids},{sol.pdop:.2f},{sol.hdop:.2f},{sol.vdop:.2f}')


def gsv(sol: GnssSolution, utc_start: datetime, talker: str = 'GP') -> bytes:
    n = sol.n_sats
    n_msg = max(1, -(-n // 4))
    out = b''
    for m in range(n_msg):
        fields = []
        for k in range(4 * m, min(4 * m + 4, n)):
            cno = int(np.clip(np.rint(sol.sv_cno_dbhz[k]), 0, 99))
            fields.append(f'{int(sol.sv_id[k]):02d},{int(np.rint(sol.sv_elev_deg[k])):02d},'
                          f'{int(np.rint(sol.sv_azim_deg[k])) % 360:03d},{cno:02d}' if cno else
                          f'{int(sol.sv_id[k]):02d},{int(np.rint(sol.sv_elev_deg[k])):02d},'
                          f'{int(np.rint(sol.sv_azim_deg[k])) % 360:03d},')
        body = f'{talker}GSV,{n_msg},{m + 1},{n:02d}' + ''.join(',' + f for f in fields)
        out += sentence(body)
    return out


def txt(text: str, talker: str = 'GP') -> bytes:
    return sentence(f'{talker}TXT,01,01,02,{text}')


NMEA_BUILDERS = {'GGA': gga, 'GLL': gll, 'GSA': gsa, 'GSV': gsv, 'RMC': rmc, 'VTG': vtg}
# UBX class/id of the standard NMEA messages (CFG-MSG class 0xF0)
NMEA_MSG_IDS = {'GGA': 0x00, 'GLL': 0x01, 'GSA': 0x02, 'GSV': 0x03, 'RMC': 0x04, 'VTG': 0x05}
