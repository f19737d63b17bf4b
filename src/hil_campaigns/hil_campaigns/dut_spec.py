"""A campaign's ``dut`` key: which device under test flies the vehicle (the schema; the parameter file
is found by hil_autopilot's one lookup, ``hil_autopilot.models.params.find_params``).

``dut: reference`` (the default when config/autopilot has a parameter file for the vehicle, else
``none``), ``dut: none`` (open loop: the truth-state controller), or a mapping ``{name, path, params,
status_rate_hz, twin}``. ``path: message`` (the default) feeds the DUT the sensor messages; ``path: chip``
feeds the chip emulators and the DUT reads them through its drivers over the emulated buses, with the
communication faults on the bytes (``hil_campaigns.closedloop_chip``). ``twin`` flies the fault-free twin
(same campaign and seed, no faults) for the run summary's errors against it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil_autopilot.models.params import find_params, params_names
from hil_campaigns.errors import CampaignError
from hil_common.config import Ctx, allowed
from hil_common.errors import HilError

__all__ = ["DUT_NAMES", "DUT_PATHS", "DutSpec", "default_dut", "params_file", "require_params_file"]

DUT_NAMES = ("reference", "none")
DUT_PATHS = ("message", "chip")
_KEYS = ("name", "path", "params", "status_rate_hz", "twin")


@dataclass(frozen=True)
class DutSpec:
    """A campaign's device under test (see the module doc)."""

    name: str = "reference"
    path: str = "message"
    params: str | None = None  # a name in config/autopilot or a YAML path; None: the vehicle's name
    status_rate_hz: float = 50.0  # how often the estimate and status are recorded
    twin: bool = True  # fly the fault-free twin for the run summary

    @property
    def closed_loop(self) -> bool:
        return self.name != "none"

    @classmethod
    def from_mapping(cls, value: Any, ctx: Ctx | None = None, vehicle: str | Mapping[str, Any] | None = None
                     ) -> DutSpec:
        """``dut: reference | none`` or ``dut: {name, path, params, status_rate_hz, twin}``. Errors go through
        ``ctx`` (a campaign file's: they name its line) as ``CampaignError``s naming the field; with
        ``vehicle``, a closed-loop DUT's parameter file must exist."""
        c = ctx or Ctx({}, "dut", CampaignError)

        def fail(key: str | None, msg: str) -> HilError:
            return c.fail(("dut",) if key is None else ("dut", key), msg)

        if value is None:
            return cls()
        if isinstance(value, str):
            value = {"name": value}
        if not isinstance(value, Mapping):
            raise fail(None, f"must be a DUT name ({allowed(DUT_NAMES)}) or a mapping of {allowed(_KEYS)}")
        for k in value:
            if k not in _KEYS:
                raise fail(str(k), f"unknown key {k!r}; allowed: {allowed(_KEYS)}")
        name = value.get("name", "reference")
        if name not in DUT_NAMES:
            raise fail("name", f"unknown DUT {name!r}; allowed: {allowed(DUT_NAMES)}")
        path = value.get("path", "message")
        if path not in DUT_PATHS:
            raise fail("path", f"unknown path {path!r}; allowed: {allowed(DUT_PATHS)}")
        if path == "chip" and name != "reference":
            raise fail("path", f"'chip' needs the reference DUT (its board support reads the buses), not {name!r}")
        params = value.get("params")
        if params is not None and (not isinstance(params, str) or not params):
            raise fail("params", "must be a parameter file name or path")
        rate = value.get("status_rate_hz", 50.0)
        if isinstance(rate, bool) or not isinstance(rate, int | float) or not 0.1 <= rate <= 1000.0:
            raise fail("status_rate_hz", f"{rate!r} out of range; allowed: [0.1, 1000] Hz")
        twin = value.get("twin", True)
        if not isinstance(twin, bool):
            raise fail("twin", f"must be true or false, got {twin!r}")
        spec = cls(str(name), str(path), params, float(rate), twin)
        if vehicle is not None and spec.closed_loop:
            require_params_file(spec, vehicle, c)
        return spec


def params_file(spec: DutSpec, vehicle: str | Mapping[str, Any]) -> Path | None:
    """The autopilot parameter file of ``spec`` for ``vehicle``: ``spec.params`` as a .yaml path, else
    config/autopilot/<params or vehicle name>.yaml; None when there is none (hil_autopilot's lookup)."""
    return find_params(_params_name(spec, vehicle))


def _params_name(spec: DutSpec, vehicle: str | Mapping[str, Any]) -> str:
    return spec.params or (vehicle if isinstance(vehicle, str) else str(vehicle.get("name", "")))


def require_params_file(spec: DutSpec, vehicle: str | Mapping[str, Any], ctx: Ctx | None = None) -> Path:
    """``params_file``, or a ``CampaignError`` (through ``ctx``) naming ``dut.params`` and the files there are."""
    found = params_file(spec, vehicle)
    if found is None:
        raise (ctx or Ctx({}, "dut", CampaignError)).fail(
            ("dut", "params"), f"no autopilot parameter file {_params_name(spec, vehicle)!r}; allowed: "
                               f"{allowed(params_names())} (config/autopilot) or a .yaml path")
    return found


def default_dut(vehicle: str | Mapping[str, Any]) -> DutSpec:
    """``reference`` when config/autopilot has the vehicle's parameter file, else ``none``."""
    return DutSpec() if params_file(DutSpec(), vehicle) is not None else DutSpec(name="none")
