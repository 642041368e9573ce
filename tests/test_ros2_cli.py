"""The ROS 2 way, for real: ``ros2 launch``, ``ros2 param``, ``ros2 lifecycle``, ``ros2 topic``,
``ros2 node`` and ``ros2 service`` as a Jazzy user types them (docs/usage.md, "The native ROS way").

Every test runs on a domain of its own (the ``ros`` fixture) and ends what it started; the
CLI comes from a Jazzy install or the ros2cli kit (tests/cli_harness.py says what happens
without it).
"""

from __future__ import annotations

import os
import random
import re
import signal
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray

from cli_harness import assert_clean, started_pids, wait_status
from pt_bag.bag_io import read_array
from pt_core.config import ClosedLoopConfig
from pt_core.simulate import simulate_sampled
from pt_ros_common.testing import derived_params
from ros_harness import CONFIG, spin_for, start_process, wait_diagnostics

EXAMPLES = {"1": "example1_ntv", "2": "example2_output_feedback", "3": "example3_smc_tp2"}


def _done(data) -> bool:
    return data[2] == 1.0


def _run_to_end(cli, args, ns: str = "", timeout: float = 180.0):
    """Launch, wait for the end of the episode (the plant's last sample, and the
    controller's answer to it: with an observer that is two hops later), Ctrl-C; returns
    the launch's output.
    """
    status = cli.ros.collect(f"{ns}/plant/status")
    control = cli.ros.collect(f"{ns}/control")
    p = cli.launch(*args)
    wait_status(cli.ros, status, _done, timeout, "the episode to end")
    cli.ros.spin_until(lambda: len(control) and control[-1].data[0] == status[-1].data[0],
                       60.0, "the answer to the last sample")
    rc, took = cli.interrupt(p)
    out = cli.output(p)
    assert rc == 0, out[-4000:]
    assert_clean(out, "ros2 launch")
    return out, status


def _matches_pt_core(bag: Path, params: Path, ns: str = "", changes=None):
    """The bag holds every sample of pt_core's sampled-data run from t = 0, and equal values."""
    cfg = ClosedLoopConfig.from_file(str(params))
    ref = simulate_sampled(cfg, changes=changes)
    st = read_array(bag, f"{ns}/state")
    assert st.t[0] == 0.0, f"the bag's first state sample is at t = {st.t[0]}"
    t, x = st.unique()
    np.testing.assert_array_equal(t, ref.t, err_msg="state: not every sample of the episode")
    np.testing.assert_allclose(x, ref.x, rtol=1e-12, atol=0)
    tu, u = read_array(bag, f"{ns}/control").unique()
    np.testing.assert_array_equal(tu, ref.t, err_msg="control: not every sample")
    np.testing.assert_allclose(u[:, 0], ref.u, rtol=1e-12, atol=1e-300)
    if cfg.uses_observer:
        te, xe = read_array(bag, f"{ns}/state_estimate").unique()
        np.testing.assert_array_equal(te, ref.t)
        np.testing.assert_allclose(xe, ref.xhat, rtol=1e-12, atol=1e-300)
    return cfg, ref, (tu, u[:, 0])


@pytest.mark.parametrize("example", sorted(EXAMPLES))
def test_launch_records_every_sample_and_equals_pt_core(cli, example):
    bag = cli.ros.tmp / "bag"
    _run_to_end(cli, [f"example:={example}", "record:=true", f"bag:={bag}"])
    _matches_pt_core(bag, CONFIG / f"{EXAMPLES[example]}.yaml")


def test_launch_composed_runs_the_loop_in_one_process_and_equals_pt_core(cli):
    """``composed:=true``: plant, observer and controller in one pt_composed process, brought
    up by the lifecycle manager like separate nodes; the recorded bag equals pt_core.
    """
    bag = cli.ros.tmp / "bag"
    params = derived_params(CONFIG / f"{EXAMPLES['2']}.yaml", cli.ros.tmp / "e2.yaml",
                            plant={"duration": 6.5})   # past T = 4 and tp = 6
    out, _ = _run_to_end(cli, [f"config:={params}", "composed:=true", "record:=true",
                               f"bag:={bag}"])
    assert "pt_composed" in out and "plant_node" not in out, out[-3000:]
    _matches_pt_core(bag, params)


def test_launch_under_a_namespace_applies_the_parameter_file(cli):
    bag = cli.ros.tmp / "bag"
    params = derived_params(CONFIG / "example3_smc_tp2.yaml", cli.ros.tmp / "e3.yaml",
                            plant={"duration": 3.0})   # past tp = 2
    _run_to_end(cli, [f"config:={params}", "namespace:=sim", "record:=true", f"bag:={bag}"],
                ns="/sim")
    first = read_array(bag, "/sim/state").data[0]
    assert list(first) == [0.0, 1.0, -1.0]   # t = 0 and x0 of example3_smc_tp2.yaml
    topics = {t.split("/")[1] for t in _bag_topics(bag) if t != "/clock"}
    assert topics == {"sim"}, _bag_topics(bag)
    _matches_pt_core(bag, params, ns="/sim")


def _bag_topics(bag):
    from pt_bag.bag_io import bag_topics
    return sorted(bag_topics(bag))


def _short_example1(ros):
    """Example 1 past tp (3 s, 4001 samples at 1 kHz): the CLI calls mid-episode happen while
    the loop is paused (:func:`_paused`), so the episode need not outlast them.
    """
    return derived_params(CONFIG / "example1_ntv.yaml", ros.tmp / "short.yaml",
                          plant={"duration": 4.0}, controller={"tp": 3.0})


@contextmanager
def _paused(cli, launch, *boxes):
    """The lockstep loop held at one sample (the plant SIGSTOPped; the controller answers
    nothing new) while the body runs CLI calls, which take seconds each on a loaded machine.

    Entered once no message has come on any of ``boxes`` for 0.5 s.  What the probe has
    then is not always all that was sent: a sample the stopped plant must re-send (reliable,
    lost on a loaded machine) comes only after it resumes; so a test bounds what happened
    during the pause by the controller's messages, which keeps running.
    """
    (plant,) = started_pids(cli.output(launch), "plant_node")
    os.kill(plant, signal.SIGSTOP)
    try:
        seen = [sum(map(len, boxes)), time.monotonic()]

        def quiet() -> bool:   # nothing for 0.5 s: what was in flight has arrived
            if sum(map(len, boxes)) != seen[0]:
                seen[:] = [sum(map(len, boxes)), time.monotonic()]
            return time.monotonic() - seen[1] > 0.5
        cli.ros.spin_until(quiet, 30.0, "the paused loop's last messages")
        yield
    finally:
        os.kill(plant, signal.SIGCONT)


def test_param_set_refuses_with_the_rule_and_a_change_acts_at_the_next_sample(cli):
    params = _short_example1(cli.ros)
    bag = cli.ros.tmp / "bag"
    status = cli.ros.collect("/plant/status")
    p = cli.launch(f"config:={params}", "record:=true", f"bag:={bag}")
    control = cli.ros.collect("/control")
    wait_status(cli.ros, status, lambda d: d[0] > 0.5, 120.0, "t = 0.5")
    with _paused(cli, p, status, control):
        before = control[-1].data[0]   # answered with the old k
        res = cli.run("param", "set", "/controller", "ntv.k", "8.0")
        assert res.stdout.strip() == "Set parameter successful", res.stdout + res.stderr
        spin_for(cli.ros, 0.5)
        after = control[-1].data[0]    # the last answer before the loop resumes
    wait_status(cli.ros, status, _done, 180.0, "the episode to end")
    res = cli.run("param", "set", "/controller", "ntv.k", "2.0")
    said = res.stdout + res.stderr   # upstream: the refusal on stderr, and exit code 0
    assert "Setting parameter failed: ntv.k: must be > order n = 3 when r = 1" in said, said
    got = cli.run("param", "get", "/controller", "ntv.k")
    assert "Double value is: 8.0" in got.stdout, got.stdout + got.stderr
    rc, _ = cli.interrupt(p)
    assert rc == 0
    # the recorded controls are pt_core's, with k = 8 from the first sample the controller
    # answered after the change on: after the last answer before it, at the latest the sample
    # after the last answer of the pause (the one the plant waits for then)
    cfg = ClosedLoopConfig.from_file(str(params))
    base = simulate_sampled(cfg)
    tu, u = read_array(bag, "control").unique()
    j = int(np.nonzero(u[:, 0] != base.u)[0][0])
    assert before < tu[j] <= after + 0.001 + 1e-12, (before, tu[j], after)
    _matches_pt_core(bag, params, changes={j: {"controller": {"ntv.k": 8.0}}})


def _fresh(cli, topic: str):
    """A new subscription that has received its first message: it sees what is published
    from now on, no backlog (matched on both sides: under load the writer can match a new
    reader seconds after the reader has matched the writer).
    """
    box = cli.ros.collect(topic)
    cli.ros.spin_until(lambda: len(box) > 0, 60.0, f"a first message on {topic}")
    return box


def test_lifecycle_deactivate_holds_the_plant_activate_resumes_reset_restarts(cli):
    params = _short_example1(cli.ros)
    status = cli.ros.collect("/plant/status")
    p = cli.launch(f"config:={params}")
    wait_status(cli.ros, status, lambda d: d[0] > 0.5, 120.0, "t = 0.5")
    control = _fresh(cli, "/control")
    with _paused(cli, p, status):
        res = cli.run("lifecycle", "set", "/controller", "deactivate")
        assert "Transitioning successful" in res.stdout, res.stdout + res.stderr
        assert "inactive" in cli.run("lifecycle", "get", "/controller").stdout
        cli.ros.spin_until(lambda: len(control) and control[-1].data[1] == 0.0, 10.0,
                           "the deactivation's u = 0")
    held = _fresh(cli, "/plant/status")
    spin_for(cli.ros, 3.0)
    # the plant goes at most one sample past the last control sent (an answer, or the
    # deactivation's u = 0, that reached the stopped plant after it resumed, which a lost and
    # re-sent message can make seconds later), and never further
    t_sent = max(m.data[0] for m in control)
    times = {m.data[0] for m in held}
    assert max(times) <= t_sent + 0.001 + 1e-12 and len(times) <= 2, (
        f"the plant moved on while the controller was inactive: {sorted(times)}, the last "
        f"control sent for t = {t_sent}")
    t_held = max(times)
    # out of order: refused by the CLI with the available transitions; the node lives on
    res = cli.run("lifecycle", "set", "/controller", "deactivate")
    assert res.returncode != 0 and "Unknown transition requested" in res.stderr, res
    resumed = _fresh(cli, "/plant/status")
    res = cli.run("lifecycle", "set", "/controller", "activate")
    assert "Transitioning successful" in res.stdout, res.stdout + res.stderr
    wait_status(cli.ros, resumed, lambda d: d[0] > t_held + 0.1, 60.0, "the plant to resume")
    restarted = _fresh(cli, "/plant/status")
    diag = cli.ros.collect("/diagnostics", DiagnosticArray)
    res = cli.run("service", "call", "/plant/reset", "std_srvs/srv/Trigger")
    assert "success=True" in res.stdout, res.stdout + res.stderr
    # the plant's own 1 Hz report counts the reset, and its samples begin again at t = 0
    wait_diagnostics(cli.ros, diag, "/plant",
                     lambda lvl, msg, v: int(v.get("events.reset", "0")) >= 1, 60.0,
                     "the reset in the plant's diagnostics")
    cli.ros.spin_until(lambda: any(m.data[0] == 0.0 for m in restarted), 60.0,
                       "the new episode's t = 0")
    assert cli.interrupt(p)[0] == 0
    assert_clean(cli.output(p), "ros2 launch")


def test_topic_echo_shows_the_layout_and_node_list_the_launched_nodes(cli):
    # real time at 50 Hz: the loop keeps publishing for a minute at little CPU
    params = derived_params(CONFIG / "example1_ntv.yaml", cli.ros.tmp / "rt.yaml",
                            **{"/**": {"rate_hz": 50.0}}, plant={"duration": 60.0},
                            controller={"tp": 50.0})
    status = cli.ros.collect("/plant/status")
    p = cli.launch(f"config:={params}", "realtime:=true", "record:=true",
                   f"bag:={cli.ros.tmp / 'bag'}")
    wait_status(cli.ros, status, lambda d: d[0] > 0.1, 120.0, "the episode to start")
    echo = cli.run("topic", "echo", "--once", "/state")
    assert "label: t,x1,x2,x3" in echo.stdout, echo.stdout + echo.stderr
    want = ["/controller", "/plant", "/record_node"]   # the lifecycle manager has left

    def ours(listed: str) -> list[str]:
        return sorted(n for n in listed.split() if n != "/test_probe")
    # discovery may need a moment to see every node: longer spin times until it does
    nodes = cli.run("node", "list", until=lambda out: ours(out) == want).stdout
    assert ours(nodes) == want, nodes
    listed = cli.run("param", "list", "/controller").stdout
    assert "ntv.k" in listed and "smc." not in listed and "managed" in listed
    described = cli.run("param", "describe", "/controller", "ntv.k").stdout
    assert "Constraints:" in described or "must be > 0 and <= 1e+06" in described, described
    assert cli.interrupt(p)[0] == 0


def test_ros2_run_with_a_node_scoped_override(cli):
    """``ros2 run ... -p controller:tp:=3.0`` beats the file's controller entry."""
    ros = cli.ros
    proc = start_process(ros, [cli.exe, "run", "pt_controller", "controller_node", "--ros-args",
                               "--params-file", str(CONFIG / "example1_ntv.yaml"),
                               "-p", "controller:tp:=3.0"], "run")
    got = cli.run("param", "get", "/controller", "tp")
    assert "Double value is: 3.0" in got.stdout, got.stdout + got.stderr
    assert "active" in cli.run("lifecycle", "get", "/controller").stdout
    assert ros.stop(proc) == 0
    assert_clean(ros.log(proc), "ros2 run")


def test_realtime_sim_time_and_log_level_arguments(cli):
    params = derived_params(CONFIG / "example1_ntv.yaml", cli.ros.tmp / "rt.yaml",
                            **{"/**": {"rate_hz": 200.0}}, plant={"duration": 2.0},
                            controller={"tp": 1.5, "guard.freeze_before": 0.05})
    out, status = _run_to_end(cli, [f"config:={params}", "realtime:=true", "use_sim_time:=true",
                                    "log_level:=warn"])
    # the nodes log warnings only (the launch's own lines stay INFO)
    assert not re.search(r"\[\w+_node-\d+\] \[INFO\]", out), out[-3000:]
    ks = [m.data[1] for m in status]
    assert ks[-1] == 400.0   # 2 s at 200 Hz, in real time


@pytest.mark.parametrize("args,words", [
    (["example:=9"], ["unknown example '9'"]),
    (["config:=/nonexistent/p.yaml"], ["/nonexistent/p.yaml does not exist"]),
    (["record:=maybe"], ["record:=maybe: must be true or false"]),
])
def test_a_bad_launch_argument_ends_the_launch_at_once(cli, args, words):
    p = cli.launch(*args)
    rc = p.wait(60)
    out = cli.output(p)
    assert rc != 0 and all(w in out for w in words), out[-3000:]
    assert "process started" not in out   # no node was started


def test_a_bad_value_in_the_file_names_the_file_and_the_rule(cli):
    params = derived_params(CONFIG / "example1_ntv.yaml", cli.ros.tmp / "bad.yaml",
                            controller={"ntv.k": 2.0})
    p = cli.launch(f"config:={params}")
    rc = p.wait(60)
    out = cli.output(p)
    assert rc != 0 and "ntv.k: must be > order n = 3" in out and "process started" not in out


def test_a_recorder_that_cannot_start_stops_the_launch(cli):
    bag = cli.ros.tmp / "bag"
    bag.mkdir()
    p = cli.launch("example:=1", "record:=true", f"bag:={bag}")
    rc = p.wait(120)
    out = cli.output(p)
    assert rc != 0, out[-3000:]
    assert "exists already" in out and "record_node could not configure" in out, out[-3000:]
    _all_gone(started_pids(out))


def _alive(pid: int) -> bool:
    """Running (a zombie waiting to be reaped by init does not count)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _all_gone(pids, started: bool = True) -> None:
    """No process the launch started is left (and, with ``started``, it started some)."""
    assert pids or not started, "the launch started no process"
    end = time.monotonic() + 5.0   # a node whose launch ended first stops on its own (pdeathsig)
    while any(_alive(pid) for pid in pids) and time.monotonic() < end:
        time.sleep(0.05)
    left = [pid for pid in pids if _alive(pid)]
    if left:
        cmd = [open(f"/proc/{p}/cmdline").read().replace("\0", " ")[:200] for p in left]
        raise AssertionError(f"processes of the launch still running: {left} {cmd}")


#: CPython's own report of a Ctrl-C that lands in ``ros2 launch`` while it imports a module
#: (a KeyboardInterrupt in importlib's module-lock callback, "Exception ignored"; seen once
#: in CI, the launch then stopped every process cleanly): upstream, taken out of the output
#: before it is searched for crashes; any other traceback still fails
IMPORT_LOCK_INTERRUPT = re.compile(
    r"Exception ignored in: <function _get_module_lock\.<locals>\.cb at 0x[0-9a-f]+>\n"
    r"Traceback \(most recent call last\):\n"
    r'(?:  File "<frozen importlib\._bootstrap>", line \d+, in \w+\n)+'
    r"KeyboardInterrupt: ?\n")


def test_sigint_at_any_moment_ends_everything_cleanly(cli):
    """10 Ctrl-C at random moments, one in each 0.6 s slice of 0-6 s: start-up,
    mid-episode, at tp, after the end.

    The moments count from the launch's first line: before it, ``ros2`` itself is still
    loading its Python modules, and a Ctrl-C there gives upstream ros2cli's
    KeyboardInterrupt traceback (outside this project; the same on a Jazzy install).
    """
    params = derived_params(CONFIG / "example1_ntv.yaml", cli.ros.tmp / "short.yaml",
                            plant={"duration": 3.0}, controller={"tp": 2.0})
    rng = random.Random(20261216)
    took = []
    runs = 10
    for i in range(runs):
        bag = cli.ros.tmp / f"bag{i}"
        p = cli.launch(f"config:={params}", "record:=true", f"bag:={bag}", name=f"launch{i}")
        cli.ros.spin_until(lambda: "[INFO] [launch]" in cli.output(p), 60.0, "ros2 launch")
        time.sleep(rng.uniform(i, i + 1) * 6.0 / runs)   # the 3 s episode ends after 4-5 s
        rc, seconds = cli.interrupt(p)
        took.append(seconds)
        out = cli.output(p)
        assert rc == 0, f"run {i}: exit {rc}\n{out[-4000:]}"
        assert_clean(IMPORT_LOCK_INTERRUPT.sub("", out), f"run {i}")
        _all_gone(started_pids(out), started=False)   # Ctrl-C may come before any start
        if bag.exists():   # the recorder had configured: its bag is closed and readable
            assert (bag / "metadata.yaml").exists(), f"run {i}: the bag was not closed"
            if "/state" in _bag_topics(bag):
                st = read_array(bag, "state")   # empty when the episode had not begun
                assert len(st) == 0 or st.t[0] == 0.0, f"run {i}: a bag without t = 0"
    print(f"\nSIGINT to exit (s): {' '.join(f'{t:.2f}' for t in took)}; median "
          f"{np.median(took):.2f}, max {max(took):.2f}")
    # the 2 s, for the typical exit; a loaded machine stretches a few (measured at
    # load 10 on 2 cores: median 0.69 s, max 3.01 s; unloaded: max 1.35 s)
    assert np.median(took) < 2.0 and max(took) < 15.0
