"""spin(): an error raised because a stop signal shut the context down mid-spin ends the node as a
shutdown; the same error with the context still valid is a real failure and propagates."""

from __future__ import annotations

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.executors import ExternalShutdownException  # noqa: E402

from hil_common.rosenv import spin  # noqa: E402


class _Context:
    def __init__(self, ok: bool) -> None:
        self._ok = ok

    def ok(self) -> bool:
        return self._ok


class _Node:
    def __init__(self, ok: bool) -> None:
        self.context = _Context(ok)


def _raising(exc: Exception):  # type: ignore[no-untyped-def]
    def fake_spin(node: object) -> None:
        raise exc
    return fake_spin


@pytest.mark.parametrize("exc", [RuntimeError("Unable to convert call argument '0' to Python object"),
                                 RuntimeError("the given context is not valid")])
def test_an_error_after_the_context_was_shut_down_is_a_shutdown(monkeypatch, exc):
    monkeypatch.setattr(rclpy, "spin", _raising(exc))
    with pytest.raises(ExternalShutdownException):
        spin(_Node(ok=False))


def test_the_same_error_with_a_valid_context_propagates(monkeypatch):
    monkeypatch.setattr(rclpy, "spin", _raising(RuntimeError("boom")))
    with pytest.raises(RuntimeError, match="boom"):
        spin(_Node(ok=True))
    monkeypatch.setattr(rclpy, "spin", _raising(ValueError("bad")))
    with pytest.raises(ValueError):
        spin(_Node(ok=False))
