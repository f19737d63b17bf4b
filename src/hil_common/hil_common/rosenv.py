"""Process-wide ROS defaults and the one ``main()`` of every node of the project.

This lab must never send DDS traffic off the machine, nor listen for it on another interface:
every console script calls :func:`ensure_loopback_discovery` before ``rclpy.init`` (``run_node``
does, and importing any package's ``nodes`` subpackage does), so that, unless the user chose
otherwise, discovery is loopback-only. Shell entry points get the same default from scripts/env.sh
(the same rule, written in shell).

With Fast DDS (``rmw_fastrtps_cpp``, the Jazzy default) the loopback default is the project's
profile ``config/dds/fastdds_loopback.xml`` (``FASTRTPS_DEFAULT_PROFILES_FILE``: a UDPv4 transport
allowed only 127.0.0.1, shared memory, built-in transports off, the localhost initial peer, no
multicast) with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``, so that rmw leaves the profile's
locators alone: rmw's own LOCALHOST range adds an any-address metatraffic locator, for which Fast
DDS opens a second, unrestricted UDP transport (sockets on 0.0.0.0 and on every interface's
address, measured). A user's own ``FASTRTPS_DEFAULT_PROFILES_FILE``/``FASTDDS_DEFAULT_PROFILES_FILE``,
another RMW, or a range other than LOCALHOST is kept as it is; with another RMW the default is
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.

``run_node(factory)`` is the Jazzy demos' ``main``: init, build the node, spin, exit quietly on
Ctrl-C / external shutdown (with ``between_callbacks`` at a callback boundary: Python's own SIGINT
handler is then a no-op, rclpy's shuts the context down), print a package error as one line and
exit 2, destroy and shut down.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, MutableMapping, Sequence
from pathlib import Path
from typing import Any

from hil_common.config import config_dir
from hil_common.errors import HilError

__all__ = ["DISCOVERY_DEFAULT", "FASTDDS_PROFILE_VARS", "PROFILE_RANGE", "ensure_loopback_discovery",
           "fastdds_loopback_profile", "loopback_env", "run_node", "spin"]

DISCOVERY_DEFAULT = "LOCALHOST"
_VALID = ("LOCALHOST", "SUBNET", "OFF", "SYSTEM_DEFAULT")
FASTDDS_RMW = "rmw_fastrtps_cpp"
# Fast DDS 2.x (the Jazzy wheels: 2.14) reads FASTRTPS_...; 3.x reads FASTDDS_...: either one set
# by the user means "my profile", and the project's is not applied.
FASTDDS_PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
PROFILE_RANGE = "SYSTEM_DEFAULT"  # the range under the profile: rmw adds no locator of its own
PROFILE_NAME = "fastdds_loopback.xml"


def fastdds_loopback_profile() -> Path | None:
    """The project's loopback-only Fast DDS profile (config/dds/), or None outside a workspace."""
    root = config_dir()
    path = root / "dds" / PROFILE_NAME if root is not None else None
    return path if path is not None and path.is_file() else None


def ensure_loopback_discovery(environ: MutableMapping[str, str] | None = None) -> str:
    """Apply the loopback-only default to ``environ`` (default: os.environ); return the scope.

    Unset (or empty) ``ROS_AUTOMATIC_DISCOVERY_RANGE`` and LOCALHOST both mean loopback: under Fast
    DDS (``RMW_IMPLEMENTATION`` unset or rmw_fastrtps_cpp) with no profile of the user's (none of
    ``FASTDDS_PROFILE_VARS``, or the project's own), ``FASTRTPS_DEFAULT_PROFILES_FILE`` becomes the
    project's profile and the range SYSTEM_DEFAULT (see the module docstring); otherwise the range
    becomes LOCALHOST. Returns ``"LOCALHOST"`` then, else the user's range, kept as it is. A range
    rclpy would not understand raises ``HilError`` (a ValueError) naming the variable and the allowed values.
    Applying it twice changes nothing.
    """
    env = os.environ if environ is None else environ
    value = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip()
    if value and value.upper() not in _VALID:
        raise HilError(f"ROS_AUTOMATIC_DISCOVERY_RANGE={value!r} is not one of {', '.join(_VALID)}",
                       field="ROS_AUTOMATIC_DISCOVERY_RANGE")
    profile = fastdds_loopback_profile()
    fastdds = env.get("RMW_IMPLEMENTATION", "").strip() in ("", FASTDDS_RMW)
    ours = fastdds and profile is not None and _profile_is_ours(env, profile)
    applied = ours and bool(env.get("FASTRTPS_DEFAULT_PROFILES_FILE", "").strip())
    if applied and value.upper() == PROFILE_RANGE:
        return DISCOVERY_DEFAULT  # applied before (e.g. by the parent process)
    if value and value.upper() != DISCOVERY_DEFAULT:
        return value
    if ours:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = PROFILE_RANGE
    else:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DISCOVERY_DEFAULT
    return DISCOVERY_DEFAULT


def _profile_is_ours(env: MutableMapping[str, str], profile: Path) -> bool:
    """Whether no Fast DDS profile of the user's is set (unset, empty, or the project's own)."""
    for var in FASTDDS_PROFILE_VARS:
        chosen = env.get(var, "").strip()
        if chosen and Path(chosen).resolve() != profile.resolve():
            return False
    return True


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


def _stop_requested(signum: int, frame: Any) -> None:
    """Python's SIGINT handler under ``run_node``: nothing; rclpy's own handler has begun the stop."""


def run_node(factory: Callable[[], Any], args: Sequence[str] | None = None, *,
             errors: tuple[type[BaseException], ...] = (ValueError,),
             on_exit: Callable[[Any], None] | None = None, between_callbacks: bool = False) -> int:
    """The ``main()`` of a node: init, ``node = factory()``, spin until Ctrl-C or shutdown.

    An error of ``errors`` (the package's bad-input errors: a bad parameter, a bad file) while
    building or running the node is printed as ``<node>: <message>`` and returns 2; any other
    exception propagates (a bug must show its traceback). ``on_exit(node)`` runs before the node is
    destroyed (e.g. to print a count). Returns the process exit status.
    """
    ensure_loopback_discovery()
    import signal

    import rclpy
    from rclpy.executors import ExternalShutdownException

    if between_callbacks:
        # SIGINT stops the node between two callbacks, never inside one: rclpy's handler shuts the
        # context down (spin then ends with ExternalShutdownException) and chains to Python's handler,
        # which would also raise KeyboardInterrupt wherever the interpreter is, e.g. between a publish
        # and its count (a bag then held one message more than the node said it sent; issue 16). The
        # node must then check ``context.ok()`` in a long callback and not publish once it is false.
        signal.signal(signal.SIGINT, _stop_requested)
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
