"""flight_events: crashes, landings, flips and geofence breaches found in the true state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil_dynamics.errors import DynamicsError
from hil_dynamics.models.outcome import FlightLimits, flight_events, tilt_deg
from hil_dynamics.models.sim import simulate
from hil_dynamics.models.state import TruthBatch


def _truth(n: int, *, vd: float = 0.0, ground_from: int | None = None, roll_deg: np.ndarray | None = None,
           north_m: np.ndarray | None = None) -> TruthBatch:
    t = np.arange(n, dtype=np.int64) * 10_000_000
    roll = np.radians(roll_deg if roll_deg is not None else np.zeros(n))
    q = np.stack([np.cos(roll / 2), np.sin(roll / 2), np.zeros(n), np.zeros(n)], axis=1)
    pos = np.zeros((n, 3))
    pos[:, 2] = -5.0
    if north_m is not None:
        pos[:, 0] = north_m
    vel = np.zeros((n, 3))
    vel[:, 2] = vd
    ground = np.zeros(n, bool)
    if ground_from is not None:
        ground[ground_from:] = True
    z3, z1 = np.zeros((n, 3)), np.zeros(n)
    return TruthBatch(t_ns=t, pos_ned_m=pos, lat_deg=z1, lon_deg=z1, alt_m=z1, vel_ned_mps=vel, vel_frd_mps=z3,
                      quat_wxyz=q, euler_rpy_rad=z3, omega_frd_radps=z3, alpha_frd_radps2=z3, accel_ned_mps2=z3,
                      specific_force_frd_mps2=z3, gravity_ned_mps2=z3, wind_ned_mps=z3, airspeed_frd_mps=z3,
                      ambient_temp_degc=z1, ambient_pressure_pa=z1, air_density_kgpm3=z1, mag_field_ned_t=z3,
                      on_ground=ground)


def test_tilt_is_the_angle_between_body_down_and_world_down():
    roll = np.radians([0.0, 30.0, 90.0, 180.0])
    q = np.stack([np.cos(roll / 2), np.sin(roll / 2), 0 * roll, 0 * roll], axis=1)
    assert tilt_deg(q) == pytest.approx([0.0, 30.0, 90.0, 180.0], abs=1e-9)
    assert tilt_deg(2.0 * q) == pytest.approx([0.0, 30.0, 90.0, 180.0], abs=1e-9)  # not normalised


def test_a_fast_ground_contact_is_an_impact_and_a_slow_one_a_touchdown():
    (ev,) = flight_events(_truth(50, vd=6.0, ground_from=30))
    assert ev.kind == "impact" and ev.t_ns == 300_000_000 and ev.value == pytest.approx(6.0)
    (ev,) = flight_events(_truth(50, vd=0.4, ground_from=30))
    assert ev.kind == "touchdown"
    (ev,) = flight_events(_truth(50, vd=0.4, ground_from=30, roll_deg=np.full(50, 75.0)))
    assert ev.kind == "impact" and "tilt 75" in ev.detail


def test_a_flip_is_one_event_per_episode_and_the_geofence_is_optional():
    roll = np.zeros(100)
    roll[20:40] = 120.0
    roll[60:70] = 100.0
    evs = flight_events(_truth(100, roll_deg=roll))
    assert [(e.kind, e.t_ns) for e in evs] == [("flip", 200_000_000), ("flip", 600_000_000)]
    north = np.linspace(0.0, 200.0, 100)
    assert flight_events(_truth(100, north_m=north)) == []
    (g,) = flight_events(_truth(100, north_m=north), FlightLimits(geofence_radius_m=100.0))
    assert g.kind == "geofence" and g.t_ns == 500_000_000


def test_a_nominal_hover_has_no_event_and_bad_limits_are_refused():
    truth = simulate("quad_x_f450", {"type": "hover", "alt_m": 5.0}, duration_s=3.0, seed=1)
    assert flight_events(truth) == []
    with pytest.raises(DynamicsError, match="limits.impact_speed_mps"):
        FlightLimits(impact_speed_mps=-1.0)
    with pytest.raises(DynamicsError, match="geofence_radius_m"):
        FlightLimits(geofence_radius_m=math.nan)
