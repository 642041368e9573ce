"""``colcon test`` in ros2_ws, the ROS way of running a package's tests: it runs the package's
pytest suite (lint test included) and ``colcon test-result`` reports what it found.

One small package here (pt_ros_common, 26 tests, 13 s measured); the whole workspace is
``cd ros2_ws && colcon test && colcon test-result --verbose`` (README, "Tests").
"""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WS = ROOT / "ros2_ws"


def test_colcon_test_runs_the_package_tests_and_test_result_counts_them(tmp_path):
    # its own build and test-result base, so that a developer's ros2_ws/build is left alone
    base = tmp_path / "build"
    env_cmd = [str(ROOT / "tools" / "with_env.sh"), str(ROOT / ".venv")]
    common = ["--build-base", str(base)]
    res = subprocess.run(env_cmd + ["colcon", "--log-base", str(tmp_path / "log"), "build",
                                    "--packages-select", "pt_ros_common",
                                    "--install-base", str(tmp_path / "install")] + common,
                         cwd=WS, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    res = subprocess.run(env_cmd + ["colcon", "--log-base", str(tmp_path / "log"), "test",
                                    "--packages-select", "pt_ros_common",
                                    "--install-base", str(tmp_path / "install")] + common,
                         cwd=WS, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    res = subprocess.run(env_cmd + ["colcon", "test-result", "--test-result-base", str(base)],
                         cwd=WS, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    m = re.search(r"Summary: (\d+) tests, (\d+) errors, (\d+) failures, (\d+) skipped",
                  res.stdout)
    assert m, res.stdout
    tests, errors, failures, skipped = map(int, m.groups())
    # measured: 26 tests, 0 errors, 0 failures, 0 skipped (tests/test_lint.py among them)
    assert tests >= 20 and (errors, failures, skipped) == (0, 0, 0), res.stdout
