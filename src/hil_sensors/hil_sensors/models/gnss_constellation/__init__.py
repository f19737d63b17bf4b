"""GNSS receiver at constellation fidelity (ADAHRS paper II.B, III.B).

Layers, each pure numpy and usable alone: ``almanac`` (YUMA/SEM parsers), ``orbits`` (IS-GPS-200
almanac propagation, Earth rotation and transit-time corrections), ``geometry`` (az/el, masks,
DOP), ``atmosphere`` (Saastamoinen + Niell troposphere, Klobuchar ionosphere), ``error_sources``
(receiver oscillator, Gauss-Markov residuals, multipath, DLL/Doppler noise), ``solvers`` (WLS,
EKF, UKF), ``config`` (the receiver's parameter file), ``receiver`` (the receiver model behind the
GNSS receiver interface) and ``ins`` (the loosely coupled GNSS/INS filter of the analysis tool).
"""

from __future__ import annotations

from hil_sensors.models.gnss_constellation.adapter import make_receiver
from hil_sensors.models.gnss_constellation.almanac import Almanac, load_almanac, parse_sem, parse_yuma
from hil_sensors.models.gnss_constellation.config import (
    ConstellationConfig,
    load_constellation_config,
    parse_constellation_config,
)
from hil_sensors.models.gnss_constellation.receiver import ConstellationOutput, ConstellationReceiver

__all__ = [
    "Almanac",
    "ConstellationConfig",
    "ConstellationOutput",
    "ConstellationReceiver",
    "load_almanac",
    "load_constellation_config",
    "make_receiver",
    "parse_constellation_config",
    "parse_sem",
    "parse_yuma",
]
