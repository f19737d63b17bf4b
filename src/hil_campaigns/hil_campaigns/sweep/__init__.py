"""Campaign sweeps: one base campaign expanded over a grid or a seeded random sample of parameters.

Design:

- A sweep file (YAML, see ``docs/sweeps.md``) names a base campaign and parameters addressed by
  dotted paths into the campaign *document* (``faults.0.magnitude``, ``faults[id=f1].onset_s``,
  ``wind.speed_mps``); several paths joined by commas vary together (``faults.0.target,faults.0.quantity``).
  Errors name the sweep file, the line and the field.
- Expansion is pure and deterministic (:func:`expand`): grid = cartesian product in file order;
  random = ``samples`` points, point ``i`` drawn from its own generator keyed by
  ``SeedSequence(sweep_seed, spawn_key=(SAMPLE_KEY, i))`` so adding samples keeps the earlier ones.
  Each point is repeated ``replicates`` times.
- Run ids are content addressed: ``r`` + 10 hex digits of SHA-256 over the canonical JSON of the
  run's parameters and replicate index. Editing a grid therefore keeps the ids (and seeds, and the
  finished outputs) of the points that did not change.
- Each run's seed is derived and written into the campaign document (``seed_path``, default
  ``seed``): ``SeedSequence(sweep_seed, spawn_key=<4 words of SHA-256(run id)>)`` (policy
  ``per_run``) or of the replicate index only (policy ``common``: common random numbers across the
  parameter points). The expanded campaign is stored as ``runs/<id>/campaign.yaml``; replaying that
  file alone with ``hil run`` gives the identical bag.
- Execution (:func:`run_sweep`) hands picklable :class:`RunTask` s to an executor
  (``hil_campaigns.sweep.executors``); a worker calls the run function (default
  ``hil_campaigns.runner.run_campaign``) and returns a :class:`RunOutcome`; any exception becomes a
  failed outcome, so one bad run never stops the sweep. Only the calling process writes manifests
  (``runs/<id>/run.json``) and the index (``index.parquet`` + ``index.csv``).
- Resume: a run is skipped when its manifest says ``ok``, its expanded campaign is unchanged and
  its bag verifies (files present, message count in ``metadata.yaml`` and the stored SHA-256 of the
  bag files, or their sizes with ``verify='quick'``).
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import importlib
import importlib.util
import json
import math
import os
import re
import shutil
import signal
import socket
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hil_campaigns.campaign import YamlLoader
from hil_campaigns.errors import CampaignError
from hil_common.errors import HilError

__all__ = [
    "DEFAULT_RUN_FN",
    "INDEX_COLUMNS",
    "STRATEGIES",
    "SEED_POLICIES",
    "VERIFY_MODES",
    "Param",
    "RunOutcome",
    "RunPlan",
    "RunTask",
    "RunTimeout",
    "SweepProgress",
    "SweepResult",
    "SweepSpec",
    "bag_digest",
    "derive_seed",
    "execute_run",
    "expand",
    "get_path",
    "load_sweep",
    "load_sweep_text",
    "parse_path",
    "read_index",
    "run_sweep",
    "set_path",
    "validate_plan",
    "verify_run",
]

_RUNNER = "hil_campaigns.runner:run_campaign"
DEFAULT_RUN_FN = _RUNNER
STRATEGIES: tuple[str, ...] = ("grid", "random")
SEED_POLICIES: tuple[str, ...] = ("per_run", "common")
VERIFY_MODES: tuple[str, ...] = ("checksum", "quick")
GRID_KINDS: tuple[str, ...] = ("values", "linspace", "logspace", "integers")
RANDOM_KINDS: tuple[str, ...] = ("values", "choice", "uniform", "loguniform", "normal", "integers",
                                 "linspace", "logspace")
SAMPLE_KEY = 0x5357  # spawn-key word of the parameter-sampling streams ("SW")
MANIFEST = "run.json"
CAMPAIGN_FILE = "campaign.yaml"
MAX_RUNS = 1_000_000

# Fixed leading columns of the index table; then p.<path> parameters, labels, m.<metric> metrics.
INDEX_COLUMNS: tuple[str, ...] = (
    "index", "run_id", "replicate", "seed", "status", "error", "wall_s", "cpu_s", "sim_s", "bag_path",
    "message_count", "bag_sha256", "campaign_path", "labels", "n_faults", "worker", "resumed",
)

_TOP_KEYS = ("name", "description", "base", "seed", "strategy", "samples", "replicates", "timeout_s",
             "seed_path", "seed_policy", "mode", "report", "parameters")
REPORT_FIELDS = ("labelled_samples", "peak_deviation", "detected", "detection_delay_s", "false_alarms")


# --------------------------------------------------------------------------------------------
# YAML with line numbers
# --------------------------------------------------------------------------------------------

def _construct(node: yaml.Node, where: tuple[Any, ...], lines: dict[tuple[Any, ...], int]) -> Any:
    """Build plain Python data from a composed node, recording each node's 1-based line."""
    lines[where] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            key = yaml.safe_load(yaml.serialize(key_node)) if not isinstance(key_node, yaml.ScalarNode) \
                else _scalar(key_node)
            out[key] = _construct(value_node, (*where, key), lines)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_construct(item, (*where, i), lines) for i, item in enumerate(node.value)]
    return _scalar(node)


_Loader = YamlLoader


def _scalar(node: yaml.Node) -> Any:
    loader = _Loader("")
    try:
        return loader.construct_object(node, deep=True)
    finally:
        loader.dispose()


def _compose(text: str, source: str) -> tuple[Any, dict[tuple[Any, ...], int]]:
    try:
        node = yaml.compose(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{source}:{mark.line + 1}" if mark is not None else source
        raise CampaignError(f"{where}: not valid YAML: {getattr(exc, 'problem', exc)}") from None
    lines: dict[tuple[Any, ...], int] = {}
    if node is None:
        return None, lines
    return _construct(node, (), lines), lines


# --------------------------------------------------------------------------------------------
# Dotted paths into a campaign document
# --------------------------------------------------------------------------------------------

_TOKEN = re.compile(r"\[(?P<sel_key>[^=\]\[]+)=(?P<sel_val>[^\]\[]*)\]|\[(?P<idx>-?\d+)\]|(?P<key>[^.\[\]]+)|(?P<dot>\.)")


def parse_path(path: str) -> tuple[tuple[str, ...], ...]:
    """Tokens of a dotted path: ``('key', name)``, ``('index', i)`` or ``('select', key, value)``.

    ``faults.0.magnitude``, ``faults[0].magnitude`` and ``faults[id=f1].magnitude`` are accepted;
    a bare integer segment indexes a list (or is a key of a mapping).
    """
    if not isinstance(path, str) or not path.strip():
        raise CampaignError(f"parameter path {path!r}: must be a non-empty dotted path like faults.0.magnitude",
                         field="parameters")
    tokens: list[tuple[str, ...]] = []
    pos = 0
    expect_segment = True
    while pos < len(path):
        m = _TOKEN.match(path, pos)
        if m is None or (m.group("dot") and expect_segment):
            raise CampaignError(f"parameter path {path!r}: bad syntax at character {pos + 1}; "
                             "use name.name, name.0 or name[key=value]", field="parameters")
        pos = m.end()
        if m.group("dot"):
            expect_segment = True
            continue
        if m.group("key") is not None:
            if not expect_segment:
                raise CampaignError(f"parameter path {path!r}: missing '.' before {m.group('key')!r}",
                                 field="parameters")
            tokens.append(("key", m.group("key").strip()))
        elif m.group("idx") is not None:
            tokens.append(("index", m.group("idx")))
        else:
            tokens.append(("select", m.group("sel_key").strip(), m.group("sel_val").strip()))
        expect_segment = False
    if expect_segment:
        raise CampaignError(f"parameter path {path!r}: ends with '.'", field="parameters")
    return tuple(tokens)


def _describe(container: Any) -> str:
    if isinstance(container, Mapping):
        keys = ", ".join(str(k) for k in container) or "none"
        return f"a mapping with keys: {keys}"
    if isinstance(container, list):
        return f"a list of {len(container)} items (0..{len(container) - 1})" if container else "an empty list"
    return f"a {type(container).__name__} ({container!r})"


def _step(container: Any, token: tuple[str, ...], path: str, *, create: bool) -> tuple[Any, Any]:
    """Resolve one token below ``container``; returns (container, key) of the addressed slot."""
    kind = token[0]
    if kind == "select":
        _, sel_key, sel_val = token
        if not isinstance(container, list):
            raise CampaignError(f"parameter path {path!r}: [{sel_key}={sel_val}] needs a list, found "
                             f"{_describe(container)}", field="parameters")
        hits = [i for i, item in enumerate(container)
                if isinstance(item, Mapping) and str(item.get(sel_key)) == sel_val]
        if len(hits) != 1:
            found = [str(item.get(sel_key)) for item in container if isinstance(item, Mapping)]
            raise CampaignError(f"parameter path {path!r}: [{sel_key}={sel_val}] matches {len(hits)} items; "
                             f"allowed values of {sel_key}: {', '.join(found) or 'none'}", field="parameters")
        return container, hits[0]
    name = token[1]
    if isinstance(container, list):
        try:
            i = int(name)
        except ValueError:
            raise CampaignError(f"parameter path {path!r}: {name!r} indexes {_describe(container)}; "
                             "use an integer index or [key=value]", field="parameters") from None
        if not -len(container) <= i < len(container):
            raise CampaignError(f"parameter path {path!r}: index {i} out of range for {_describe(container)}",
                             field="parameters")
        return container, i % len(container)
    if isinstance(container, Mapping):
        if name in container:
            return container, name
        if kind == "key" and re.fullmatch(r"-?\d+", name) and int(name) in container:
            return container, int(name)
        if create:
            return container, name
        raise CampaignError(f"parameter path {path!r}: no key {name!r} in {_describe(container)}",
                         field="parameters")
    raise CampaignError(f"parameter path {path!r}: cannot go into {name!r} of {_describe(container)}",
                     field="parameters")


def get_path(doc: Any, path: str) -> Any:
    """The value at ``path`` in ``doc`` (raises :class:`CampaignError` naming what exists there)."""
    node = doc
    for token in parse_path(path):
        container, key = _step(node, token, path, create=False)
        node = container[key]
    return node


def set_path(doc: Any, path: str, value: Any) -> None:
    """Set ``path`` in ``doc`` in place; the last key of a mapping may be new, list items must exist."""
    tokens = parse_path(path)
    node = doc
    for token in tokens[:-1]:
        container, key = _step(node, token, path, create=False)
        node = container[key]
    container, key = _step(node, tokens[-1], path, create=True)
    container[key] = value


# --------------------------------------------------------------------------------------------
# Sweep specification
# --------------------------------------------------------------------------------------------

def _plain(value: Any) -> Any:
    """numpy scalars and tuples to plain YAML/JSON-safe Python values."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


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
        v = _plain(v)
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

    def base_doc(self) -> Any:
        """A fresh copy of the base campaign document."""
        return yaml.load(self.base_text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass


def _err(source: str, line: int | None, fld: str, message: str) -> CampaignError:
    where = f"{source}:{line}" if line else source
    return CampaignError(f"{where}: {fld}: {message}", field=fld)


def _number(value: Any, source: str, line: int | None, fld: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(float(value)):
        raise _err(source, line, fld, f"must be a finite number, got {value!r}")
    return float(value)


def _location(doc: Any, path: str) -> tuple[Any, ...]:
    """The concrete keys/indices ``path`` resolves to in ``doc`` (the last key of a mapping may be new)."""
    tokens = parse_path(path)
    node = doc
    where: list[Any] = []
    for i, tok in enumerate(tokens):
        container, k = _step(node, tok, path, create=i == len(tokens) - 1)
        where.append(k)
        if i < len(tokens) - 1:
            node = container[k]
    return tuple(where)


def _parse_param(key: Any, value: Any, strategy: str, source: str, lines: dict[tuple[Any, ...], int],
                 base_doc: Any) -> Param:
    line = lines.get(("parameters", key))
    fld = f"parameters.{key}"
    if not isinstance(key, str) or not key.strip():
        raise _err(source, line, "parameters", f"keys are dotted paths, got {key!r}")
    paths = tuple(p.strip() for p in key.split(","))
    for p in paths:
        try:
            _location(base_doc, p)
        except HilError as exc:
            raise _err(source, line, fld, f"{exc} (in the base campaign)") from None
    if len(set(paths)) != len(paths):
        raise _err(source, line, fld, "a path is repeated in a linked parameter")
    allowed = GRID_KINDS if strategy == "grid" else RANDOM_KINDS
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


def _thaw(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _thaw(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_thaw(v) for v in value]
    return value


def _base_document(path: Path, source: str, line: int | None) -> dict[str, Any]:
    """The base campaign as one self-contained document: validated by the campaign loader, with its
    own ``base:`` inheritance already merged (so the expanded file replays from any directory)."""
    from hil_campaigns.campaign import load_campaign

    try:
        campaign = load_campaign(path)
    except HilError as exc:
        raise _err(source, line, "base", f"the base campaign is invalid: {exc}") from None
    return _thaw(campaign.data)


def validate_plan(plan: RunPlan) -> str:
    """'' when the expanded campaign passes the campaign loader, else its error message."""
    from hil_campaigns.campaign import parse_campaign

    try:
        parse_campaign(plan.campaign_text, source=f"runs/{plan.run_id}/{CAMPAIGN_FILE}")
    except HilError as exc:
        return str(exc)
    return ""


def load_sweep_text(text: str, source: str = "<sweep>", base_dir: str | os.PathLike[str] | None = None) -> SweepSpec:
    """Parse and validate sweep YAML; ``base`` is resolved against ``base_dir`` (default: cwd)."""
    data, lines = _compose(text, source)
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
        _location(base_doc, seed_path)
    except HilError as exc:
        raise _err(source, line("seed_path"), "seed_path", f"{exc} (in the base campaign)") from None
    params_raw = data.get("parameters", {})
    if params_raw is None:
        params_raw = {}
    if not isinstance(params_raw, Mapping):
        raise _err(source, line("parameters"), "parameters", "must be a mapping of dotted path -> values")
    params = tuple(_parse_param(k, v, strategy, source, lines, base_doc) for k, v in params_raw.items())
    seen: dict[tuple[Any, ...], tuple[str, Param]] = {}
    seed_loc = _location(base_doc, seed_path)
    for p in params:
        for path in p.paths:
            loc = _location(base_doc, path)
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
                     description=description, text=text, report=report, timeout_s=float(timeout_s))


def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Load a sweep file; ``base`` is relative to the sweep file's directory."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise CampaignError(f"{p}: cannot read sweep file: {exc.strerror}", field="sweep") from None
    return load_sweep_text(text, source=str(p), base_dir=p.resolve().parent)


# --------------------------------------------------------------------------------------------
# Expansion
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RunPlan:
    """One expanded run: its id, seed, parameters and the expanded campaign YAML."""

    index: int
    run_id: str
    replicate: int
    seed: int
    params: Mapping[str, Any]
    campaign_text: str
    labels: str
    n_faults: int

    @property
    def spec_sha256(self) -> str:
        return hashlib.sha256(self.campaign_text.encode("utf-8")).hexdigest()


def _canonical(obj: Any) -> str:
    return json.dumps(_plain(obj), sort_keys=True, separators=(",", ":"), ensure_ascii=True, default=str)


def derive_seed(sweep_seed: int, key: str) -> int:
    """A 63-bit run seed: ``SeedSequence(sweep_seed, spawn_key=<4 words of SHA-256(key)>)``."""
    digest = hashlib.sha256(key.encode("utf-8")).digest()
    words = tuple(int.from_bytes(digest[i:i + 4], "little") for i in range(0, 16, 4))
    state = np.random.SeedSequence(int(sweep_seed), spawn_key=words).generate_state(1, dtype=np.uint64)
    return int(state[0]) >> 1


def _fault_labels(doc: Any) -> tuple[str, int]:
    """``target/quantity[axes]/layer/mode@onset+duration`` per fault of the document, ``;``-joined."""
    faults = doc.get("faults") if isinstance(doc, Mapping) else None
    if not isinstance(faults, list):
        return "", 0
    out = []
    for f in faults:
        if not isinstance(f, Mapping):
            continue
        target = f.get("target", f.get("sensor", "?"))
        quantity = str(f.get("quantity") or "-")
        if f.get("axes") not in (None, "", "xyz"):
            quantity += f"[{f['axes']}]"
        parts = [str(target), quantity, str(f.get("layer") or "measurement"), str(f.get("mode", "?"))]
        onset = f.get("onset_s", f.get("at", 0))
        duration = f.get("duration_s", f.get("for", 0))
        out.append(f"{'/'.join(parts)}@{onset}+{duration}")
    return ";".join(out), len(out)


def _points(spec: SweepSpec) -> list[dict[str, Any]]:
    if spec.strategy == "grid":
        axes = [p.grid_values() for p in spec.parameters]
        combos: list[list[tuple[Any, ...]]] = [[]]
        for axis in axes:
            combos = [c + [v] for c in combos for v in axis]
        points = []
        for combo in combos:
            pt: dict[str, Any] = {}
            for param, value in zip(spec.parameters, combo, strict=True):
                pt.update(zip(param.paths, value, strict=True))
            points.append(pt)
        return points
    points = []
    for i in range(spec.samples):
        rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(SAMPLE_KEY, i)))
        pt = {}
        for param in spec.parameters:
            pt.update(zip(param.paths, param.draw(rng), strict=True))
        points.append(pt)
    return points


def expand(spec: SweepSpec) -> list[RunPlan]:
    """Every run of the sweep, in order (points x replicates); pure and deterministic."""
    plans: list[RunPlan] = []
    seen: dict[str, int] = {}
    base = spec.base_doc()
    index = 0
    for point in _points(spec):
        for rep in range(spec.replicates):
            ident = {"params": point, "replicate": rep}
            if spec.strategy == "random":
                ident["sample"] = index // spec.replicates
            run_id = "r" + hashlib.sha256(_canonical(ident).encode()).hexdigest()[:10]
            if run_id in seen:
                raise CampaignError(f"{spec.source}: parameters: runs {seen[run_id]} and {index} have the same "
                                 f"parameters {_canonical(point)}; remove the duplicate value", field="parameters")
            seen[run_id] = index
            doc = copy.deepcopy(base)
            for path, value in point.items():
                set_path(doc, path, _plain(value))
            if spec.seed_policy == "explicit":
                seed = get_path(doc, spec.seed_path)
                if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                    raise CampaignError(f"{spec.source}: parameters.{spec.seed_path}: seeds must be integers >= 0, "
                                     f"got {seed!r}", field="parameters")
            else:
                key = run_id if spec.seed_policy == "per_run" else f"replicate:{rep}"
                seed = derive_seed(spec.seed, key)
                set_path(doc, spec.seed_path, seed)
            header = (f"# expanded by `hil sweep` from {spec.base_path.name}: sweep {spec.name}, run {run_id}, "
                      f"seed {seed}\n# params: {_canonical(point)}\n")
            text = header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=False, allow_unicode=True)
            labels, n_faults = _fault_labels(doc)
            plans.append(RunPlan(index=index, run_id=run_id, replicate=rep, seed=seed, params=dict(point),
                                 campaign_text=text, labels=labels, n_faults=n_faults))
            index += 1
    return plans


# --------------------------------------------------------------------------------------------
# One run (worker side)
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RunTask:
    """What a worker needs for one run (picklable; ``run_fn`` is a ``module:function`` or
    ``/path/file.py:function`` reference, or a picklable callable)."""

    run_id: str
    index: int
    campaign_text: str
    run_dir: str
    mode: str = "offline"
    run_fn: str | Callable[..., Any] = DEFAULT_RUN_FN
    transfer: str = "shared"  # shared: write in run_dir; gather: write in a worker temp dir, return files
    report: bool = False      # add the report's per-fault figures (hil_campaigns.report.fault_rows) as metrics
    checksum: bool = True     # SHA-256 of the bag (False with verify='quick': sizes and count only)
    timeout_s: float = 0.0    # the run fails with RunTimeout after this many wall seconds (0: no limit)


@dataclass
class RunOutcome:
    """What a worker returns for one run. ``bag_relpath`` is relative to the run directory."""

    run_id: str
    status: str
    error: str = ""
    traceback: str = ""
    wall_s: float = 0.0
    cpu_s: float = 0.0
    sim_s: float = float("nan")
    bag_relpath: str = ""
    message_count: int = -1
    bag_sha256: str = ""
    bag_sizes: dict[str, int] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)
    worker: str = ""
    files: dict[str, bytes] | None = None


_FN_CACHE: dict[str, Callable[..., Any]] = {}


def resolve_run_fn(ref: str | Callable[..., Any]) -> Callable[..., Any]:
    """``module:function`` or ``/path/to/file.py:function`` (loaded once per process) or a callable."""
    if callable(ref):
        return ref
    if ref in _FN_CACHE:
        return _FN_CACHE[ref]
    mod_name, sep, fn_name = ref.rpartition(":")
    if not sep or not mod_name or not fn_name:
        raise CampaignError(f"run function {ref!r}: use module:function or /path/file.py:function", field="run_fn")
    if mod_name.endswith(".py"):
        unique = "_hil_sweep_runfn_" + hashlib.sha256(mod_name.encode()).hexdigest()[:12]
        module = sys.modules.get(unique)
        if module is None:
            spec = importlib.util.spec_from_file_location(unique, mod_name)
            if spec is None or spec.loader is None:
                raise CampaignError(f"run function {ref!r}: cannot load {mod_name}", field="run_fn")
            module = importlib.util.module_from_spec(spec)
            sys.modules[unique] = module
            spec.loader.exec_module(module)
    else:
        module = importlib.import_module(mod_name)
    fn = getattr(module, fn_name, None)
    if not callable(fn):
        raise CampaignError(f"run function {ref!r}: {mod_name} has no function {fn_name}", field="run_fn")
    _FN_CACHE[ref] = fn
    return fn


def _result_bag(result: Any, out_dir: Path) -> Path:
    for attr in ("bag_path", "bag", "path"):
        value = result.get(attr) if isinstance(result, Mapping) else getattr(result, attr, None)
        if isinstance(value, str | os.PathLike) and str(value):
            p = Path(value)
            return p if p.is_absolute() else (out_dir / p if (out_dir / p).exists() else p.resolve())
    last = out_dir / "LAST_BAG"
    if last.is_file():
        return Path(last.read_text(encoding="utf-8").strip())
    bags = sorted(m.parent for m in out_dir.rglob("metadata.yaml"))
    if len(bags) == 1:
        return bags[0]
    raise CampaignError(f"run function result names no bag and {out_dir} holds {len(bags)} bags", field="bag_path")


def _result_metrics(result: Any) -> dict[str, float]:
    """Numeric fields of the run result (dataclass, mapping or object), nested mappings flattened."""
    if is_dataclass(result) and not isinstance(result, type):
        items: Iterable[tuple[str, Any]] = ((f.name, getattr(result, f.name)) for f in fields(result))
    elif isinstance(result, Mapping):
        items = result.items()
    else:
        items = ((k, v) for k, v in vars(result).items() if not k.startswith("_")) if hasattr(result, "__dict__") else ()
    out: dict[str, float] = {}

    def put(prefix: str, value: Any) -> None:
        if isinstance(value, bool):
            out[prefix] = float(value)
        elif isinstance(value, int | float | np.integer | np.floating):
            out[prefix] = float(value)
        elif isinstance(value, Mapping) and len(out) < 500:
            for k, v in value.items():
                put(f"{prefix}.{k}", v)

    for k, v in items:
        put(str(k), v)
    return out


def bag_digest(bag: str | os.PathLike[str], *, checksum: bool = True) -> tuple[str, dict[str, int], int]:
    """(SHA-256 over the bag's files, sizes per file, message count from metadata.yaml or -1).

    ``bag`` is a rosbag2 directory (or a single file). The digest covers relative names and bytes;
    with ``checksum=False`` it is '' and the files are only stat'ed (``verify='quick'`` sweeps).
    """
    bag = Path(bag)
    files = sorted(p for p in bag.rglob("*") if p.is_file()) if bag.is_dir() else [bag]
    if not files:
        raise CampaignError(f"bag {bag}: no files", field="bag_path")
    h = hashlib.sha256()
    sizes: dict[str, int] = {}
    for p in files:
        rel = p.relative_to(bag).as_posix() if bag.is_dir() else p.name
        if not checksum:
            sizes[rel] = p.stat().st_size
            continue
        h.update(rel.encode() + b"\0")
        n = 0
        with p.open("rb") as fh:
            while chunk := fh.read(1 << 20):
                h.update(chunk)
                n += len(chunk)
        sizes[rel] = n
    return (h.hexdigest() if checksum else ""), sizes, _message_count(bag)


def _message_count(bag: Path) -> int:
    meta = bag / "metadata.yaml" if bag.is_dir() else bag.with_name("metadata.yaml")
    try:
        info = yaml.load(meta.read_text(encoding="utf-8"), Loader=YamlLoader)  # noqa: S506 (a SafeLoader)
        return int(info["rosbag2_bagfile_information"]["message_count"])
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError):
        return -1


def _report_metrics(bag: Path) -> dict[str, float]:
    """``fault.<fault_id>.<field>`` per fault from the report's summary table (peak deviation of
    faulted vs clean, detection by the residual check and its delay, false alarms, labelled samples)."""
    from hil_campaigns.report import fault_rows, load_run

    out: dict[str, float] = {}
    for row in fault_rows(load_run(bag)):
        for name in REPORT_FIELDS:
            out[f"fault.{row.fault_id}.{name}"] = float(getattr(row, name))
    return out


class RunTimeout(Exception):  # noqa: N818 - the name a user reads in the index's error column
    """A run went past its sweep's ``timeout_s``."""


@contextlib.contextmanager
def _deadline(timeout_s: float) -> Iterator[None]:
    """Raise :class:`RunTimeout` in this thread once ``timeout_s`` wall seconds have passed.

    In a process's main thread (the pool's workers, the serial executor) a ``SIGALRM`` timer; in any
    other thread (a Dask worker's task thread) a watchdog thread sets the exception asynchronously
    (``PyThreadState_SetAsyncExc``). Either way it arrives at the next Python bytecode: a compiled
    kernel finishes its call first, a sleep or blocking read is interrupted by the signal. A pending
    exception is cleared on the way out, so nothing fires after the block.
    """
    if not timeout_s:
        yield
        return
    message = f"the run took longer than the sweep's timeout_s = {timeout_s:g} s (wall clock)"
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer"):
        def on_alarm(signum: int, frame: Any) -> None:
            raise RunTimeout(message)

        previous = signal.signal(signal.SIGALRM, on_alarm)
        signal.setitimer(signal.ITIMER_REAL, timeout_s)
        try:
            yield
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, previous)
        return
    import ctypes

    tid = ctypes.c_ulong(threading.get_ident())
    lock, state = threading.Lock(), {"done": False}

    def fire() -> None:
        with lock:
            if not state["done"]:
                ctypes.pythonapi.PyThreadState_SetAsyncExc(tid, ctypes.py_object(RunTimeout))

    timer = threading.Timer(timeout_s, fire)
    timer.daemon = True
    timer.start()
    try:
        try:
            yield
        except RunTimeout:
            raise RunTimeout(message) from None
    finally:
        with lock:
            state["done"] = True
        timer.cancel()
        ctypes.pythonapi.PyThreadState_SetAsyncExc(tid, None)  # drop one that has not arrived yet


def execute_run(task: RunTask) -> RunOutcome:
    """Run one expanded campaign; never raises for a failure of the run itself."""
    t0, c0 = time.perf_counter(), time.process_time()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    gather = task.transfer == "gather"
    work = Path(tempfile.mkdtemp(prefix=f"hil-sweep-{task.run_id}-")) if gather else Path(task.run_dir)
    outcome = RunOutcome(run_id=task.run_id, status="failed", worker=worker)
    try:
        work.mkdir(parents=True, exist_ok=True)
        campaign = work / CAMPAIGN_FILE
        if not campaign.is_file() or campaign.read_text(encoding="utf-8") != task.campaign_text:
            campaign.write_text(task.campaign_text, encoding="utf-8")
        out_dir = work / "out"
        if out_dir.exists():
            shutil.rmtree(out_dir)
        out_dir.mkdir()
        fn = resolve_run_fn(task.run_fn)
        arg: Any = campaign
        if task.run_fn == _RUNNER:
            # The runner records the campaign's source path in the bag metadata; name it relative to
            # the run directory so a run's bag bytes do not depend on where the worker wrote it.
            from hil_campaigns.campaign import parse_campaign

            arg = parse_campaign(task.campaign_text, source=CAMPAIGN_FILE)
        with _deadline(task.timeout_s):
            result = fn(arg, out_dir, mode=task.mode)
        bag = _result_bag(result, out_dir)
        if not bag.exists():
            raise CampaignError(f"the run reported bag {bag}, which does not exist", field="bag_path")
        outcome.bag_sha256, outcome.bag_sizes, outcome.message_count = bag_digest(
            bag, checksum=task.checksum or gather)  # gather: the caller re-checks the transferred bytes
        outcome.metrics = _result_metrics(result)
        try:
            outcome.bag_relpath = bag.resolve().relative_to(work.resolve()).as_posix()
        except ValueError:
            raise CampaignError(f"the run wrote its bag outside its directory: {bag}", field="bag_path") from None
        for name in ("sim_s", "duration_s", "sim_duration_s"):
            if name in outcome.metrics:
                outcome.sim_s = outcome.metrics[name]
                break
        if outcome.message_count < 0 and "messages" in outcome.metrics:
            outcome.message_count = int(outcome.metrics["messages"])
        if task.report:
            try:
                outcome.metrics.update(_report_metrics(bag))
            except Exception as exc:  # the bag is good; say why its figures are missing
                outcome.error = f"report metrics: {type(exc).__name__}: {exc}"[:2000]
        if gather:
            outcome.files = {p.relative_to(work).as_posix(): p.read_bytes()
                             for p in sorted(out_dir.rglob("*")) if p.is_file()}
        outcome.status = "ok"
    except Exception as exc:  # a run's failure is data, not a crash of the sweep
        outcome.status = "failed"
        outcome.error = f"{type(exc).__name__}: {exc}".strip()[:2000]
        outcome.traceback = traceback.format_exc()[-8000:]
    finally:
        outcome.wall_s = time.perf_counter() - t0
        outcome.cpu_s = time.process_time() - c0
        if gather:
            shutil.rmtree(work, ignore_errors=True)
    return outcome


# --------------------------------------------------------------------------------------------
# Manifests, verification and the index
# --------------------------------------------------------------------------------------------

def _run_dir(out: Path, run_id: str) -> Path:
    return out / "runs" / run_id


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def verify_run(out: str | os.PathLike[str], plan: RunPlan, verify: str = "checksum") -> dict[str, Any] | None:
    """The stored manifest of ``plan`` when its outputs verify (else None)."""
    if verify not in VERIFY_MODES:
        raise CampaignError(f"verify: unknown {verify!r}; allowed: {', '.join(VERIFY_MODES)}", field="verify")
    out = Path(out)
    run_dir = _run_dir(out, plan.run_id)
    try:
        manifest = json.loads((run_dir / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if manifest.get("status") != "ok" or manifest.get("spec_sha256") != plan.spec_sha256:
        return None
    bag = out / manifest.get("bag_path", "\0")
    if not manifest.get("bag_path") or not bag.exists():
        return None
    if _message_count(bag) != manifest.get("message_count", -2):
        return None
    if verify == "quick":
        files = sorted(p for p in bag.rglob("*") if p.is_file()) if bag.is_dir() else [bag]
        sizes = {(p.relative_to(bag).as_posix() if bag.is_dir() else p.name): p.stat().st_size for p in files}
        return manifest if sizes == manifest.get("bag_sizes") else None
    if not manifest.get("bag_sha256"):
        return None  # recorded by a quick sweep: no checksum to verify against
    digest, _, _ = bag_digest(bag)
    return manifest if digest == manifest.get("bag_sha256") else None


def _manifest(plan: RunPlan, outcome: RunOutcome, out: Path) -> dict[str, Any]:
    run_dir = _run_dir(out, plan.run_id)
    bag_path = (run_dir / outcome.bag_relpath).relative_to(out).as_posix() if outcome.bag_relpath else ""
    d = asdict(outcome)
    d.pop("files", None)
    d.update(index=plan.index, replicate=plan.replicate, seed=plan.seed, params=_plain(dict(plan.params)),
             labels=plan.labels, n_faults=plan.n_faults, spec_sha256=plan.spec_sha256, bag_path=bag_path,
             campaign_path=(run_dir / CAMPAIGN_FILE).relative_to(out).as_posix())
    return d


def _column(values: list[Any]) -> list[Any]:
    """Make one index column type-consistent (ints+floats -> float, any other mix -> str)."""
    kinds = {type(v) for v in values if v is not None}
    if not kinds:
        return values
    if kinds <= {int, float} and float in kinds:
        return [None if v is None else float(v) for v in values]
    if len(kinds) == 1 and kinds <= {int, float, str, bool}:
        return values
    return [None if v is None else (v if isinstance(v, str) else _canonical(v)) for v in values]


def _index_rows(plans: Sequence[RunPlan], manifests: Mapping[str, Mapping[str, Any]],
                resumed: set[str]) -> dict[str, list[Any]]:
    paths: list[str] = []
    for plan in plans:
        for p in plan.params:
            if p not in paths:
                paths.append(p)
    metric_names: list[str] = []
    for m in manifests.values():
        for k in m.get("metrics", {}):
            if k not in metric_names:
                metric_names.append(k)
    cols: dict[str, list[Any]] = {c: [] for c in INDEX_COLUMNS}
    cols.update({f"p.{p}": [] for p in paths})
    cols.update({f"m.{k}": [] for k in metric_names})
    for plan in plans:
        m = manifests.get(plan.run_id, {})
        row = {
            "index": plan.index, "run_id": plan.run_id, "replicate": plan.replicate, "seed": plan.seed,
            "status": m.get("status", "pending"), "error": m.get("error", ""),
            "wall_s": m.get("wall_s"), "cpu_s": m.get("cpu_s"), "sim_s": m.get("sim_s"),
            "bag_path": m.get("bag_path", ""),
            "message_count": m.get("message_count"), "bag_sha256": m.get("bag_sha256", ""),
            "campaign_path": f"runs/{plan.run_id}/{CAMPAIGN_FILE}", "labels": plan.labels,
            "n_faults": plan.n_faults, "worker": m.get("worker", ""), "resumed": plan.run_id in resumed,
        }
        for c in INDEX_COLUMNS:
            cols[c].append(row[c])
        for p in paths:
            cols[f"p.{p}"].append(_plain(plan.params.get(p)))
        for k in metric_names:
            cols[f"m.{k}"].append(m.get("metrics", {}).get(k))
    for key in list(cols):
        cols[key] = _column(cols[key])
        if key in ("wall_s", "cpu_s", "sim_s") or key.startswith("m."):
            cols[key] = [None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)
                         for v in cols[key]]
    return cols


def write_index(out: str | os.PathLike[str], plans: Sequence[RunPlan],
                manifests: Mapping[str, Mapping[str, Any]], resumed: set[str] | None = None) -> tuple[Path, Path]:
    """Write ``index.parquet`` and ``index.csv`` (one row per planned run) atomically."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    out = Path(out)
    table = pa.table(_index_rows(plans, manifests, resumed or set()))
    pq_path, csv_path = out / "index.parquet", out / "index.csv"
    tmp = out / "index.parquet.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, pq_path)
    sink = pa.BufferOutputStream()
    pacsv.write_csv(table, sink)
    _write_atomic(csv_path, sink.getvalue().to_pybytes())
    return pq_path, csv_path


def read_index(out: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of ``index.parquet`` as dicts, in run order."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(out) / "index.parquet").to_pylist()


# --------------------------------------------------------------------------------------------
# The sweep
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SweepProgress:
    """Progress after each finished run (``eta_s`` is NaN until one run of this session finished)."""

    total: int
    ok: int
    failed: int
    skipped: int
    elapsed_s: float
    eta_s: float
    last: RunOutcome | None = None

    @property
    def done(self) -> int:
        return self.ok + self.failed + self.skipped

    def line(self) -> str:
        eta = "--:--:--" if math.isnan(self.eta_s) else time.strftime("%H:%M:%S", time.gmtime(self.eta_s))
        last = ""
        if self.last is not None:
            last = f" | {self.last.run_id} {self.last.status} {self.last.wall_s:.1f} s"
            if self.last.error:
                last += f" ({self.last.error.splitlines()[0][:80]})"
        return (f"[{self.done}/{self.total}] ok {self.ok} failed {self.failed} skipped {self.skipped} "
                f"| {self.elapsed_s:.0f} s elapsed | ETA {eta}{last}")


@dataclass(frozen=True)
class SweepResult:
    """Counts, the index paths and one manifest per run id."""

    out_dir: Path
    total: int
    ok: int
    failed: int
    skipped: int
    wall_s: float
    sim_s_total: float
    index_parquet: Path
    index_csv: Path
    manifests: Mapping[str, Mapping[str, Any]]

    @property
    def aggregate_speed(self) -> float:
        """Simulated seconds per wall second over the runs executed in this session."""
        return self.sim_s_total / self.wall_s if self.wall_s > 0 else float("nan")


def run_sweep(spec: SweepSpec, out_dir: str | os.PathLike[str], executor: Any = None, *,
              run_fn: str | Callable[..., Any] = DEFAULT_RUN_FN, resume: bool = True, verify: str = "checksum",
              only: Iterable[str] | None = None, progress: Callable[[SweepProgress], None] | None = None,
              index_every_s: float = 10.0) -> SweepResult:
    """Run every planned run not already finished; returns counts and writes the index.

    ``executor`` is an object of ``hil_campaigns.sweep.executors`` (default: a local process pool on all
    cores). Runs are recorded as they finish; an interrupted sweep keeps what finished (the index is
    rewritten at the end, also on error or Ctrl-C, and every ``index_every_s`` seconds).
    """
    from hil_campaigns.sweep.executors import LocalPoolExecutor

    if verify not in VERIFY_MODES:
        raise CampaignError(f"verify: unknown {verify!r}; allowed: {', '.join(VERIFY_MODES)}", field="verify")
    out = Path(out_dir).resolve()
    (out / "runs").mkdir(parents=True, exist_ok=True)
    plans = expand(spec)
    by_id = {p.run_id: p for p in plans}
    if only is not None:
        wanted = list(only)
        unknown = [r for r in wanted if r not in by_id]
        if unknown:
            raise CampaignError(f"only: unknown run ids {', '.join(unknown)}; the sweep has {len(plans)} runs "
                             f"(see index.csv or --dry-run)", field="only")
        selected = [by_id[r] for r in wanted]
    else:
        selected = plans
    _write_atomic(out / "sweep.yaml", spec.text.encode("utf-8"))
    _write_atomic(out / "base_campaign.yaml", spec.base_text.encode("utf-8"))
    manifests: dict[str, dict[str, Any]] = {}
    for plan in plans:
        try:
            m = json.loads((_run_dir(out, plan.run_id) / MANIFEST).read_text(encoding="utf-8"))
            if m.get("spec_sha256") == plan.spec_sha256:
                manifests[plan.run_id] = m
        except (OSError, ValueError):
            pass
    resumed: set[str] = set()
    todo: list[RunPlan] = []
    for plan in selected:
        if resume and verify_run(out, plan, verify) is not None:
            resumed.add(plan.run_id)
        else:
            manifests.pop(plan.run_id, None)
            todo.append(plan)
    transfer = getattr(executor, "transfer", "shared")
    tasks = []
    for plan in todo:
        run_dir = _run_dir(out, plan.run_id)
        if run_dir.exists():
            shutil.rmtree(run_dir)
        run_dir.mkdir(parents=True)
        (run_dir / CAMPAIGN_FILE).write_text(plan.campaign_text, encoding="utf-8")
        tasks.append(RunTask(run_id=plan.run_id, index=plan.index, campaign_text=plan.campaign_text,
                             run_dir=str(run_dir), mode=spec.mode, run_fn=run_fn, transfer=transfer,
                             report=spec.report, checksum=verify == "checksum", timeout_s=spec.timeout_s))
    counts = {"ok": 0, "failed": 0}
    sim_total = 0.0
    t0 = time.perf_counter()
    last_index = t0
    own_executor = executor is None
    if own_executor:
        executor = LocalPoolExecutor()

    def on_outcome(outcome: RunOutcome) -> None:
        nonlocal sim_total, last_index
        plan = by_id[outcome.run_id]
        run_dir = _run_dir(out, plan.run_id)
        if outcome.files is not None:
            for rel, data in outcome.files.items():
                dest = run_dir / rel
                dest.parent.mkdir(parents=True, exist_ok=True)
                dest.write_bytes(data)
            outcome.files = None
            if outcome.status == "ok":
                digest, _, _ = bag_digest(run_dir / outcome.bag_relpath)
                if digest != outcome.bag_sha256:
                    outcome.status = "failed"
                    outcome.error = "bag transferred from the worker does not match its checksum"
        m = _manifest(plan, outcome, out)
        _write_atomic(run_dir / MANIFEST, json.dumps(m, indent=1, sort_keys=True).encode())
        manifests[plan.run_id] = m
        counts[outcome.status] = counts.get(outcome.status, 0) + 1
        if outcome.status == "ok" and math.isfinite(outcome.sim_s):
            sim_total += outcome.sim_s
        now = time.perf_counter()
        finished = counts["ok"] + counts["failed"]
        remaining = len(tasks) - finished
        eta = (now - t0) / finished * remaining if finished else float("nan")
        if progress is not None:
            progress(SweepProgress(total=len(selected), ok=counts["ok"], failed=counts["failed"],
                                   skipped=len(resumed), elapsed_s=now - t0, eta_s=eta, last=outcome))
        if now - last_index >= index_every_s:
            write_index(out, plans, manifests, resumed)
            last_index = now

    if progress is not None:
        progress(SweepProgress(total=len(selected), ok=0, failed=0, skipped=len(resumed), elapsed_s=0.0,
                               eta_s=float("nan")))
    try:
        if tasks:
            executor.run(tasks, on_outcome)
    finally:
        if own_executor:
            executor.close()
        wall = time.perf_counter() - t0
        pq_path, csv_path = write_index(out, plans, manifests, resumed)
        summary = {"name": spec.name, "seed": spec.seed, "strategy": spec.strategy, "runs": len(plans),
                   "selected": len(selected), "ok": counts["ok"], "failed": counts["failed"],
                   "skipped": len(resumed), "wall_s": wall, "sim_s_total": sim_total,
                   "executor": getattr(executor, "describe", lambda: type(executor).__name__)()}
        _write_atomic(out / "sweep.json", json.dumps(summary, indent=1).encode())
    return SweepResult(out_dir=out, total=len(selected), ok=counts["ok"], failed=counts["failed"],
                       skipped=len(resumed), wall_s=wall, sim_s_total=sim_total, index_parquet=pq_path,
                       index_csv=csv_path, manifests=manifests)
