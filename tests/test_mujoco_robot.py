"""MuJoCo robots through ros2_control, as real processes over DDS.

``mujoco_sim_node`` (pt_mujoco_sim: the pendulum and the two-link arm of MuJoCo) <->
``bridge_node`` <-> one ``controller_node`` per joint (``/joint1/controller``, ...):

* lockstep, the arm with computed torque (``dynamics.model``), from rest and from motion:
  every joint sample, state and command equal to ``pt_mujoco_sim.episode.run_lockstep``
  of the same file (bit for bit), |e| at tp per joint within the bound;
* lockstep, the arm without a model (J u, gravity unmodelled): never a command beyond the
  limits, the guard or convergence;
* real time at 200 Hz: the arm with computed torque from rest (converges), the pendulum
  linearised from 2 rad/s (converges or stops by the guard; never beyond the limit);
* a setpoint changed at run time for one joint (``reference.setpoint`` of
  ``/joint2/controller``).

Measured |e| are printed (``pytest -s``) and written beside each bound.
"""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState

from pt_core.joint import BRIDGE
from pt_core.robot import SIM, load_robot_file
from pt_mujoco_sim.episode import run_lockstep
from pt_ros_common.testing import derived_params, samples_by_time
from ros_harness import CONFIG, alive, start_robot, wait_diagnostics

ARM = CONFIG / "robot_arm_mujoco.yaml"
PENDULUM = CONFIG / "robot_pendulum_mujoco.yaml"


def state_topics(robot) -> list[str]:
    ch = robot["chains"]
    return ["state"] if ch.single else [f"{j}/state" for j in ch.names]


def run_episode(ros, params, timeout=120.0):
    """One episode: ``(robot, {chain: (t, x)}, joint_states, commands, sim status)``.

    The bridge's t = 0 is the first joint sample it takes.  In lockstep that is the
    simulator's first (it waits), so the last state has the simulator's last t; in real time
    the bridge keeps the newest joint samples only and, slow to start on a loaded machine,
    may begin a few samples later (seen in CI), so the episode's end is when no state comes
    for a second after the simulator's last sample.
    """
    robot = load_robot_file(str(params))
    states = {t: ros.collect(t) for t in state_topics(robot)}
    js = ros.collect("joint_states", JointState)
    commands = ros.collect(f"{robot['bridge']['controller_name']}/commands")
    status = ros.collect(f"/{SIM}/status")
    start_robot(ros, params)
    ros.wait_matched([b.sub for b in states.values()] + [js.sub, commands.sub, status.sub])
    ros.call_trigger(f"/{SIM}/reset")
    ros.spin_until(lambda: len(status) and status[-1].data[2] == 1.0, timeout,
                   "the episode to end")
    if robot["sim"]["lockstep"]:
        last_t = status[-1].data[0]
        ros.spin_until(lambda: all(len(b) and b[-1].data[0] == last_t for b in states.values()),
                       20.0, "the last sample through the bridge")
    else:
        seen = [sum(map(len, states.values())), time.monotonic()]

        def quiet() -> bool:
            if sum(map(len, states.values())) != seen[0]:
                seen[:] = [sum(map(len, states.values())), time.monotonic()]
            return time.monotonic() - seen[1] > 1.0
        ros.spin_until(quiet, 20.0, "the last samples through the bridge")
    return robot, {k: samples_by_time(b) for k, b in states.items()}, js, commands, status


def _commands(box) -> np.ndarray:
    return np.array([list(m.data) for m in box])


# -- lockstep: the arm with computed torque, bit for bit against the offline loop ---------------
#: The largest |e| at tp of the joints (lockstep, computed torque, 200 Hz, tp = 2 s); measured
#: 1.3e-11 (joint1; joint2 1.0e-11) from rest, 4.0e-11 (joint2; joint1 1.2e-12) from 2 rad/s
ARM_BOUND = 1e-10


# from rest: the demo's and the launch's runs (test_demo_arm_..., test_ros2_launch_mujoco_...)
@pytest.mark.parametrize("start", ["motion"])
def test_lockstep_arm_with_computed_torque_equals_the_offline_loop(ros, start):
    sim = {"autostart": False} | ({} if start == "rest" else {"qd0": [2.0, 2.0]})
    params = derived_params(ARM, ros.tmp / "arm.yaml", **{SIM: sim})
    robot, states, js, commands, _ = run_episode(ros, params)
    ref = run_lockstep(load_robot_file(str(params)))
    for i, name in enumerate(ref.chains):
        t, x = states[f"{name}/state"]
        j = ref.names.index(name)
        np.testing.assert_array_equal(t, ref.t)
        np.testing.assert_array_equal(x, np.column_stack([ref.q[:, j], ref.qd[:, j]]))
    ros.spin_until(lambda: len(commands) >= ref.t.size, 20.0, "the last command")
    cmd = _commands(commands)
    np.testing.assert_array_equal(cmd, ref.command)        # one command per sample, the same
    tp = robot["controllers"]["joint1"]["tp"]
    err = ref.error_at(tp)
    print(f"\nlockstep arm from {start}: |e(tp)| = {err}, max |tau| = "
          f"{np.max(np.abs(cmd), axis=0)}, {len(js)} joint samples")
    assert all(e <= ARM_BOUND for e in err.values()), err
    assert np.all(np.abs(cmd) <= [20.0, 10.0])
    assert alive(ros) == ["controller_node", "controller_node", "bridge_node",
                          "mujoco_sim_node"]


def test_lockstep_arm_without_a_model_never_commands_beyond_the_limits(ros):
    """J u with the arm's inertias at q = 0 and gravity unmodelled (system.a = 0): the joints
    come close (measured |e(tp)| 1.4e-3 and 9.1e-3), the law's demand near tp is clamped
    (measured 3 and 2 clamps), and no command beyond 20 / 10 N m is ever sent.
    """
    params = derived_params(ARM, ros.tmp / "arm.yaml", **{
        SIM: {"autostart": False},
        BRIDGE: {"dynamics.model": "", "inertias": [0.335, 0.0267],
                 "joint.effort_limit": [20.0, 10.0]}})
    diag = ros.collect("/diagnostics", DiagnosticArray)
    robot, states, _, commands, _ = run_episode(ros, params)
    ref = run_lockstep(load_robot_file(str(params)))
    ros.spin_until(lambda: len(commands) >= ref.t.size, 20.0, "the last command")
    cmd = _commands(commands)
    np.testing.assert_array_equal(cmd, ref.command)
    err = ref.error_at(2.0)
    print(f"\nlockstep arm, J u: |e(tp)| = {err}, clamps {ref.clamped}, guard {ref.tripped}")
    assert np.all(np.abs(cmd) <= [20.0, 10.0]) and np.max(np.abs(cmd[:, 1])) == 10.0
    assert all(e < 0.1 for e in err.values()) and ref.tripped is None
    _, _, v = wait_diagnostics(ros, diag, f"/{BRIDGE}",
                               lambda lvl, msg, v: v.get("t") == str(ref.t[-1]), 20.0,
                               "the bridge's diagnostics after the episode")
    assert {j: int(v[f"clamped.{j}"]) for j in ref.chains} == ref.clamped
    assert sum(ref.clamped.values()) > 0 and v["guard"] == "ok"


def test_a_setpoint_set_at_run_time_moves_one_joint(ros):
    """``reference.setpoint`` of /joint2/controller changed during a lockstep episode (the
    parameter service, as ``ros2 param set``): every sample and command equal to
    ``run_lockstep`` with the change at the sample t_c the controller first answered with it
    (bit for bit); joint2 at the new target tp after the change, joint1 at its own at its tp
    and near it after, disturbed by joint2's new motion through the computed torque held
    over a period (more the later the change: joint2's end of segment falls in joint1's
    hold).  The simulator is held (SIGSTOP) while the parameter service answers; when the
    change lands depends on how late this process sees t = 0.3 s (0.94 s once under load),
    so the episode lasts 4 s and every claim is judged at t_c, for any t_c up to 2 s.
    Measured offline (run_lockstep, t_c from 0.3 to 2 s): |e2(t_c + tp)| <= 5.0e-9,
    |e1(tp)| <= 1.4e-6, max |e1| after tp <= 5.5e-3.
    """
    params = derived_params(ARM, ros.tmp / "arm.yaml", **{SIM: {"autostart": False,
                                                                "duration": 4.0}})
    robot = load_robot_file(str(params))
    states = {j: ros.collect(f"{j}/state") for j in ("joint1", "joint2")}
    status = ros.collect(f"/{SIM}/status")
    commands = ros.collect(f"{robot['bridge']['controller_name']}/commands")
    start_robot(ros, params)
    ros.wait_matched([b.sub for b in states.values()] + [status.sub, commands.sub])
    ros.client(SetParameters, "/joint2/controller/set_parameters")   # ready before the run
    sim = ros.procs[-1]
    ros.call_trigger(f"/{SIM}/reset")
    ros.spin_until(lambda: len(states["joint2"]) and states["joint2"][-1].data[0] >= 0.3,
                   60.0, "t = 0.3 s")
    req = SetParameters.Request(parameters=[Parameter(
        name="reference.setpoint",
        value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.3))])
    os.kill(sim.pid, signal.SIGSTOP)
    try:
        res = ros.call(SetParameters, "/joint2/controller/set_parameters", req)
    finally:
        os.kill(sim.pid, signal.SIGCONT)
    assert res.results[0].successful
    ros.spin_until(lambda: len(status) and status[-1].data[2] == 1.0, 90.0, "the episode")
    ros.spin_until(lambda: all(b[-1].data[0] == 4.0 for b in states.values()), 20.0,
                   "the last sample")
    ros.spin_until(lambda: len(commands) >= 801, 20.0, "the last command")
    cmd = _commands(commands)
    # the sample of the change: the first command unlike the run without it (or the one
    # before, if the new segment's first control happens to equal the old one's)
    base = run_lockstep(robot)
    k0 = int(np.nonzero(np.any(cmd != base.command, axis=1))[0][0])
    runs = {k: run_lockstep(robot, changes={k: {"joint2": {"reference.setpoint": 0.3}}})
            for k in (k0, k0 - 1)}
    k, ref = next(((k, r) for k, r in runs.items() if np.array_equal(r.command, cmd)),
                  (None, None))
    assert ref is not None, f"no offline run with the change at sample {k0} or {k0 - 1} " \
                            "gives the commands of the DDS run"
    for name in ref.chains:
        t, x = samples_by_time(states[name])
        j = ref.names.index(name)
        np.testing.assert_array_equal(t, ref.t)
        np.testing.assert_array_equal(x, np.column_stack([ref.q[:, j], ref.qd[:, j]]))
    tp, t_c = 2.0, float(ref.t[k])
    assert t_c + tp <= ref.t[-1], f"the change came at t = {t_c}: too late to judge joint2"
    j1, j2 = ref.names.index("joint1"), ref.names.index("joint2")
    at = {t: int(np.searchsorted(ref.t, t - 1e-9)) for t in (tp, t_c + tp)}
    e2 = abs(ref.q[at[t_c + tp], j2] - 0.3)
    e1, e1_after = abs(ref.q[at[tp], j1] - 0.8), np.max(np.abs(ref.q[at[tp]:, j1] - 0.8))
    print(f"\nsetpoint of joint2 0.3 from t = {t_c}: |e2(t_c + tp)| = {e2:.2e}, "
          f"|e1(tp)| = {e1:.2e}, max |e1| after tp = {e1_after:.2e}")
    assert e2 < 5e-8 and e1 < 1e-5 and e1_after < 2e-2


# -- real time (200 Hz, wall clock): converged and limited; the accuracy is a benchmark's -------
def _realtime(ros, params):
    diag = ros.collect("/diagnostics", DiagnosticArray)
    robot, states, js, commands, _ = run_episode(ros, params, timeout=60.0)
    t, x = states["state"]
    cmd = _commands(commands)
    return robot, t, x, cmd, diag


def test_realtime_arm_with_computed_torque_converges(ros):
    """Both joints from rest to their targets, tau = M u + c at 200 Hz in real time (|e(tp)|
    per joint is benchmarks/bench_robot.py's figure; asserted here: converged and within the
    limits, as a loaded CI machine holds).
    """
    # real time: mu frozen 0.3 s before tp, as robot_joint_effort.yaml (the loop's delay is one
    # to two periods, more under load; at the lockstep file's 0.05 s a CI-like load of 8
    # diverged it once near tp, |e| 4 rad at t = 3 s)
    params = derived_params(ARM, ros.tmp / "arm.yaml", **{
        "/**": {"lockstep": False}, SIM: {"autostart": False},
        "controller": {"guard.freeze_before": 0.3}})
    robot, states, _, commands, _ = run_episode(ros, params, timeout=60.0)
    cmd = _commands(commands)
    err = {}
    for j, target in (("joint1", 0.8), ("joint2", -0.6)):
        t, x = states[f"{j}/state"]
        k = int(np.searchsorted(t, 2.0 - 1e-9))
        err[j] = (float(abs(x[min(k, t.size - 1), 0] - target)), float(abs(x[-1, 0] - target)))
        assert t[0] == 0.0 and x[0, 0] == 0.0
    print(f"\nreal-time arm, computed torque: |e(tp)|, |e(end)| = {err}, {len(cmd)} commands, "
          f"max |tau| {np.max(np.abs(cmd), axis=0)}")
    assert all(end < 0.05 for _, end in err.values())
    assert np.all(np.isfinite(cmd)) and np.all(np.abs(cmd) <= [20.0, 10.0])


def test_realtime_linearised_pendulum_from_motion_converges_or_stops_by_the_guard(ros):
    """q = 1 rad, q' = 2 rad/s, the linearised model: this law diverged without limits
    (7e4 rad, 2.6e9 N m).  Now: no command beyond the 10 N m limit ever on the commands
    topic, and the guard stops it (measured: command at its limit for 0.5 s, ERROR naming
    joint1, latched) or it converges; the guard's ERROR holds until ~/reset.
    """
    params = derived_params(PENDULUM, ros.tmp / "p.yaml", **{SIM: {"autostart": False,
                                                                   "qd0": [2.0]}})
    robot, t, x, cmd, diag = _realtime(ros, params)
    print(f"\nreal-time linearised pendulum from 2 rad/s: max |command| "
          f"{np.max(np.abs(cmd)):.3g}, q(end) {x[-1, 0]:.3g}")
    assert np.all(np.isfinite(cmd)) and np.all(np.abs(cmd) <= 10.0)
    lvl, msg, v = wait_diagnostics(ros, diag, f"/{BRIDGE}", lambda lvl, msg, v: v.get("t") ==
                                   str(t[-1]), 20.0, "the bridge's diagnostics")
    if v["guard"] == "ok":
        assert abs(x[-1, 0]) < 0.05, "neither converged nor stopped by the guard"
        return
    print(f"guard: {msg}")
    assert lvl == 2 and "joint1" in msg and "divergence guard" in msg
    # latched: after the last command at the limit only zeros, for the rest of the episode
    # (a zero may come before, from a late control in real time)
    last = int(np.nonzero(cmd[:, 0] != 0.0)[0][-1])
    assert abs(cmd[last, 0]) == 10.0 and len(cmd) - last > 100, (last, len(cmd))
    ros.call_trigger(f"/{BRIDGE}/reset")
    wait_diagnostics(ros, diag, f"/{BRIDGE}", lambda lvl, msg, v: v["guard"] == "ok" and
                     lvl != 2, 20.0, "the guard released by ~/reset")


# -- ros2 launch pt_bringup pt_control.launch.py robot:=mujoco (the real CLI, cli_harness) -----
def test_ros2_launch_mujoco_arm_reaches_both_targets_and_takes_a_new_setpoint(cli):
    """The launch brings both joints to their targets at tp (lockstep: measured 1.3e-11 and
    1.0e-11, as the offline loop); ``ros2 param set /joint2/controller reference.setpoint``
    then a new episode (``~/reset`` of bridge and simulator) takes joint2 to the new target.
    The shipped file with the simulator's ``autostart: false``: the episode starts with
    ``~/reset`` once this process's subscriptions are matched (with autostart a loaded run
    matched them after t = tp had gone by, and judged a later sample).
    """
    from cli_harness import assert_clean, started_pids, wait_status
    ros = cli.ros
    params = derived_params(ARM, ros.tmp / "arm.yaml", **{SIM: {"autostart": False}})
    states = {j: ros.collect(f"{j}/state") for j in ("joint1", "joint2")}
    status = ros.collect(f"/{SIM}/status")
    p = cli.launch("robot:=mujoco", f"config:={params}")
    ros.wait_matched([b.sub for b in states.values()] + [status.sub])
    ros.call_trigger(f"/{SIM}/reset")
    wait_status(ros, status, lambda d: d[2] == 1.0, 180.0, "the arm's episode to end")
    ros.spin_until(lambda: all(len(b) and b[-1].data[0] == 3.0 for b in states.values()),
                   20.0, "the last sample")

    def error_at_tp(targets):
        out = {}
        for j, r in targets.items():
            t, x = samples_by_time(states[j])
            np.testing.assert_array_equal(t, np.arange(601) / 200.0, f"{j}: the samples")
            out[j] = float(abs(x[400, 0] - r))
        return out

    err = error_at_tp({"joint1": 0.8, "joint2": -0.6})
    print(f"\nros2 launch robot:=mujoco: |e(tp)| = {err}")
    assert all(e <= ARM_BOUND for e in err.values()), err
    res = cli.run("param", "set", "/joint2/controller", "reference.setpoint", "0.25")
    assert "Set parameter successful" in res.stdout, res.stdout + res.stderr
    for box in states.values():
        box._raw.clear()
        box._cache.clear()
    n = len(status)
    ros.call_trigger(f"/{BRIDGE}/reset")
    ros.call_trigger(f"/{SIM}/reset")
    ros.spin_until(lambda: len(status) > n + 100 and status[-1].data[2] == 1.0, 180.0,
                   "the second episode to end")
    ros.spin_until(lambda: all(len(b) and b[-1].data[0] == 3.0 for b in states.values()),
                   20.0, "the last sample")
    err = error_at_tp({"joint1": 0.8, "joint2": 0.25})
    print(f"after ros2 param set: |e(tp)| = {err}")
    assert all(e <= ARM_BOUND for e in err.values()), err
    rc, _ = cli.interrupt(p)
    out = cli.output(p)
    assert rc == 0, out[-4000:]
    assert_clean(out, "ros2 launch robot:=mujoco")
    assert len(started_pids(out)) == 5      # two controllers, bridge, simulator, manager
    assert "mujoco_sim_node" in out and "plant_node" not in out


def test_ros2_launch_mujoco_refuses_a_file_that_does_not_fit(cli, tmp_path):
    bad = derived_params(ARM, tmp_path / "bad.yaml", **{BRIDGE: {"joints": ["joint2",
                                                                         "joint1"]}})
    p = cli.launch("robot:=mujoco", f"config:={bad}")
    assert p.wait(60) != 0
    out = cli.output(p)
    assert "joints: must be the same for mujoco_sim and ros2_control_bridge" in out, out[-3000:]
    assert "process started" not in out


# -- make demo EXAMPLE=arm ---------------------------------------------------------------------
def _demo(ros, *args):
    import subprocess
    import sys
    return subprocess.run([sys.executable, "-m", "pt_bringup.demo", *args], env=ros.env,
                          capture_output=True, text=True, timeout=300)


def test_demo_arm_reaches_every_target_and_fails_on_a_joint_that_cannot(ros):
    res = _demo(ros, "--example", "arm", "--out", str(ros.tmp / "ok"))
    print(res.stdout[-1500:])
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert "joint1" in res.stdout and "joint2" in res.stdout and "MISSED" not in res.stdout
    assert "equal to the offline loop: True" in res.stdout
    assert (ros.tmp / "ok" / "joints.png").is_file()
    # joint2 limited to 0.5 N m cannot even hold its link against gravity (about 1 N m)
    weak = derived_params(ARM, ros.tmp / "weak.yaml", **{BRIDGE: {"joint.effort_limit":
                                                                  [20.0, 0.5]}})
    res = _demo(ros, "--params-file", str(weak), "--out", str(ros.tmp / "weak"))
    print(res.stdout[-1500:] + res.stderr[-1500:])
    assert res.returncode == 1, res.stdout[-3000:] + res.stderr[-3000:]
    assert "joint2" in res.stdout and "MISSED" in res.stdout
    assert "demo: failed:" in res.stderr and "divergence guard" in res.stderr


# -- the golden bag of the lockstep arm (tests/data, tools/make_golden_bags.py --example arm) --
def test_golden_arm_bag_is_the_offline_loop():
    """Every kept sample of the golden bag equals a fresh offline run of its own file (the
    recording was checked in full when it was made; this checks MuJoCo and the laws still
    give the same numbers: measured identical).
    """
    from golden import ROBOT_GOLDEN, assert_samples_equal, samples_of_bag
    g = ROBOT_GOLDEN["arm"]
    ep = run_lockstep(load_robot_file(str(g.params)))
    for i, name in enumerate(ep.chains):
        j = ep.names.index(name)
        for topic, values in ((f"{name}/state", np.column_stack([ep.q[:, j], ep.qd[:, j]])),
                              (f"{name}/control", ep.u[:, i:i + 1])):
            t, v, labels = samples_of_bag(g.bag, topic)
            assert t.size == 301
            keep = np.isin(ep.t, t)
            assert_samples_equal(t, v, ep.t[keep], values[keep], rtol=1e-12, what=topic,
                                 labels=labels)


def test_golden_arm_bag_replayed_into_fresh_controllers(ros):
    """The recorded state of each joint, sample by sample, into a fresh /jointN/controller:
    each control equals the recorded one (1e-12 relative; measured identical).
    """
    from golden import ROBOT_GOLDEN, assert_samples_equal, samples_of_bag
    from pt_bag.bag_io import iter_raw
    from pt_ros_common.qos import DATA_QOS
    from std_msgs.msg import Float64MultiArray
    g = ROBOT_GOLDEN["arm"]
    joints = ("joint1", "joint2")
    controls = {j: ros.collect(f"/{j}/control") for j in joints}
    for j in joints:
        ros.start("pt_controller", "controller_node", g.params, ("-r", f"__ns:=/{j}"),
                  name=f"controller_{j}")
    pubs = {j: ros.node.create_publisher(Float64MultiArray, f"/{j}/state", DATA_QOS)
            for j in joints}
    ros.wait_matched([b.sub for b in controls.values()])
    ros.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 30.0,
                   "the controllers to subscribe to their states")
    raw = {j: [data for _, _, data in iter_raw(g.bag, [f"{j}/state"])] for j in joints}
    for k in range(len(raw["joint1"])):
        for j in joints:
            pubs[j].publish(raw[j][k])
        ros.spin_until(lambda: all(len(controls[j]) > k for j in joints), 10.0,
                       f"the controls of sample {k}")
    for j in joints:
        rec_t, rec_u, labels = samples_of_bag(g.bag, f"{j}/control")
        t, u = samples_by_time(controls[j])
        assert_samples_equal(rec_t, rec_u, t, u, rtol=1e-12, what=f"{j}/control",
                             labels=labels)
