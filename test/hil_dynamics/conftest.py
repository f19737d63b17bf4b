"""Shared fixtures of the hil_dynamics tests: vehicle variants built from the shipped airframe files."""

from __future__ import annotations

import copy
from typing import Any

import pytest
import yaml

from hil_dynamics.models.airframe import vehicles_dir


def vehicle_dict(name: str) -> dict[str, Any]:
    """The parsed airframe file ``config/vehicles/<name>.yaml`` (a fresh copy to modify)."""
    return copy.deepcopy(yaml.safe_load((vehicles_dir() / f"{name}.yaml").read_text()))


@pytest.fixture
def bare_quad() -> dict[str, Any]:
    """The F450 without aerodynamic drag or damping: pure rigid body + rotors + landing gear."""
    v = vehicle_dict("quad_x_f450")
    v["drag"] = {}
    v["name"] = "bare_quad"
    return v
