"""The fault-list schema: faults written in YAML, for campaigns, the injector and the CLI.

A fault list is one of: a bare list of fault mappings; a mapping with ``faults`` (and optionally
``seed``); or a campaign-shaped mapping, whose ``sensors`` give the targets (instance -> kind) and
whose ``faults`` are read (with ``base:`` files merged, as a campaign does). The rest of a campaign
(vehicle, task, ...) is the campaign schema's business (hil_campaigns), not the fault list's: the
injector schedules faults, it does not fly vehicles.

Every fault is built by ``FaultCase.from_dict`` and checked by ``FaultCase.validate`` (the one place
that builds a FaultCase); errors come back with ``file:line`` and the field path
(``faults[2].magnitude``). A fault without ``fault_id`` gets ``f<n>-<mode>``, and without ``seed`` one
derived from the list's seed and its index, so a campaign seed changes every random process.
``mode: null`` written bare means the null fault mode, not a missing mode.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from hil_common.config import Ctx, Doc, FieldPath, config_dir, load_with_base, resolve_config_file
from hil_common.errors import HilError
from hil_faults.errors import FaultError
from hil_faults.models import catalog, profile
from hil_faults.models.fault import FaultCase

__all__ = [
    "campaigns_dir",
    "fault_items",
    "fix_null_modes",
    "load_fault_file",
    "read_campaign_file",
    "parse_fault_source",
    "parse_faults",
    "sensor_kind",
]

_SEED_RANGE = "0..2^64-1"


def campaigns_dir() -> Path:
    """The workspace's config/campaigns (the campaign library)."""
    d = config_dir()
    if d is None:
        raise FaultError("campaign: cannot find config/campaigns (set HIL_ROOT to the workspace root)")
    return d / "campaigns"


def fix_null_modes(doc: Doc) -> None:
    """``mode: null`` (unquoted) means the null fault mode, not a missing mode."""
    for path in doc.bare_null:
        if path and path[-1] == "mode":
            parent: Any = doc.data
            for p in path[:-1]:
                parent = parent[p]
            parent["mode"] = "null"


def _field_path(fld: str) -> FieldPath:
    if not fld:
        return ()
    return tuple(fld.split("."))


def _strip(msg: str, fld: str) -> str:
    """Drop the 'fault ... field 'x': ' prefix of a FaultError message (the loader adds its own)."""
    tag = f"field '{fld}': "
    return msg.split(tag, 1)[1] if tag in msg else msg


def fault_items(ctx: Ctx, items: Any, path: FieldPath, seed: int, targets: Mapping[str, str] | None,
                duration_s: float | None, auto_ids: set[str] | None = None) -> tuple[FaultCase, ...]:
    """The validated faults of a YAML list at ``path``: ids and seeds filled in, ids unique, and with
    ``duration_s`` every onset before the end. ``auto_ids`` (when given) receives the ids filled in."""
    if items is None:
        return ()
    if not isinstance(items, list):
        raise ctx.fail(path, "must be a list of fault mappings")
    out: list[FaultCase] = []
    seen: dict[str, int] = {}
    for i, item in enumerate(items):
        p = path + (i,)
        try:
            f = FaultCase.from_dict(item)
        except FaultError as exc:
            raise ctx.fail(p + _field_path(exc.field), _strip(str(exc), exc.field)) from None
        if not f.fault_id:
            f = f.with_id(f"f{i + 1}-{f.mode}")
            if auto_ids is not None:
                auto_ids.add(f.fault_id)
        if not isinstance(item, Mapping) or "seed" not in item:
            f = f.replace(seed=profile.stream_key(seed, "fault", i))
        try:
            f.validate(targets=targets)
        except FaultError as exc:
            raise ctx.fail(p + _field_path(exc.field), _strip(str(exc), exc.field)) from None
        if f.fault_id in seen:
            raise ctx.fail(p + ("fault_id",), f"duplicate fault id {f.fault_id!r} (also faults[{seen[f.fault_id]}])")
        if duration_s is not None and f.onset_s >= duration_s:
            raise ctx.fail(p + ("onset_s",), f"{f.onset_s:g} s is not before the campaign end "
                           f"(duration_s {duration_s:g}); allowed: [0, {duration_s:g})")
        seen[f.fault_id] = i
        out.append(f)
    return tuple(out)


def sensor_kind(ctx: Ctx, name: Any, spec: Any) -> str:
    """The kind of sensor instance ``name`` (``sensors.<name>`` of a campaign): its ``kind`` key, else
    read from the name (``imu0`` -> imu); a contradiction or an unknown kind is an error."""
    p: FieldPath = ("sensors", name)
    if not isinstance(name, str) or not name:
        raise ctx.fail(p, "sensor instance names must be strings (imu0, mag0, baro0, gnss0)")
    inferred = catalog.kind_of_target(name)
    given = spec.get("kind") if isinstance(spec, Mapping) else None
    if given is None:
        if inferred is None:
            raise ctx.fail(p + ("kind",), f"required (a string); allowed: {catalog.allowed(catalog.SENSOR_KINDS)}")
        return inferred
    if not isinstance(given, str):
        raise ctx.fail(p + ("kind",), f"must be a string, got {given!r}")
    if given not in catalog.SENSOR_KINDS:
        raise ctx.fail(p + ("kind",), f"unknown value {given!r}; allowed: {catalog.allowed(catalog.SENSOR_KINDS)}")
    if inferred is not None and given != inferred:
        raise ctx.fail(p + ("kind",), f"{given!r} contradicts the instance name {name!r} ({inferred})")
    return given


def _seed(ctx: Ctx, data: Mapping[str, Any], default: int) -> int:
    s = data.get("seed", default)
    if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2**64:
        raise ctx.fail(("seed",), f"must be an integer in {_SEED_RANGE}, got {s!r}")
    return s


def parse_fault_source(text: str, *, source: str = "<text>", targets: Mapping[str, str] | None = None,
                       base_dir: Path | str | None = None, seed: int = 0,
                       roots: Sequence[Path] | None = None, auto_ids: set[str] | None = None
                       ) -> tuple[tuple[FaultCase, ...], dict[str, str] | None]:
    """The faults of YAML text and, when the text is campaign-shaped (has ``sensors``), its targets.

    A bare list or a ``{faults, seed}`` mapping is checked against ``targets`` (None = instance names
    read as <kind><n>). ``roots`` limits where ``base:`` files may be read from (None: anywhere).
    ``auto_ids`` (when given) receives the ids derived for id-less faults (``f<n>-<mode>``).
    """
    faults, found, _ = _parse_named(text, source, targets, base_dir, seed, roots, auto_ids)
    return faults, found


def _parse_named(text: str, source: str, targets: Mapping[str, str] | None, base_dir: Path | str | None,
                 seed: int, roots: Sequence[Path] | None, auto_ids: set[str] | None
                 ) -> tuple[tuple[FaultCase, ...], dict[str, str] | None, str | None]:
    """parse_fault_source and the text's own ``name`` (a non-empty string, else None), from one parse."""
    try:
        return _parse_fault_source(text, source, targets, base_dir, seed, roots, auto_ids)
    except FaultError:
        raise
    except (ValueError, RecursionError) as exc:  # PyYAML's constructors: a 5000-digit int, deep nesting
        why = "a number too long to convert" if "digits" in str(exc) else type(exc).__name__
        raise FaultError(f"{source}: not valid YAML: {why}") from None


def _parse_fault_source(text: str, source: str, targets: Mapping[str, str] | None, base_dir: Path | str | None,
                        seed: int, roots: Sequence[Path] | None, auto_ids: set[str] | None
                        ) -> tuple[tuple[FaultCase, ...], dict[str, str] | None, str | None]:
    doc = Doc(text, source, FaultError)
    fix_null_modes(doc)
    data = doc.data
    ctx = Ctx(doc.marks, source, FaultError)
    if isinstance(data, list):
        return fault_items(ctx, data, (), seed, targets, None, auto_ids), None, None
    if isinstance(data, dict) and set(data) <= {"faults", "seed"}:
        return (fault_items(ctx, data.get("faults"), ("faults",), _seed(ctx, data, seed), targets, None, auto_ids),
                None, None)
    if not isinstance(data, dict):
        raise ctx.fail((), "must be a campaign mapping, a mapping with 'faults', or a list of faults")
    bdir = Path(base_dir) if base_dir is not None else None
    merged, marks, _ = load_with_base(text, source, bdir, default_dir=campaigns_dir(), error=FaultError,
                                      roots=roots, on_doc=fix_null_modes)
    ctx = Ctx(marks, source, FaultError)
    if "faults" not in merged and "sensors" not in merged:  # e.g. a text file that parses as one key:
        raise ctx.fail((), "not a fault list or campaign: no 'faults' or 'sensors' key")  # its keys unsaid
    sensors = merged.get("sensors")
    found: dict[str, str] | None = None
    if sensors is not None:
        if not isinstance(sensors, dict) or not sensors:
            raise ctx.fail(("sensors",), "required: a mapping of sensor instance -> {chip, rate_hz, fidelity}")
        found = {str(n): sensor_kind(ctx, n, s) for n, s in sensors.items()}
    dur = merged.get("duration_s")
    duration_s = float(dur) if isinstance(dur, int | float) and not isinstance(dur, bool) else None
    faults = fault_items(ctx, merged.get("faults"), ("faults",), _seed(ctx, merged, seed),
                         found if found is not None else targets, duration_s, auto_ids)
    name = data.get("name")  # this file's own name (a base's is not inherited)
    return faults, found, name if isinstance(name, str) and name else None


def parse_faults(text: str, *, source: str = "<text>", targets: Mapping[str, str] | None = None,
                 base_dir: Path | str | None = None, seed: int = 0) -> tuple[FaultCase, ...]:
    """The faults of YAML text (see ``parse_fault_source``)."""
    return parse_fault_source(text, source=source, targets=targets, base_dir=base_dir, seed=seed)[0]


def read_campaign_file(path: str | Path, error: type[HilError] = FaultError) -> tuple[Path, str]:
    """The path and text of a campaign (or fault list) file: a path, or a name in config/campaigns
    (``default``, ``modes/imu0_bias``; resolve_config_file's rule); a missing or unreadable file raises
    ``error`` naming it."""
    given = Path(path)
    library = None if given.is_absolute() or given.is_file() else campaigns_dir()
    p = resolve_config_file(path, fail=lambda msg: error(msg, field="path"), default_dir=library,
                            here_first=True, add_suffix=".yaml", what="campaign file")
    try:
        return p, p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"campaign file {str(p)!r}: {getattr(exc, 'strerror', None) or exc}", field="path") from None


def load_fault_file(path: str | Path, roots: Sequence[Path] | None = None
                    ) -> tuple[tuple[FaultCase, ...], dict[str, str] | None, str]:
    """The faults, targets and name of a fault or campaign file: a path, or a name in config/campaigns
    (``default``, ``modes/imu0_bias``). The name is the file's ``name`` key, else its stem."""
    p, text = read_campaign_file(path)
    faults, targets, name = _parse_named(text, str(p), None, p.parent, 0, roots, None)
    return faults, targets, name or p.stem
