"""The container image of docker/: built with podman and checked by the demo run inside it
(``make docker-test``), the image's contents, and docker/compose.yaml.

Building needs root, podman and debootstrap (``apt-get install podman debootstrap``); without
them the build tests skip and say why, unless ``PT_REQUIRE_DOCKER=1`` (set by .ci/run) turns
the skip into a failure.  The compose and Dockerfile checks need neither.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCKER = ROOT / "docker"
INSTALL = ROOT / "ros2_ws" / "install"
TAG = "localhost/pt_control:test"   # tools/docker_test.sh's default
REQUIRED = os.environ.get("PT_REQUIRE_DOCKER") == "1"


def _check_image():
    """docker/check_image.py, the image's self-check (its compose check runs here too)."""
    spec = importlib.util.spec_from_file_location("check_image", DOCKER / "check_image.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _why_no_build() -> str | None:
    missing = [t for t in ("podman", "debootstrap") if shutil.which(t) is None]
    if missing:
        return (f"{' and '.join(missing)} not installed: apt-get install podman debootstrap "
                "(what .ci/run does)")
    if os.geteuid() != 0:
        return "debootstrap and podman's chroot build need root"
    return None


@pytest.fixture(scope="module")
def docker_test():
    """``make docker-test``'s output; skips (fails under PT_REQUIRE_DOCKER=1) without podman."""
    why = _why_no_build()
    if why is not None:
        if REQUIRED:
            pytest.fail(why)
        pytest.skip(why)
    # measured (docs/container.md): cold 7-9 min on the loaded 2-core machine, warm 50-70 s
    res = subprocess.run(["make", "docker-test"], cwd=ROOT, capture_output=True, text=True,
                         timeout=1800)
    assert res.returncode == 0, (res.stdout + res.stderr)[-8000:]
    return res.stdout


def test_make_docker_test_builds_the_image_and_its_demo_records_every_sample(docker_test):
    checks = re.findall(r"^docker-test: check: (PASS|FAIL): (.*)$", docker_test, re.M)
    assert len(checks) == 4 and all(ok == "PASS" for ok, _ in checks), checks
    m = re.search(r"^docker-test: check: PASS: demo --example 1: exit code 0, "
                  r"samples_recorded_vs_pt_core (\d+)/(\d+) ", docker_test, re.M)
    assert m and m.group(1) == m.group(2) == "10001", docker_test[-4000:]
    assert "docker-test: PASS" in docker_test


def test_the_image_holds_the_workspace_and_no_build_cache(docker_test):
    """The final stage: the install tree with its setup.bash, the check's report, and none
    of the build's caches (apt lists and .debs, pip cache, colcon build/ and log/, sources).
    """
    mount = subprocess.run(["podman", "image", "mount", TAG], capture_output=True, text=True,
                           timeout=120)
    assert mount.returncode == 0, mount.stderr
    fs = Path(mount.stdout.strip())
    try:
        assert (fs / "ws/install/setup.bash").is_file()
        assert (fs / "ws/install/pt_bringup/share/pt_bringup/package.xml").is_file()
        assert "samples_recorded_vs_pt_core  10001/10001" in (fs / "ws/build_check.txt").read_text()
        for cache in ("ws/build", "ws/log", "ws/src", "root/.cache", "tmp/requirements"):
            assert not (fs / cache).exists(), cache
        assert not [p.name for p in (fs / "var/lib/apt/lists").iterdir()
                    if p.name not in ("lock", "partial", "auxfiles")]
        assert not list((fs / "var/cache/apt/archives").glob("*.deb"))
        # the lock directory (the test's base) is usable by any user, as on the host
        assert (fs / "tmp/ros_domain_locks").stat().st_mode & 0o1777 == 0o1777
    finally:
        subprocess.run(["podman", "image", "unmount", TAG], capture_output=True, timeout=120)


def test_demo_verdict_fails_a_short_or_failed_run():
    verdict = _check_image().demo_verdict
    table = "metric  value\nsamples_recorded_vs_pt_core  {}\n"
    assert verdict(table.format("10001/10001"), 0)[0]
    assert not verdict(table.format("10000/10001"), 0)[0]
    assert not verdict(table.format("10001/10001"), 1)[0]
    assert not verdict("demo: failed: the recorder did not start", 1)[0]
    assert not verdict(table.format("0/0"), 0)[0]


# -- docker/compose.yaml: the compose specification's essentials, with PyYAML ---------------

def _compose() -> dict:
    return yaml.safe_load((DOCKER / "compose.yaml").read_text())


def test_compose_runs_the_loop_and_the_recorder_on_one_ros_domain():
    services = _compose()["services"]
    assert {"recorder", "controller", "observer", "plant"} <= set(services)
    domains = set()
    for name, svc in services.items():
        assert svc.get("image") and "build" in svc, f"{name}: no image or build"
        build = svc["build"]
        assert (DOCKER / build["context"] / build["dockerfile"]).resolve() == DOCKER / "Dockerfile"
        env = svc["environment"]
        domains.add(str(env["ROS_DOMAIN_ID"]))
        # localhost discovery would not cross containers
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET", name
    assert len(domains) == 1 and 0 <= int(domains.pop()) <= 232
    assert set(services["plant"]["depends_on"]) == {"recorder", "controller", "observer"}


def test_compose_commands_are_executables_of_the_image():
    """Checked against ros2_ws/install (the same colcon build as the image's; the image's
    build runs the same check inside the image).
    """
    check = _check_image()
    path = check.path_with_executables(INSTALL, os.environ.get("PATH", ""))
    problems = check.compose_problems(_compose(), INSTALL, lambda e: shutil.which(e, path=path))
    assert problems == []
    # and a check that finds a wrong command
    broken = _compose()
    broken["services"]["plant"]["command"] = "plant_nod --ros-args --params-file /ws/install/x"
    assert len(check.compose_problems(broken, INSTALL, lambda e: shutil.which(e, path=path))) == 2


def test_compose_config_of_a_compose_tool():
    """``docker compose config`` / ``podman compose config`` where a compose tool exists."""
    for tool in (["docker", "compose"], ["podman", "compose"], ["podman-compose"]):
        if shutil.which(tool[0]) and subprocess.run(
                tool + ["version"], capture_output=True, timeout=60).returncode == 0:
            res = subprocess.run(tool + ["-f", str(DOCKER / "compose.yaml"), "config"],
                                 capture_output=True, text=True, timeout=120)
            assert res.returncode == 0, res.stdout + res.stderr
            return
    pytest.skip("no compose tool (docker compose, podman compose, podman-compose): "
                "checked with PyYAML only")


def test_dockerfile_names_no_host_path_or_mount():
    """The host's CA bundle and domain locks are options of tools/docker_test.sh, and no
    path of a development machine is in the image's recipe.
    """
    text = (DOCKER / "Dockerfile").read_text()
    for word in ("/etc/ssl/certs", "ros_domain_locks", "/work/", "/opt/wheels", "/opt/pypi",
                 "--mount", "localhost/"):
        assert word not in text, word
    assert re.search(r"^ARG BASE_IMAGE=ros:jazzy-ros-base$", text, re.M)
    assert re.search(r"^FROM \$\{BASE_IMAGE\} AS deps$", text, re.M)
