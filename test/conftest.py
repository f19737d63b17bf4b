"""Fixtures shared by the whole suite.

``ros_context``: a fresh rclpy Context initialised on a private DDS domain (``ros_helpers.new_context``,
the one way a test makes a context), shut down after the test. Other developers' graphs (and CI's)
run on the same machine at the same time; a domain of our own keeps their topics, /clock and
services out of ours. Nodes of a test all take the fixture's context.
"""

from __future__ import annotations

import pytest
from ros_helpers import new_context


@pytest.fixture
def ros_context():
    rclpy = pytest.importorskip("rclpy", reason="rclpy not importable (source scripts/env.sh)")
    ctx = new_context()
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)
