"""A campaign's ``dut`` key: which device under test flies the vehicle (the schema only; no DUT code).

``dut: reference`` (the default when config/autopilot has a parameter file for the vehicle, else
``none``), ``dut: none`` (open loop: the truth-state controller), or a mapping ``{name, path, params,
status_rate_hz, twin}``. ``path: message`` feeds the DUT the sensor messages; ``path: chip`` (drivers
over the emulated buses) is refused until the chip-path DUT exists. ``twin`` flies the fault-free twin
(same campaign and seed, no faults) for the run summary's errors against it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil_campaigns.errors import CampaignError
from hil_common.config import allowed, config_dir

__all__ = ["DUT_NAMES", "DUT_PATHS", "DutSpec", "default_dut", "params_file"]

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
    def from_mapping(cls, value: Any) -> DutSpec:
        """``dut: reference | none`` or ``dut: {name, path, params, status_rate_hz}``."""
        if value is None:
            return cls()
        if isinstance(value, str):
            value = {"name": value}
        if not isinstance(value, Mapping):
            raise CampaignError(f"field 'dut': must be a DUT name ({allowed(DUT_NAMES)}) or a mapping of "
                                f"{allowed(_KEYS)}", field="dut")
        for k in value:
            if k not in _KEYS:
                raise CampaignError(f"field 'dut.{k}': unknown key {k!r}; allowed: {allowed(_KEYS)}", field=f"dut.{k}")
        name = value.get("name", "reference")
        if name not in DUT_NAMES:
            raise CampaignError(f"field 'dut.name': unknown DUT {name!r}; allowed: {allowed(DUT_NAMES)}",
                                field="dut.name")
        path = value.get("path", "message")
        if path not in DUT_PATHS:
            raise CampaignError(f"field 'dut.path': unknown path {path!r}; allowed: {allowed(DUT_PATHS)}",
                                field="dut.path")
        if path == "chip":
            raise CampaignError("field 'dut.path': 'chip' (drivers over the emulated buses) is not built yet; "
                                "allowed now: message", field="dut.path")
        params = value.get("params")
        if params is not None and (not isinstance(params, str) or not params):
            raise CampaignError("field 'dut.params': must be a parameter file name or path", field="dut.params")
        rate = value.get("status_rate_hz", 50.0)
        if isinstance(rate, bool) or not isinstance(rate, int | float) or not 0.1 <= rate <= 1000.0:
            raise CampaignError(f"field 'dut.status_rate_hz': {rate!r} out of range; allowed: [0.1, 1000] Hz",
                                field="dut.status_rate_hz")
        twin = value.get("twin", True)
        if not isinstance(twin, bool):
            raise CampaignError(f"field 'dut.twin': must be true or false, got {twin!r}", field="dut.twin")
        return cls(str(name), str(path), params, float(rate), twin)


def params_file(spec: DutSpec, vehicle: str | Mapping[str, Any]) -> Path:
    """The autopilot parameter file of ``spec`` for ``vehicle`` (config/autopilot/<name>.yaml)."""
    name = spec.params or (vehicle if isinstance(vehicle, str) else str(vehicle.get("name", "")))
    p = Path(name)
    if p.suffix == ".yaml" and p.is_file():
        return p
    cfg = config_dir()
    cand = (cfg / "autopilot" / f"{name}.yaml") if cfg is not None else None
    if cand is None or not cand.is_file():
        names = sorted(q.stem for q in (cfg / "autopilot").glob("*.yaml")) if cfg is not None else []
        raise CampaignError(f"field 'dut.params': no autopilot parameter file {name!r}; allowed: {allowed(names)} "
                            f"(config/autopilot) or a .yaml path", field="dut.params")
    return cand




def default_dut(vehicle: str | Mapping[str, Any]) -> DutSpec:
    """``reference`` when config/autopilot has the vehicle's parameter file, else ``none``."""
    try:
        params_file(DutSpec(), vehicle)
    except CampaignError:
        return DutSpec(name="none")
    return DutSpec()
