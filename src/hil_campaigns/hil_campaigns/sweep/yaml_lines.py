"""A sweep file's YAML with the 1-based line of every value, for errors naming ``file:line``.

The document is composed (not just loaded) with the project's YAML loader, and each node's line is
recorded under its path of keys and indices (``("parameters", "faults.0.magnitude")``).
"""

from __future__ import annotations

from typing import Any

import yaml

from hil_campaigns.campaign import YamlLoader
from hil_campaigns.errors import CampaignError

__all__ = ["compose_with_lines"]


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


def compose_with_lines(text: str, source: str) -> tuple[Any, dict[tuple[Any, ...], int]]:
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
