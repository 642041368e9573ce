"""The image's self-check, run as a build step of docker/Dockerfile (stage ``check``).

::

    /entrypoint.sh python3 check_image.py --compose compose.yaml --report report.txt

In the environment the entrypoint makes (the workspace sourced the usual way), it checks

1. every module of the workspace's packages imports (their dependencies are installed);
2. the workspace is found by name: ``ros2 pkg prefix pt_bringup`` where the base has the
   ros2 CLI, else ament_index (what ``ros2 run`` and launch use);
3. every service of compose.yaml starts an executable of the image and names files that exist;
4. the demo (Example 1: record, controller and plant processes over DDS) exits 0 and its
   ``samples_recorded_vs_pt_core`` line is N/N: every sample of pt_core's simulation recorded.

It prints one ``check: ...`` line per check, writes them and the demo's metrics table to
``--report``, and exits 1 when a check fails.  The same compose check runs on the host in
tests/test_container.py (against ros2_ws/install, the same colcon build).
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Optional

#: Where the Dockerfile puts the colcon install tree.
IMAGE_INSTALL = "/ws/install"
#: The demo's line: samples of pt_core's simulation found in the bag / samples simulated.
SAMPLES_LINE = re.compile(r"^samples_recorded_vs_pt_core\s+(\d+)/(\d+)\s*$", re.M)


def service_commands(compose: dict) -> dict[str, list[str]]:
    """``{service: argv}`` of the services of a parsed compose file (string or list form)."""
    out = {}
    for name, svc in compose["services"].items():
        cmd = svc.get("command")
        out[name] = shlex.split(cmd) if isinstance(cmd, str) else list(cmd or [])
    return out


def compose_problems(compose: dict, install: Path,
                     which: Callable[[str], Optional[str]]) -> list[str]:
    """What in the services' commands would not run in the image; empty when all would.

    Each command's executable must be found by ``which`` (the image's PATH), ``ros2 run PKG
    EXE`` must name an executable of the install tree ``install``, and every path argument
    under the image's install tree (``/ws/install/...``) must exist in ``install``.
    """
    problems = []
    for name, argv in service_commands(compose).items():
        if not argv:
            problems.append(f"{name}: no command")
            continue
        if which(argv[0]) is None:
            problems.append(f"{name}: {argv[0]} is not an executable of the image")
        if argv[:2] == ["ros2", "run"] and len(argv) >= 4:
            exe = install / argv[2] / "lib" / argv[2] / argv[3]
            if not os.access(exe, os.X_OK):
                problems.append(f"{name}: ros2 run {argv[2]} {argv[3]}: no {exe}")
        for arg in argv[1:]:
            for path in re.findall(rf"{IMAGE_INSTALL}/\S*", arg):
                local = install / path[len(IMAGE_INSTALL) + 1:]
                if not local.exists():
                    problems.append(f"{name}: {path} does not exist")
    return problems


def path_with_executables(install: Path, path: str) -> str:
    """``path`` with the packages' executable directories in front (as the entrypoint does)."""
    dirs = sorted(str(d) for d in install.glob("*/lib/pt_*") if d.is_dir())
    return os.pathsep.join(dirs[::-1] + [path])


def import_failures(install: Path) -> list[str]:
    """Modules of the install tree's pt_* packages that do not import, with the error."""
    failures = []
    for pkg_dir in sorted(install.glob("*/lib/python3*/site-packages/pt_*")):
        if not (pkg_dir / "__init__.py").exists():
            continue
        names = [pkg_dir.name] + [f"{pkg_dir.name}.{m.name}"
                                  for m in pkgutil.iter_modules([str(pkg_dir)])]
        for name in names:
            try:
                importlib.import_module(name)
            except Exception as exc:  # noqa: BLE001 - every failure is reported
                failures.append(f"{name}: {type(exc).__name__}: {exc}")
    return failures


def package_prefix(name: str) -> str:
    """Where the sourced environment finds package ``name`` (ros2 CLI if present)."""
    if shutil.which("ros2"):
        res = subprocess.run(["ros2", "pkg", "prefix", name], capture_output=True, text=True,
                             timeout=120)
        return res.stdout.strip() if res.returncode == 0 else f"(ros2: {res.stderr.strip()})"
    from ament_index_python.packages import get_package_prefix
    return get_package_prefix(name)


def demo_verdict(output: str, returncode: int) -> tuple[bool, str]:
    """Whether a demo run passed: exit code 0 and ``samples_recorded_vs_pt_core`` N/N."""
    m = SAMPLES_LINE.search(output)
    if m is None:
        return False, f"exit code {returncode}, no samples_recorded_vs_pt_core line"
    got, want = int(m.group(1)), int(m.group(2))
    line = f"exit code {returncode}, samples_recorded_vs_pt_core {got}/{want}"
    return returncode == 0 and got == want and want > 0, line


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--compose", required=True, help="docker/compose.yaml")
    ap.add_argument("--report", required=True, help="file for the check lines and the metrics")
    ap.add_argument("--install", default=IMAGE_INSTALL, help="colcon install tree")
    ap.add_argument("--example", default="1", help="demo example (default: 1)")
    args = ap.parse_args(argv)
    install = Path(args.install)
    lines: list[str] = []
    failed = False

    t0 = time.monotonic()

    def report(ok: bool, what: str) -> None:
        nonlocal failed, t0
        failed |= not ok
        took, t0 = time.monotonic() - t0, time.monotonic()
        lines.append(f"check: {'PASS' if ok else 'FAIL'}: {what} ({took:.1f} s)")
        print(lines[-1], flush=True)

    bad = import_failures(install)
    report(not bad, "every module of the workspace imports" + "".join(f"\n  {b}" for b in bad))
    prefix = package_prefix("pt_bringup")
    report(prefix == str(install / "pt_bringup"), f"pt_bringup found at {prefix}")
    import yaml
    compose = yaml.safe_load(Path(args.compose).read_text())
    bad = compose_problems(compose, install, shutil.which)
    report(not bad, f"compose.yaml: {len(compose['services'])} services start executables "
           "of the image" + "".join(f"\n  {b}" for b in bad))
    with tempfile.TemporaryDirectory() as tmp:   # the run's bag and plots are not kept
        res = subprocess.run([sys.executable, "-m", "pt_bringup.demo", "--example",
                              args.example, "--out", str(Path(tmp) / "run")],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(res.stdout, flush=True)
    ok, what = demo_verdict(res.stdout, res.returncode)
    report(ok, f"demo --example {args.example}: {what}")
    start = re.search(r"^metric +value$", res.stdout, re.M)
    table = res.stdout[start.start():] if start else res.stdout
    Path(args.report).write_text("\n".join(lines) + "\n\n" + table)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
