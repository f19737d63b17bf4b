"""The one way a test makes an rclpy context: fresh, on a private DDS domain (see conftest.py)."""

from __future__ import annotations

import itertools
import os
from typing import Any

_DOMAIN_LO, _DOMAIN_N = 100, 130  # Fast DDS accepts 0..232; 100..229 stay clear of the default 0
_counter = itertools.count()

__all__ = ["new_context", "private_domain"]


def private_domain() -> int:
    """A DDS domain id for this test process, different on every call (cycling through 130 ids):
    other developers' graphs (and CI's) run on the same machine at the same time."""
    return _DOMAIN_LO + (os.getpid() * 7 + next(_counter)) % _DOMAIN_N


def new_context() -> Any:
    """A fresh, initialised rclpy Context on a private domain; the caller shuts it down."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=private_domain())
    return ctx


def spin_until(executor: Any, condition: Any, timeout_s: float) -> bool:
    """Spin ``executor`` until ``condition()`` holds or ``timeout_s`` passed; the last ``condition()``."""
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=0.02)
    return bool(condition())
