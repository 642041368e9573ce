"""Several runs on one machine: each on a graph of its own, or a loud failure, never a quiet
wrong result (the demo, ``python -m pt_bringup.demo``, as ``make demo`` runs it).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from pt_ros_common.domain import reserve_domain
from pt_ros_common.testing import derived_params
from ros_harness import CONFIG, default_signals

#: The checks the demo names when it fails (pt_bringup/demo.py).
LOUD = ("demo: failed:",)


def _short_example1(tmp: Path) -> Path:
    return derived_params(CONFIG / "example1_ntv.yaml", tmp / "short.yaml",
                          plant={"duration": 2.0}, controller={"tp": 1.5})


def _start_demo(tmp: Path, params: Path, name: str, env: dict) -> subprocess.Popen:
    log = open(tmp / f"{name}.log", "w")
    return subprocess.Popen([sys.executable, "-m", "pt_bringup.demo", "--params-file",
                             str(params), "--out", str(tmp / name)], env=env, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True,
                            preexec_fn=default_signals)


def _finish(procs: dict, tmp: Path, timeout: float = 420.0) -> dict:
    """``{name: (exit code, output)}``; a demo still running after ``timeout`` is ended."""
    out = {}
    for name, p in procs.items():
        try:
            rc = p.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(10)
            rc = None
        out[name] = (rc, (tmp / f"{name}.log").read_text())
    return out


def _exact(tmp: Path, name: str) -> tuple[bool, dict]:
    metrics = json.loads((tmp / name / "metrics.json").read_text())
    got, want = metrics["samples_recorded_vs_pt_core"].split("/")
    return got == want and metrics["max_rel_diff_u_vs_pt_core"] == 0.0, metrics


def test_four_demos_at_once_each_on_a_domain_of_its_own(tmp_path):
    params = _short_example1(tmp_path)
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    procs = {f"demo{i}": _start_demo(tmp_path, params, f"demo{i}", env) for i in range(4)}
    results = _finish(procs, tmp_path)
    domains = set()
    for name, (rc, text) in results.items():
        assert rc == 0, f"{name} exited {rc}:\n{text[-3000:]}"
        ok, metrics = _exact(tmp_path, name)
        assert ok, f"{name}: {metrics}"
        domains |= {line.split("ROS_DOMAIN_ID=")[1].split(",")[0]
                    for line in text.splitlines() if "ROS_DOMAIN_ID=" in line}
    assert len(domains) == 4, domains   # four graphs, four domains


def test_two_demos_forced_onto_one_domain_succeed_exactly_or_fail_loudly(tmp_path):
    params = _short_example1(tmp_path)
    with reserve_domain() as shared:   # a domain nobody else uses, given to both on purpose
        env = dict(os.environ, ROS_DOMAIN_ID=str(shared.domain))
        procs = {f"demo{i}": _start_demo(tmp_path, params, f"demo{i}", env) for i in range(2)}
        results = _finish(procs, tmp_path)
    verdicts = []
    for name, (rc, text) in results.items():
        assert rc is not None, f"{name} never ended:\n{text[-3000:]}"
        assert "is reserved by another pt_control process" in text   # the user was warned
        if rc == 0:
            ok, metrics = _exact(tmp_path, name)
            assert ok, f"{name} exited 0 with a wrong run: {metrics}\n{text[-3000:]}"
            verdicts.append("exact")
        else:
            assert any(w in text for w in LOUD), f"{name} exited {rc} silently:\n{text[-3000:]}"
            verdicts.append(text.split("demo: failed:")[1].splitlines()[0].strip())
    print(f"\ntwo demos on one domain: {verdicts}")
