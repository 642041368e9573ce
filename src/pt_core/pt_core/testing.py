"""Checks the packages' own tests share that need no ROS (pt_core's tests use them too).

The checks that start nodes are in ``pt_ros_common.testing``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

__all__ = ["check_lint"]


def check_lint(package: Path | str) -> None:
    """Fail (``AssertionError`` with ruff's report) unless ``ruff check`` finds nothing in the
    package directory ``package``, against the project's ``ruff.toml`` (ruff finds it above).
    """
    res = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(package)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
