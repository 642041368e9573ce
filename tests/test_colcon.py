"""``colcon test`` in ros2_ws, the ROS way of running a package's tests: it runs the package's
pytest suite (lint test included) and ``colcon test-result`` reports what it found.

One small package here (pt_ros_common, 26 tests, 13 s measured); the whole workspace is
``cd ros2_ws && colcon test && colcon test-result --verbose`` (docs/usage.md, "Tests and
benchmarks").  And the
install tree's ``setup.bash`` (colcon-bash), sourced the way a ROS user sources a workspace.
"""

import os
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


def test_install_setup_bash_is_sourced_the_usual_way_and_finds_pt_bringup():
    """``source ros2_ws/install/setup.bash`` (colcon-bash) in a fresh bash, as a ROS user does
    after ``colcon build``: the workspace's packages are found by name (``ros2 pkg prefix``
    with the ros2 CLI, else ament_index, what ``ros2 run`` and launch use) and import.
    """
    venv = ROOT / ".venv"
    cli = (venv / "ros2cli_env.sh").exists()
    find = ("ros2 pkg prefix pt_bringup" if cli else
            "python -c 'from ament_index_python.packages import get_package_prefix as p; "
            "print(p(\"pt_bringup\"))'")
    script = (f"source {venv}/bin/activate && "
              + (f"source {venv}/ros2cli_env.sh && " if cli else "")
              + f"source {WS}/install/setup.bash && {find} && "
              "python -c 'import pt_bringup, pt_core; print(pt_bringup.__file__)'")
    env = {"HOME": os.environ.get("HOME", "/root"), "PATH": "/usr/bin:/bin"}
    res = subprocess.run(["bash", "-c", script], env=env, cwd="/", capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    prefix, module = res.stdout.split()[-2:]
    assert prefix == str(WS / "install" / "pt_bringup"), res.stdout
    assert module.startswith(str(WS / "install" / "pt_bringup")), res.stdout
