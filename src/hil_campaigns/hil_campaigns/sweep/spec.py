"""Sweep files: parsing and validation into a frozen :class:`SweepSpec` of :class:`Param` axes.

A sweep file (YAML, see ``docs/sweeps.md``) names a base campaign and parameters addressed by
dotted paths into the campaign *document* (:mod:`~hil_campaigns.sweep.paths`); several paths joined
by commas vary together (``faults.0.target,faults.0.quantity``). The file is read with the project's
YAML reader (``hil_common.config.Doc``: the line of every value; duplicate keys and oversized input
refused). The base campaign goes through the campaign loader (its own ``base:`` inheritance
merged), every parameter path must exist in it, and two spellings of one value are refused.
Errors name the sweep file, the line and the field.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hil_campaigns.campaign import load_campaign
from hil_campaigns.errors import CampaignError
from hil_campaigns.runner.models import plain
from hil_campaigns.sweep.paths import get_path, location
from hil_common.config import Doc, YamlLoader
from hil_common.errors import HilError

__all__ = ["GRID_KINDS", "MAX_RUNS", "RANDOM_KINDS", "SCALES", "SEED_POLICIES", "STRATEGIES", "BoundarySpec",
           "Param", "SweepSpec",
           "load_sweep", "load_sweep_text", "plain"]

STRATEGIES: tuple[str, ...] = ("grid", "random", "boundary")
SEED_POLICIES: tuple[str, ...] = ("per_run", "common")
GRID_KINDS: tuple[str, ...] = ("values", "linspace", "logspace", "integers")
RANDOM_KINDS: tuple[str, ...] = ("values", "choice", "uniform", "loguniform", "normal", "integers",
                                 "linspace", "logspace")
MAX_RUNS = 1_000_000

_TOP_KEYS = ("name", "description", "base", "seed", "strategy", "samples", "replicates", "timeout_s",
             "seed_path", "seed_policy", "mode", "report", "parameters", "boundary")
_BOUNDARY_KEYS = ("parameter", "range", "initial", "tolerance", "scale", "onset", "max_runs")
SCALES = ("linear", "log")


@dataclass(frozen=True)
class Param:
    """One sweep axis: one path (or several linked paths) and how its values are produced.

    ``kind`` is one of ``values`` (explicit list; tuples for linked paths), ``linspace`` /
    ``logspace`` ``(start, stop, n)``, ``integers`` ``(lo, hi)`` inclusive, and for random sweeps
    also ``choice`` (= values), ``uniform`` / ``loguniform`` ``(low, high)``, ``normal`` ``(mean, std)``.
    ``round_digits`` rounds drawn or generated floats; linspace/logspace points are kept to 12
    significant digits so grid values read as written (0.6, not 0.6000000000000001).
    """

    paths: tuple[str, ...]
    kind: str
    args: tuple[Any, ...]
    line: int = 0
    round_digits: int | None = None

    @property
    def key(self) -> str:
        return ",".join(self.paths)

    def _round(self, v: Any) -> Any:
        v = plain(v)
        if self.round_digits is not None and isinstance(v, float):
            return round(v, self.round_digits)
        return v

    def grid_values(self) -> list[tuple[Any, ...]]:
        """Every value of this axis, each a tuple with one entry per path."""
        if self.kind in ("values", "choice"):
            vals = list(self.args)
        elif self.kind == "linspace":  # 12 significant digits: 0.6, not 0.6000000000000001
            a, b, n = self.args
            vals = [float(f"{v:.12g}") for v in np.linspace(float(a), float(b), int(n))]
        elif self.kind == "logspace":
            a, b, n = self.args
            vals = [float(f"{v:.12g}") for v in np.geomspace(float(a), float(b), int(n))]
        elif self.kind == "integers":
            lo, hi = self.args
            vals = list(range(int(lo), int(hi) + 1))
        else:
            raise CampaignError(f"parameter {self.key}: {self.kind} has no grid values; "
                             f"allowed in a grid: {', '.join(GRID_KINDS)}", field="parameters")
        if len(self.paths) == 1:
            return [(self._round(v),) for v in vals]
        return [tuple(self._round(x) for x in v) for v in vals]

    def draw(self, rng: np.random.Generator) -> tuple[Any, ...]:
        """One random value of this axis (a tuple with one entry per path)."""
        if self.kind in ("values", "choice", "linspace", "logspace"):
            vals = self.grid_values()
            return vals[int(rng.integers(len(vals)))]
        if self.kind == "uniform":
            v: Any = rng.uniform(float(self.args[0]), float(self.args[1]))
        elif self.kind == "loguniform":
            v = math.exp(rng.uniform(math.log(float(self.args[0])), math.log(float(self.args[1]))))
        elif self.kind == "normal":
            v = rng.normal(float(self.args[0]), float(self.args[1]))
        elif self.kind == "integers":
            v = int(rng.integers(int(self.args[0]), int(self.args[1]), endpoint=True))
        else:
            raise CampaignError(f"parameter {self.key}: unknown kind {self.kind!r}; allowed: "
                             f"{', '.join(RANDOM_KINDS)}", field="parameters")
        return (self._round(float(v) if not isinstance(v, int) else v),)


@dataclass(frozen=True)
class BoundarySpec:
    """``strategy: boundary``: the magnitude path searched over ``[lo, hi]`` (``initial`` evenly spaced
    points, then bisection of every bracket whose outcome classes differ until narrower than
    ``tolerance``), optionally at each of ``onsets`` (values of ``onset_path``), at most ``max_runs``
    runs (see :mod:`hil_campaigns.sweep.boundary`)."""

    path: str
    lo: float
    hi: float
    initial: int = 5
    tolerance: float = 0.0
    scale: str = "linear"
    onset_path: str | None = None
    onsets: tuple[float, ...] = ()
    max_runs: int = 200

    @property
    def paths(self) -> tuple[str, ...]:
        return (self.path,) if self.onset_path is None else (self.path, self.onset_path)

    def initial_points(self) -> list[float]:
        if self.scale == "log":
            pts = np.geomspace(self.lo, self.hi, self.initial)
        else:
            pts = np.linspace(self.lo, self.hi, self.initial)
        return [float(f"{v:.12g}") for v in pts]

    def initial_param(self) -> Param:
        """The first round's points as one linked ``values`` axis (magnitude, onset)."""
        if self.onset_path is None:
            return Param(paths=self.paths, kind="values", args=tuple(self.initial_points()))
        return Param(paths=self.paths, kind="values",
                     args=tuple((m, o) for o in self.onsets for m in self.initial_points()))


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file (see the module docstring and ``docs/sweeps.md``)."""

    name: str
    source: str
    base_path: Path
    base_text: str
    seed: int
    strategy: str
    parameters: tuple[Param, ...]
    samples: int = 0
    replicates: int = 1
    seed_path: str = "seed"
    seed_policy: str = "per_run"
    mode: str = "offline"
    description: str = ""
    text: str = ""
    report: bool = False
    timeout_s: float = 0.0  # per run, wall seconds; 0 = no limit
    boundary: BoundarySpec | None = None  # strategy boundary: the search; parameters end with its first round

    def base_doc(self) -> Any:
        """A fresh copy of the base campaign document."""
        return yaml.load(self.base_text, Loader=YamlLoader)  # noqa: S506 - a SafeLoader subclass


def _err(source: str, line: int | None, fld: str, message: str) -> CampaignError:
    where = f"{source}:{line}" if line else source
    return CampaignError(f"{where}: {fld}: {message}", field=fld)


def _number(value: Any, source: str, line: int | None, fld: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(float(value)):
        raise _err(source, line, fld, f"must be a finite number, got {value!r}")
    return float(value)


def _parse_param(key: Any, value: Any, strategy: str, source: str, lines: dict[tuple[Any, ...], int],
                 base_doc: Any) -> Param:
    line = lines.get(("parameters", key))
    fld = f"parameters.{key}"
    if not isinstance(key, str) or not key.strip():
        raise _err(source, line, "parameters", f"keys are dotted paths, got {key!r}")
    paths = tuple(p.strip() for p in key.split(","))
    for p in paths:
        try:
            location(base_doc, p)
        except HilError as exc:
            raise _err(source, line, fld, f"{exc} (in the base campaign)") from None
    if len(set(paths)) != len(paths):
        raise _err(source, line, fld, "a path is repeated in a linked parameter")
    allowed = RANDOM_KINDS if strategy == "random" else GRID_KINDS
    round_digits: int | None = None
    if isinstance(value, list):
        kind, args = "values", value
    elif isinstance(value, Mapping):
        extra = dict(value)
        if "round" in extra:
            r = extra.pop("round")
            if isinstance(r, bool) or not isinstance(r, int) or not 0 <= r <= 15:
                raise _err(source, line, f"{fld}.round", f"must be an integer 0..15, got {r!r}")
            round_digits = r
        if len(extra) != 1:
            raise _err(source, line, fld, f"give exactly one of: {', '.join(allowed)} (and optionally round), "
                                          f"got {', '.join(map(str, extra)) or 'nothing'}")
        kind, args = next(iter(extra.items()))
        if kind not in allowed:
            hint = " (random distributions need strategy: random)" if kind in RANDOM_KINDS else ""
            raise _err(source, line, fld, f"unknown kind {kind!r} for strategy {strategy}; "
                                          f"allowed: {', '.join(allowed)}{hint}")
        if not isinstance(args, list):
            raise _err(source, line, f"{fld}.{kind}", f"must be a list, got {args!r}")
    else:
        raise _err(source, line, fld, "must be a list of values or a mapping like "
                                      "{linspace: [start, stop, n]}" + (", {uniform: [low, high]}" if strategy == "random" else ""))
    if kind in ("values", "choice"):
        if not args:
            raise _err(source, line, fld, "needs at least one value")
        if len(paths) > 1:
            for i, v in enumerate(args):
                if not isinstance(v, list) or len(v) != len(paths):
                    raise _err(source, line, f"{fld}[{i}]",
                               f"linked paths need lists of {len(paths)} values ({', '.join(paths)}), got {v!r}")
            args = [tuple(v) for v in args]
        # ``mode: null`` is the null-output fault mode (as in campaign files), not a missing value
        is_mode = [re.split(r"[.\]]", p)[-1] == "mode" for p in paths]
        if any(is_mode):
            if len(paths) == 1:
                args = ["null" if v is None else v for v in args]
            else:
                args = [tuple("null" if (m and x is None) else x for m, x in zip(is_mode, v, strict=True))
                        for v in args]
    else:
        if len(paths) > 1:
            raise _err(source, line, fld, f"linked paths take an explicit list of value tuples, not {kind}")
        need = 3 if kind in ("linspace", "logspace") else 2
        if len(args) != need:
            shape = "[start, stop, n]" if need == 3 else ("[lo, hi]" if kind == "integers" else
                                                          "[mean, std]" if kind == "normal" else "[low, high]")
            raise _err(source, line, f"{fld}.{kind}", f"needs {shape}, got {args!r}")
        nums = [_number(a, source, line, f"{fld}.{kind}") for a in args]
        if kind in ("linspace", "logspace"):
            if nums[2] < 1 or nums[2] != int(nums[2]):
                raise _err(source, line, f"{fld}.{kind}", f"n must be a positive integer, got {args[2]!r}")
            if kind == "logspace" and (nums[0] <= 0 or nums[1] <= 0):
                raise _err(source, line, f"{fld}.{kind}", "start and stop must be > 0")
        if kind == "integers":
            if any(n != int(n) for n in nums) or nums[1] < nums[0]:
                raise _err(source, line, f"{fld}.{kind}", f"needs integers lo <= hi, got {args!r}")
        if kind in ("uniform", "loguniform") and not nums[0] < nums[1]:
            raise _err(source, line, f"{fld}.{kind}", f"needs low < high, got {args!r}")
        if kind == "loguniform" and nums[0] <= 0:
            raise _err(source, line, f"{fld}.{kind}", "low must be > 0")
        if kind == "normal" and nums[1] < 0:
            raise _err(source, line, f"{fld}.{kind}", "std must be >= 0")
    return Param(paths=paths, kind=kind, args=tuple(args), line=line or 0, round_digits=round_digits)


def _parse_boundary(value: Any, source: str, lines: dict[tuple[Any, ...], int], base_doc: Any) -> BoundarySpec:
    def line(*k: Any) -> int | None:
        return lines.get(("boundary",) + k) or lines.get(("boundary",))

    if not isinstance(value, Mapping):
        raise _err(source, line(), "boundary", "strategy boundary needs boundary: {parameter, range, ...}; keys: "
                   + ", ".join(_BOUNDARY_KEYS))
    for k in value:
        if k not in _BOUNDARY_KEYS:
            raise _err(source, line(k), f"boundary.{k}", f"unknown key; allowed: {', '.join(_BOUNDARY_KEYS)}")

    def path_of(key: str, v: Any) -> str:
        if not isinstance(v, str) or not v:
            raise _err(source, line(key), f"boundary.{key}", f"must be a dotted path into the base campaign, got {v!r}")
        try:
            current = get_path(base_doc, v)
        except HilError as exc:
            raise _err(source, line(key), f"boundary.{key}", f"{exc} (in the base campaign)") from None
        if isinstance(current, bool) or not isinstance(current, int | float):
            raise _err(source, line(key), f"boundary.{key}", f"{v} holds {current!r} in the base campaign; "
                                                              "allowed: a numeric field")
        return v

    if "parameter" not in value or "range" not in value:
        raise _err(source, line(), "boundary", "needs parameter (the magnitude path) and range: [lo, hi]")
    path = path_of("parameter", value["parameter"])
    rng = value["range"]
    if not isinstance(rng, list) or len(rng) != 2:
        raise _err(source, line("range"), "boundary.range", f"must be [lo, hi], got {rng!r}")
    lo, hi = (_number(v, source, line("range"), "boundary.range") for v in rng)
    if not lo < hi:
        raise _err(source, line("range"), "boundary.range", f"needs lo < hi, got {rng!r}")
    scale = value.get("scale", "linear")
    if scale not in SCALES:
        raise _err(source, line("scale"), "boundary.scale", f"unknown {scale!r}; allowed: {', '.join(SCALES)}")
    if scale == "log" and lo <= 0:
        raise _err(source, line("range"), "boundary.range", "scale log needs lo > 0")
    initial = value.get("initial", 5)
    if isinstance(initial, bool) or not isinstance(initial, int) or not 2 <= initial <= 1000:
        raise _err(source, line("initial"), "boundary.initial", f"must be an integer 2..1000, got {initial!r}")
    tol = _number(value.get("tolerance", (hi - lo) / 32.0), source, line("tolerance"), "boundary.tolerance")
    if not tol > 0:
        raise _err(source, line("tolerance"), "boundary.tolerance", f"must be > 0, got {tol!r}")
    max_runs = value.get("max_runs", 200)
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or not 1 <= max_runs <= MAX_RUNS:
        raise _err(source, line("max_runs"), "boundary.max_runs", f"must be an integer 1..{MAX_RUNS}, got {max_runs!r}")
    onset_path, onsets = None, ()
    if value.get("onset") is not None:
        onset = value["onset"]
        if not isinstance(onset, Mapping) or set(onset) != {"path", "values"} or not isinstance(onset["values"], list) \
                or not onset["values"]:
            raise _err(source, line("onset"), "boundary.onset", "must be {path: <onset path>, values: [t_s, ...]}")
        onset_path = path_of("onset", onset["path"])
        onsets = tuple(_number(v, source, line("onset"), "boundary.onset.values") for v in onset["values"])
        if len(set(onsets)) != len(onsets):
            raise _err(source, line("onset"), "boundary.onset.values", "a value is repeated")
        if onset_path == path:
            raise _err(source, line("onset"), "boundary.onset.path", "must differ from boundary.parameter")
    return BoundarySpec(path=path, lo=lo, hi=hi, initial=initial, tolerance=tol, scale=scale,
                        onset_path=onset_path, onsets=onsets, max_runs=max_runs)


def _base_document(path: Path, source: str, line: int | None) -> dict[str, Any]:
    """The base campaign as one self-contained document: validated by the campaign loader, with its
    own ``base:`` inheritance already merged (so the expanded file replays from any directory)."""
    try:
        campaign = load_campaign(path)
    except HilError as exc:
        raise _err(source, line, "base", f"the base campaign is invalid: {exc}") from None
    return plain(campaign.data)


def load_sweep_text(text: str, source: str = "<sweep>", base_dir: str | os.PathLike[str] | None = None) -> SweepSpec:
    """Parse and validate sweep YAML; ``base`` is resolved against ``base_dir`` (default: cwd)."""
    doc = Doc(text, source, CampaignError)  # the project's YAML reader: bad YAML, duplicate keys, budgets
    data = doc.data
    lines = {path: line for path, (_, line) in doc.marks.items()}
    if not isinstance(data, Mapping):
        raise _err(source, 1, "sweep", "the file must be a mapping with at least base, seed and parameters")
    for key in data:
        if key not in _TOP_KEYS:
            raise _err(source, lines.get((key,)), str(key), f"unknown key; allowed: {', '.join(_TOP_KEYS)}")

    def line(*k: Any) -> int | None:
        return lines.get(tuple(k))

    for req in ("base", "seed"):
        if req not in data:
            raise _err(source, 1, req, "is required")
    name = data.get("name", Path(source).stem if source != "<sweep>" else "sweep")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise _err(source, line("name"), "name", f"must match [A-Za-z0-9_.-]+, got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _err(source, line("description"), "description", "must be a string")
    seed = data["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise _err(source, line("seed"), "seed", f"must be an integer 0..2**63-1, got {seed!r}")
    strategy = data.get("strategy", "grid")
    if strategy not in STRATEGIES:
        raise _err(source, line("strategy"), "strategy", f"unknown {strategy!r}; allowed: {', '.join(STRATEGIES)}")
    samples = data.get("samples", 0)
    if strategy == "random":
        if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_RUNS:
            raise _err(source, line("samples") or 1, "samples",
                       f"a random sweep needs samples: an integer 1..{MAX_RUNS}, got {samples!r}")
    elif "samples" in data:
        raise _err(source, line("samples"), "samples", "only used with strategy: random")
    replicates = data.get("replicates", 1)
    if isinstance(replicates, bool) or not isinstance(replicates, int) or not 1 <= replicates <= MAX_RUNS:
        raise _err(source, line("replicates"), "replicates", f"must be an integer 1..{MAX_RUNS}, got {replicates!r}")
    seed_policy = data.get("seed_policy", "per_run")
    if seed_policy not in SEED_POLICIES:
        raise _err(source, line("seed_policy"), "seed_policy",
                   f"unknown {seed_policy!r}; allowed: {', '.join(SEED_POLICIES)}")
    mode = data.get("mode", "offline")
    if mode not in ("offline", "ros"):
        raise _err(source, line("mode"), "mode", f"unknown {mode!r}; allowed: offline, ros")
    report = data.get("report", False)
    if not isinstance(report, bool):
        raise _err(source, line("report"), "report", f"must be true or false, got {report!r}")
    timeout_s = data.get("timeout_s", 0)
    if isinstance(timeout_s, bool) or not isinstance(timeout_s, int | float) or not 0 <= timeout_s <= 7 * 86400:
        raise _err(source, line("timeout_s"), "timeout_s",
                   f"must be a number of wall seconds 0..604800 per run (0: no limit), got {timeout_s!r}")
    base = data["base"]
    if not isinstance(base, str) or not base:
        raise _err(source, line("base"), "base", "must be a path to a campaign file")
    root = Path(base_dir) if base_dir is not None else Path.cwd()
    base_path = (root / base).resolve()
    if not base_path.is_file():
        raise _err(source, line("base"), "base", f"cannot read {base_path}: no such campaign file")
    base_doc = _base_document(base_path, source, line("base"))
    base_text = yaml.safe_dump(base_doc, sort_keys=False, default_flow_style=False, allow_unicode=True)
    seed_path = data.get("seed_path", "seed")
    try:
        if not isinstance(seed_path, str):
            raise CampaignError("must be a dotted path")
        location(base_doc, seed_path)
    except HilError as exc:
        raise _err(source, line("seed_path"), "seed_path", f"{exc} (in the base campaign)") from None
    params_raw = data.get("parameters", {})
    if params_raw is None:
        params_raw = {}
    if not isinstance(params_raw, Mapping):
        raise _err(source, line("parameters"), "parameters", "must be a mapping of dotted path -> values")
    params = tuple(_parse_param(k, v, strategy, source, lines, base_doc) for k, v in params_raw.items())
    boundary = None
    if strategy == "boundary":
        boundary = _parse_boundary(data.get("boundary"), source, lines, base_doc)
        for p in params:
            if len(p.grid_values()) != 1:
                raise _err(source, p.line, f"parameters.{p.key}", "a boundary search varies only boundary.parameter "
                                                                  "and boundary.onset; other parameters take one value")
            if set(p.paths) & set(boundary.paths):
                raise _err(source, p.line, f"parameters.{p.key}", "is searched by boundary: remove it here")
        params = params + (boundary.initial_param(),)
    elif "boundary" in data:
        raise _err(source, line("boundary"), "boundary", "only used with strategy: boundary")
    seen: dict[tuple[Any, ...], tuple[str, Param]] = {}
    seed_loc = location(base_doc, seed_path)
    for p in params:
        for path in p.paths:
            loc = location(base_doc, path)
            if loc in seen:
                other, prev = seen[loc]
                raise _err(source, p.line, f"parameters.{p.key}",
                           f"path {path} addresses the same value as {other} (line {prev.line})")
            seen[loc] = (path, p)
    if seed_loc in seen:
        seed_policy = "explicit"
        seed_path = seen[seed_loc][0]
    count = replicates * (samples if strategy == "random" else math.prod(len(p.grid_values()) for p in params))
    if count > MAX_RUNS:
        raise _err(source, line("parameters"), "parameters", f"expands to {count} runs; at most {MAX_RUNS}")
    return SweepSpec(name=name, source=source, base_path=base_path, base_text=base_text, seed=seed,
                     strategy=strategy, parameters=params, samples=samples if strategy == "random" else 0,
                     replicates=replicates, seed_path=seed_path, seed_policy=seed_policy, mode=mode,
                     description=description, text=text, report=report, timeout_s=float(timeout_s),
                     boundary=boundary)


def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Load a sweep file; ``base`` is relative to the sweep file's directory."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise CampaignError(f"{p}: cannot read sweep file: {exc.strerror}", field="sweep") from None
    return load_sweep_text(text, source=str(p), base_dir=p.resolve().parent)
