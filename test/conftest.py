"""Fixtures shared by the whole suite.

``ros_context``: a fresh rclpy Context initialised on a private DDS domain, shut down after the test.
Other developers' graphs (and CI's) run on the same machine at the same time; a domain of our own
keeps their topics, /clock and services out of ours. Domains come from ``private_domain()``: a
per-process start (pid-based) in 100..229 and a counter, so two tests of one run never share one and
two runs rarely do. Nodes of a test all take the fixture's context.
"""

from __future__ import annotations

import itertools
import os

import pytest

_DOMAIN_LO, _DOMAIN_N = 100, 130  # Fast DDS accepts 0..232; 100..229 stay clear of the default 0
_counter = itertools.count()


def private_domain() -> int:
    """A DDS domain id for this test process, different on every call (cycling through 130 ids)."""
    return _DOMAIN_LO + (os.getpid() * 7 + next(_counter)) % _DOMAIN_N


@pytest.fixture
def ros_context():
    rclpy = pytest.importorskip("rclpy", reason="rclpy not importable (source scripts/env.sh)")
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=private_domain())
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)
