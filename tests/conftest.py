"""Fixtures of the multi-process ROS 2 tests (real nodes from the colcon install tree)."""

from __future__ import annotations

import pytest

from ros_harness import RosTestEnv


@pytest.fixture
def ros(tmp_path):
    """A private ROS 2 domain for one test: nodes, a probe node, cleanup by PID."""
    env = RosTestEnv(tmp_path)
    try:
        yield env
    finally:
        env.close()


@pytest.fixture
def cli(ros):
    """The real ``ros2`` CLI on ``ros``'s domain (skips, or fails under
    ``PT_REQUIRE_ROS2_CLI=1``, without it); its launches are ended and its daemon stopped.
    """
    from cli_harness import Cli
    c = Cli(ros)
    try:
        yield c
    finally:
        c.close()
