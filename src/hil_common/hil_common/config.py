"""The one typed YAML reader of hil-fault-lab: documents with marks, field readers, ``base:`` files.

Every configuration the project reads (campaigns, fault lists, sweeps, vehicles, chips, the GNSS
constellation, bag metadata) goes through ``YamlLoader``: PyYAML's safe loader (libyaml's parser
when present) with YAML 1.2 scalars, so only true/false are booleans (``mode: off`` stays the
string 'off') and ``1e-5`` is a float.

``Doc(text, source)`` *composes* the YAML (not just loads it), so every value keeps the line it
came from; ``Ctx.fail(path, msg)`` then builds the caller's error naming ``file:line``, the field
path (``faults[2].magnitude``) and the message. ``Fields`` reads typed values out of a mapping
with the same errors. Budgets keep hostile input bounded: a text over ``MAX_TEXT_BYTES`` is refused
before parsing, and building stops once ``MAX_NODES`` values were produced (an alias bomb expands
its aliases: 345 bytes can mean 10^9 values), with an error naming the budget.

``load_with_base`` adds ``base: other.yaml`` inheritance (key by key, the base's ``name`` and
``description`` dropped), resolving relative names against the including file, and only inside
the ``roots`` given (a path outside them is refused without saying whether it exists).
``resolve_config_file`` is the one rule that turns a file name into a file (base files, campaign
names, fault_injector's LoadCampaign paths).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml

from hil_common.errors import HilError

__all__ = [
    "MAX_NODES",
    "MAX_TEXT_BYTES",
    "YAML_SUFFIXES",
    "Ctx",
    "Doc",
    "FieldPath",
    "Fields",
    "YamlLoader",
    "allowed",
    "config_dir",
    "fmt_path",
    "inside_roots",
    "load_with_base",
    "resolve_config_file",
]

FieldPath = tuple[str | int, ...]
MAX_TEXT_BYTES = 4 * 1024 * 1024  # the largest config text read (the shipped files are < 20 kB)
YAML_SUFFIXES = (".yaml", ".yml")  # the name endings a config file (and every base:) may have
MAX_NODES = 200_000  # values built from one document (aliases count each time they are expanded)
MAX_BASE_DEPTH = 8
_T = TypeVar("_T")


class YamlLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # type: ignore[misc]
    """SafeLoader (libyaml's parser when PyYAML has it: ~10x faster, the same nodes and marks) with
    YAML 1.2 scalars: only true/false are booleans and ``1e-5`` is a float."""


YamlLoader.yaml_implicit_resolvers = {
    ch: [(tag, rx) for tag, rx in resolvers if tag not in ("tag:yaml.org,2002:bool", "tag:yaml.org,2002:float")]
    for ch, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))
# floats as YAML 1.2 writes them: 1e-5 is a float (YAML 1.1 wants a dot); a plain 10 stays an int
YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)?\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def allowed(values: Iterable[Any]) -> str:
    """``a, b, c``: the allowed values of a field, comma-separated, for an error message."""
    return ", ".join(str(v) for v in values)


def fmt_path(path: FieldPath) -> str:
    """``faults[2].magnitude`` of ``('faults', 2, 'magnitude')``."""
    s = ""
    for p in path:
        s += f"[{p}]" if isinstance(p, int) else (f".{p}" if s else str(p))
    return s


class Doc:
    """Plain data of one composed YAML document and the (file, line) of every value by path.

    ``error`` is the caller's error type (a ``HilError``): bad YAML, a text or node budget exceeded,
    non-string keys and duplicate keys raise it with ``file:line``.
    """

    def __init__(self, text: str, source: str, error: type[HilError] = HilError,
                 max_nodes: int = MAX_NODES) -> None:
        self.source = source
        self.error = error
        self.marks: dict[FieldPath, tuple[str, int]] = {}
        self.bare_null: set[FieldPath] = set()  # scalars written as the word null (mode: null)
        if len(text) > MAX_TEXT_BYTES or len(text.encode("utf-8", "surrogatepass")) > MAX_TEXT_BYTES:
            raise error(f"{source}: {len(text.encode('utf-8', 'surrogatepass'))} bytes of YAML; "
                        f"at most {MAX_TEXT_BYTES} are read")
        self._budget = max_nodes
        loader = YamlLoader(text)
        try:
            node = loader.get_single_node()
            self.data = None if node is None else self._build(loader, node, ())
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            line = mark.line + 1 if mark is not None else 0
            raise error(f"{source}:{line}: not valid YAML: {exc.problem or exc}") from None
        except yaml.YAMLError as exc:  # e.g. control characters (ReaderError has no mark)
            raise error(f"{source}: not valid YAML: {_yaml_reason(exc)}") from None
        finally:
            loader.dispose()

    def _build(self, loader: YamlLoader, node: yaml.Node, path: FieldPath) -> Any:
        self._budget -= 1
        if self._budget < 0:
            raise self.error(f"{self.where(path)}: more than {MAX_NODES} values (aliases expanded): "
                             f"refused as too large")
        self.marks[path] = (self.source, node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            out: dict[Any, Any] = {}
            for k_node, v_node in node.value:
                if not isinstance(k_node, yaml.ScalarNode):
                    raise self.error(f"{self.source}:{k_node.start_mark.line + 1}: keys must be strings")
                key = loader.construct_object(k_node, deep=True)
                if not isinstance(key, str | int):
                    raise self.error(f"{self.source}:{k_node.start_mark.line + 1}: keys must be strings")
                if key in out:
                    raise self.error(f"{self.source}:{k_node.start_mark.line + 1}: field "
                                     f"{fmt_path(path + (key,))!r}: duplicate key")
                out[key] = self._build(loader, v_node, path + (key,))
            return out
        if isinstance(node, yaml.SequenceNode):
            return [self._build(loader, v, path + (i,)) for i, v in enumerate(node.value)]
        value = loader.construct_object(node, deep=True)
        if value is None and node.value in ("null", "Null", "NULL"):
            self.bare_null.add(path)
        return value

    def where(self, path: FieldPath) -> str:
        return where(self.marks, self.source, path)


def where(marks: Mapping[FieldPath, tuple[str, int]], source: str, path: FieldPath) -> str:
    """``file:line`` of the deepest known node of ``path`` (``source`` when no line is known)."""
    p = path
    while p and p not in marks:
        p = p[:-1]
    src, line = marks.get(p, (source, 0))
    return f"{src}:{line}" if line else src


def _yaml_reason(exc: yaml.YAMLError) -> str:
    text = str(exc).splitlines()
    return text[0] if text else type(exc).__name__


class Ctx:
    """Error helper: names ``file:line`` of the deepest known node of a path."""

    def __init__(self, marks: Mapping[FieldPath, tuple[str, int]], source: str,
                 error: type[HilError] = HilError) -> None:
        self.marks = marks
        self.source = source
        self.error = error

    def where(self, path: FieldPath) -> str:
        return where(self.marks, self.source, path)

    def fail(self, path: FieldPath, msg: str) -> HilError:
        if not path:  # the document itself
            return self.error(f"{self.where(path)}: {msg}")
        return self.error(f"{self.where(path)}: field {fmt_path(path)!r}: {msg}", field=fmt_path(path))


class Fields:
    """Typed reads of the fields of a mapping at ``path``, errors through ``ctx`` (file:line, field)."""

    def __init__(self, ctx: Ctx, d: Mapping[Any, Any], path: FieldPath = ()) -> None:
        self.ctx, self.d, self.path = ctx, d, path

    def fail(self, key: str | int, msg: str) -> HilError:
        return self.ctx.fail(self.path + (key,), msg)

    def _default(self, key: str | int, default: _T | None, what: str) -> _T:
        """``default`` of an absent (or null) field, or the error that it is required."""
        if default is None:
            raise self.fail(key, f"required ({what})")
        return default

    def only(self, keys: Sequence[str]) -> Fields:
        for k in self.d:
            if k not in keys:
                raise self.fail(k, f"unknown key {k!r}; allowed: {allowed(keys)}")
        return self

    def num(self, key: str | int, default: float | None, *, lo: float = -math.inf, hi: float = math.inf,
            lo_open: bool = False) -> float:
        if self.d.get(key) is None:
            return self._default(key, default, "a number")
        return self.number(key, self.d[key], lo=lo, hi=hi, lo_open=lo_open)

    def number(self, key: str | int, v: Any, *, lo: float = -math.inf, hi: float = math.inf,
               lo_open: bool = False) -> float:
        """``v`` (the value of ``key``, already taken out: a ``{value, unit}`` form) checked as :meth:`num`."""
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(key, f"must be a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self.fail(key, f"must be finite, got {v!r}")
        if v < lo or v > hi or (lo_open and v == lo):
            br = "(" if lo_open else "["
            raise self.fail(key, f"{v:g} out of range; allowed: {br}{lo:g}, {hi:g}]")
        return v

    def map(self, key: str, keys: Sequence[str] | None = None) -> dict[str, Any]:
        v = self.d.get(key)
        if v is None:
            return {}
        if not isinstance(v, dict):
            raise self.fail(key, "must be a mapping")
        if keys is not None:
            Fields(self.ctx, v, self.path + (key,)).only(keys)
        return v

    def has(self, key: str | int) -> bool:
        """Whether ``key`` is given (a null value counts as absent, as in every read here)."""
        return self.d.get(key) is not None

    def sub(self, key: str, keys: Sequence[str] | None = None) -> Fields:
        """The ``Fields`` of the mapping at ``key`` (absent or null: an empty one), keys checked."""
        return Fields.at(self.ctx, self.d.get(key), self.path + (key,), keys)

    @staticmethod
    def at(ctx: Ctx, value: Any, path: FieldPath, keys: Sequence[str] | None = None) -> Fields:
        """``Fields`` of ``value`` (a mapping; None: an empty one) at ``path`` (``actuators[2]``)."""
        if value is None:
            value = {}
        if not isinstance(value, Mapping):
            raise ctx.fail(path, "must be a mapping" + (f" with keys {allowed(keys)}" if keys else "")
                           + f", got {type(value).__name__}")
        f = Fields(ctx, value, path)
        return f.only(keys) if keys is not None else f

    def seq(self, key: str, default: Sequence[Any] | None = None, *, what: str = "values",
            min_len: int = 0, max_len: int | None = None) -> list[Any]:
        """The list at ``key`` (``what`` names its items in messages), its length checked."""
        if self.d.get(key) is None:
            return list(self._default(key, default, f"a list of {what}"))
        v = self.d[key]
        if not isinstance(v, list):
            raise self.fail(key, f"must be a list of {what}, got {v!r}")
        if len(v) < min_len:
            raise self.fail(key, f"must not be empty (a list of {what})" if min_len == 1 else
                            f"must be a list of at least {min_len} {what}, got {len(v)}")
        if max_len is not None and len(v) > max_len:
            raise self.fail(key, f"at most {max_len} {what}, got {len(v)}")
        return v

    def vec(self, key: str | int, n: int, default: Sequence[float] | None, *, lo: float = -math.inf,
            hi: float = math.inf) -> tuple[float, ...]:
        """A list of exactly ``n`` finite numbers in ``[lo, hi]`` (errors name the element)."""
        if self.d.get(key) is None:
            return tuple(float(x) for x in self._default(key, default, f"a list of {n} numbers"))
        v = self.d[key]
        if not isinstance(v, list | tuple) or len(v) != n:
            raise self.fail(key, f"must be a list of {n} numbers, got {v!r}")
        items = Fields(self.ctx, {}, self.path + (key,))
        return tuple(items.number(i, x, lo=lo, hi=hi) for i, x in enumerate(v))

    def choice(self, key: str, default: str | None, choices: Sequence[str]) -> str:
        """One of ``choices`` (a string); absent: ``default``, or an error listing the choices."""
        if self.d.get(key) is None and default is None:
            raise self.fail(key, f"required; allowed: {allowed(choices)}")
        return self.str(key, default, choices)

    # int, bool and str last: below their definitions mypy would read these names as the methods
    def int(self, key: str, default: int | None, *, lo: int | None = None, hi: int | None = None) -> int:
        """A whole number (``3`` or ``3.0``) in ``[lo, hi]``."""
        if self.d.get(key) is None:
            return self._default(key, default, "a whole number")
        v = self.d[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or (
                isinstance(v, float) and not (math.isfinite(v) and v == math.floor(v))):
            raise self.fail(key, f"must be a whole number, got {v!r}")
        i = int(v)
        if (lo is not None and i < lo) or (hi is not None and i > hi):
            lo_s = "-inf" if lo is None else lo
            hi_s = "inf" if hi is None else hi
            raise self.fail(key, f"{i} out of range; allowed: [{lo_s}, {hi_s}]")
        return i

    def bool(self, key: str, default: bool | None) -> bool:
        """``true`` or ``false`` (YAML 1.2: ``yes``/``on`` are strings, refused here)."""
        if self.d.get(key) is None:
            return self._default(key, default, "true or false")
        v = self.d[key]
        if not isinstance(v, bool):
            raise self.fail(key, f"must be true or false, got {v!r}")
        return v

    def str(self, key: str, default: str | None, choices: Sequence[str] | None = None) -> str:
        if self.d.get(key) is None:
            return self._default(key, default, "a string")
        v = self.d[key]
        if not isinstance(v, str):
            raise self.fail(key, f"must be a string, got {v!r}")
        if choices is not None and v not in choices:
            raise self.fail(key, f"unknown value {v!r}; allowed: {allowed(choices)}")
        return v


def config_dir() -> Path | None:
    """The workspace's config/ (env HIL_ROOT, else the source tree above this file), or None."""
    roots = [Path(os.environ["HIL_ROOT"])] if os.environ.get("HIL_ROOT") else []
    roots += list(Path(__file__).resolve().parents)
    for r in roots:
        if (r / "config" / "campaigns").is_dir():
            return r / "config"
    return None


def inside_roots(path: Path, roots: Sequence[Path]) -> bool:
    """Whether ``path`` (resolved, symlinks followed) lies inside one of ``roots``."""
    try:
        p = path.resolve()
    except (OSError, RuntimeError):
        return False
    for r in roots:
        try:
            p.relative_to(Path(r).resolve())
            return True
        except (ValueError, OSError, RuntimeError):
            continue
    return False


MAX_PATH_CHARS = 4096  # a longer name (or one with a NUL) is no usable path
FILE_PROBLEMS: dict[str, str] = {  # resolve_config_file's messages; fields {path} {file} {roots} {what} ...
    "outside": "{path} is not inside the allowed directories ({roots})",
    "suffix": "{path} is not a YAML file; allowed: names ending in {suffixes}",
    "missing": "{what} {path} not found",
    "large": "{path} is larger than {max_bytes} bytes",
    "unreadable": "{path}: {why}",
}


def _is_file(p: Path) -> bool:
    try:
        return p.is_file()
    except (OSError, ValueError):  # a name too long, ...
        return False


def resolve_config_file(path: str | Path, *, fail: Callable[[str], HilError], roots: Sequence[Path] | None = None,
                        default_dir: Path | None = None, here_first: bool = False, add_suffix: str = "",
                        suffixes: Sequence[str] | None = None, max_bytes: int | None = None,
                        what: str = "file", shown: Callable[[str], str] = repr,
                        messages: Mapping[str, str] | None = None) -> Path:
    """The file ``path`` names, or ``fail(message)`` raised (the caller's error, field and prefix).

    An absolute path is taken as it is. A relative one is tried as given (from the working directory)
    when ``here_first``, then in ``default_dir`` (with ``add_suffix`` appended when the name has no
    suffix and the bare name is no file). With ``roots`` the file must lie inside one of them
    (symlinks followed), refused with one message whether or not it exists; ``suffixes`` are the
    allowed (lower-case) name endings, ``max_bytes`` the largest size. ``messages`` override
    :data:`FILE_PROBLEMS`; ``{path}`` is ``shown(str(path))``, ``{file}`` the resolved file's repr.
    """
    text = str(path)
    usable = len(text) <= MAX_PATH_CHARS and "\x00" not in text
    p = Path(text) if usable else Path()
    if usable and not p.is_absolute() and not (here_first and _is_file(p)) and default_dir is not None:
        p = Path(default_dir) / p
        if add_suffix and not p.suffix and not _is_file(p):
            p = p.with_name(p.name + add_suffix)
    texts = {**FILE_PROBLEMS, **(messages or {})}

    def problem(key: str, **extra: Any) -> HilError:
        return fail(texts[key].format(
            path=shown(text), file=repr(str(p) if usable else text), what=what, max_bytes=max_bytes,
            roots=", ".join(str(r) for r in roots or ()) or "none",
            suffixes=", ".join(suffixes or ()), **extra))

    if roots is not None and not (usable and inside_roots(p, roots)):
        raise problem("outside")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise problem("suffix")
    if not usable or not _is_file(p):
        raise problem("missing")
    if max_bytes is not None:
        try:
            size = p.stat().st_size
        except OSError as exc:
            raise problem("unreadable", why=exc.strerror or "unreadable") from None
        if size > max_bytes:
            raise problem("large")
    return p


def load_with_base(text: str, source: str, base_dir: Path | None, *, default_dir: Path | None,
                   error: type[HilError] = HilError, top_keys: Sequence[str] | None = None,
                   roots: Sequence[Path] | None = None, what: str = "campaign",
                   on_doc: Callable[[Doc], None] | None = None, depth: int = 0
                   ) -> tuple[dict[str, Any], dict[FieldPath, tuple[str, int]], Doc]:
    """The mapping of ``text`` with its ``base:`` file(s) merged under it, the marks, and its Doc.

    A relative ``base`` is resolved against ``base_dir`` (the including file's directory), else
    ``default_dir``. With ``roots``, a base outside them is refused with the same message whether
    or not it exists. ``top_keys`` names the allowed keys for the "must be a mapping" error;
    ``on_doc(doc)`` runs on each document as it is read (the fault list's ``mode: null`` rule).
    """
    doc = Doc(text, source, error)
    if on_doc is not None:
        on_doc(doc)
    ctx = Ctx(doc.marks, source, error)
    data = doc.data
    if data is None:
        data = {}
    if not isinstance(data, dict):
        keys = f" of {allowed(top_keys)}" if top_keys else ""
        raise ctx.fail((), f"a {what} must be a mapping{keys}")
    base = data.get("base")
    if base is None:
        return data, doc.marks, doc
    if depth >= MAX_BASE_DEPTH:
        raise ctx.fail(("base",), f"more than {MAX_BASE_DEPTH} nested base files (a cycle?)")
    if not isinstance(base, str) or not base:
        raise ctx.fail(("base",), f"must be a {what} file path (relative to this file)")
    d = base_dir or default_dir
    if d is None and not Path(base).is_absolute():
        raise ctx.fail(("base",), "a relative base needs the file's directory")
    bpath = resolve_config_file(base, fail=lambda msg: ctx.fail(("base",), msg), roots=roots, default_dir=d,
                                suffixes=YAML_SUFFIXES, max_bytes=MAX_TEXT_BYTES, what=f"base {what}",
                                messages={"missing": "{what} {file} not found"})
    try:
        btext = bpath.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ctx.fail(("base",), f"base file {str(bpath)!r}: {getattr(exc, 'strerror', None) or exc}") from None
    bdata, bmarks, _ = load_with_base(btext, str(bpath), bpath.parent, default_dir=default_dir,
                                      error=error, top_keys=top_keys, roots=roots, what=what,
                                      on_doc=on_doc, depth=depth + 1)
    merged = dict(bdata)
    merged.pop("name", None)
    merged.pop("description", None)
    marks = {k: v for k, v in bmarks.items() if not (k and k[0] in data)}
    for k, v in data.items():
        if k != "base":
            merged[k] = v
    marks.update(doc.marks)
    return merged, marks, doc
