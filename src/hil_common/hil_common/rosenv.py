"""Process-wide ROS defaults and the one ``main()`` of every node of the project.

This lab must never send DDS discovery traffic off the machine: every console script calls
:func:`ensure_loopback_discovery` before ``rclpy.init`` (``run_node`` does, and importing any
package's ``nodes`` subpackage does) so that, unless the user chose otherwise,
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` holds (Fast DDS then uses loopback locators only and
opens no multicast discovery socket). Shell entry points get the same default from scripts/env.sh.

``run_node(factory)`` is the Jazzy demos' ``main``: init, build the node, spin, exit quietly on
Ctrl-C / external shutdown, print a package error as one line and exit 2, destroy and shut down.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, MutableMapping, Sequence
from typing import Any

__all__ = ["DISCOVERY_DEFAULT", "ensure_loopback_discovery", "loopback_env", "run_node", "spin"]

DISCOVERY_DEFAULT = "LOCALHOST"
_VALID = ("LOCALHOST", "SUBNET", "OFF", "SYSTEM_DEFAULT")


def ensure_loopback_discovery(environ: MutableMapping[str, str] | None = None) -> str:
    """Set ``ROS_AUTOMATIC_DISCOVERY_RANGE`` to LOCALHOST unless already set; return the value.

    An explicit user choice is kept; an empty value counts as unset. A value rclpy would not
    understand raises ``ValueError`` naming the variable and the allowed values.
    """
    env = os.environ if environ is None else environ
    value = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip()
    if not value:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DISCOVERY_DEFAULT
        return DISCOVERY_DEFAULT
    if value.upper() not in _VALID:
        raise ValueError(
            f"ROS_AUTOMATIC_DISCOVERY_RANGE={value!r} is not one of {', '.join(_VALID)}"
        )
    return value


def loopback_env(base: MutableMapping[str, str] | None = None) -> dict[str, str]:
    """A copy of ``base`` (default: os.environ) for a child process, with the loopback default."""
    env = dict(os.environ if base is None else base)
    ensure_loopback_discovery(env)
    return env


def spin(node: object) -> None:
    """``rclpy.spin(node)`` for the nodes' ``main``, with rclpy 7.1's shutdown race closed.

    When SIGINT/SIGTERM arrives, rclpy's signal handler shuts the context down; if that happens while
    the executor is building its wait set, rclpy raises ``RCLError`` ("the given context is not
    valid") instead of ``ExternalShutdownException``, and if it happens while a subscription takes a
    message, ``take_message`` raises pybind11's ``RuntimeError`` ("Unable to convert call argument
    '0' to Python object"; seen once in CI on the magnetometer node). All mean the same thing here:
    the process was asked to stop. The error is re-raised when the context is still valid (a real
    failure).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    try:
        rclpy.spin(node)  # type: ignore[arg-type]
    except Exception as exc:
        if (type(exc).__name__ == "RCLError" or isinstance(exc, RuntimeError)) \
                and _shutting_down(node):
            raise ExternalShutdownException() from None
        raise


def _shutting_down(node: Any, grace_s: float = 0.5) -> bool:
    """Whether the node's context is (about to be) shut down: the signal handler invalidates it a moment
    after a racing ``take_message`` already failed, so a still-valid context gets ``grace_s`` to go."""
    import time

    deadline = time.monotonic() + grace_s
    while node.context.ok():
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)
    return True


def run_node(factory: Callable[[], Any], args: Sequence[str] | None = None, *,
             errors: tuple[type[BaseException], ...] = (ValueError,),
             on_exit: Callable[[Any], None] | None = None) -> int:
    """The ``main()`` of a node: init, ``node = factory()``, spin until Ctrl-C or shutdown.

    An error of ``errors`` (the package's bad-input errors: a bad parameter, a bad file) while
    building or running the node is printed as ``<node>: <message>`` and returns 2; any other
    exception propagates (a bug must show its traceback). ``on_exit(node)`` runs before the node is
    destroyed (e.g. to print a count). Returns the process exit status.
    """
    ensure_loopback_discovery()
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=list(args) if args is not None else None)
    node = None
    status = 0
    try:
        node = factory()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except errors as exc:
        name = node.get_name() if node is not None else getattr(factory, "__name__", "node")
        print(f"{name}: {exc}", file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            if on_exit is not None:
                on_exit(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return status
