"""Dotted paths into a campaign document: ``faults.0.magnitude``, ``faults[0]``, ``faults[id=f1].onset_s``.

:func:`parse_path` tokenises, :func:`get_path` / :func:`set_path` read and write a value in place,
:func:`location` gives the concrete keys and indices a path resolves to (two spellings of the same
value resolve alike). A path that does not exist raises :class:`CampaignError` naming what is there
(the keys of a mapping, the range of a list, the values a selector could have matched).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from hil_campaigns.errors import CampaignError

__all__ = ["get_path", "location", "parse_path", "set_path"]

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


def location(doc: Any, path: str) -> tuple[Any, ...]:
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
