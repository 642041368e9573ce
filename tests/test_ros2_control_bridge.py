"""The ros2_control bridge (issue 11, part 2) as real processes over DDS.

* The bridge alone, fed by the probe as a ``joint_state_broadcaster`` would (extra joints, in
  another order than the controller's), then with a missing joint, a NaN position, a stamp
  going backwards: each dropped with its cause on /diagnostics, the command 0 at once and
  until a valid sample, never NaN; stale input gives command 0; the node stays up.
* The plant's joint mode (a simulated ros2_control robot) <-> bridge <-> controller in real
  time: the joint converges (no timing asserted); malformed commands to the plant are
  dropped and counted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from pt_core.joint import BRIDGE
from pt_ros_common.messages import make_array
from pt_ros_common.qos import COMMAND_QOS, DATA_QOS
from pt_ros_common.testing import derived_params, samples_by_time
from ros_harness import CONFIG, alive, spin_for, wait_diagnostics

ROBOT = CONFIG / "robot_joint_effort.yaml"
J = 0.5                        # joint.inertia of robot_joint_effort.yaml
START_NS = 1_765_000_000_000_000_000


def _joint_state(stamp_ns: int, names, position, velocity) -> JointState:
    msg = JointState(name=list(names), position=[float(v) for v in position],
                     velocity=[float(v) for v in velocity])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    return msg


def _dropped(values: dict[str, str]) -> dict[str, int]:
    return {k[len("dropped."):]: int(v) for k, v in values.items() if k.startswith("dropped.")}


def _bridge_params(ros, **bridge):
    # the controller's joint order differs from the broadcaster's: [joint2, joint1]
    values = {"joints": ["joint2", "joint1"], "joint_timeout": 3.0, "control_timeout": 3.0}
    values.update(bridge)
    return derived_params(ROBOT, ros.tmp / "bridge.yaml", **{BRIDGE: values})


def test_bridge_maps_the_joint_and_drops_bad_joint_states_with_command_zero(ros):
    """One bridge process fed by this test: joint mapping, bad joint samples (command 0),
    a control for an unknown time, a NaN control (dropped, never sent), a control beyond
    ``joint.effort_limit`` (clamped, counted), one beyond ``divergence.command_ratio`` x the
    limit (the guard: every command 0 and ERROR naming the joint until ~/reset), and the
    watchdog.
    """
    limit = 5.0
    params = _bridge_params(ros, **{"joint.effort_limit": [limit]})
    state = ros.collect("state")
    commands = ros.collect("effort_controller/commands")
    status = ros.collect(f"/{BRIDGE}/status")
    diag = ros.collect("/diagnostics", DiagnosticArray)
    proc = ros.start("pt_ros2_control_bridge", "bridge_node", params)
    ros.wait_matched([state.sub, commands.sub, status.sub, diag.sub])
    js = ros.node.create_publisher(JointState, "joint_states", COMMAND_QOS)
    ctl = ros.node.create_publisher(Float64MultiArray, "control", DATA_QOS)
    ros.spin_until(lambda: js.get_subscription_count() > 0 and ctl.get_subscription_count() > 0,
                   30.0, "the bridge's inputs to match")
    spin_for(ros, 1.0)
    names = ["gripper", "joint1", "joint2"]   # the broadcaster's order, one joint more

    def sample(k, pos, vel, names=names):
        """Joint sample k at 200 Hz; joint1 carries (pos, vel), the others junk."""
        stamp = START_NS + k * 5_000_000
        js.publish(_joint_state(stamp, names, [9.0, pos, -9.0][:len(names)],
                                [8.0, vel, -8.0][:len(names)]))
        return k * 5_000_000 / 1e9

    def state_at(t):
        ros.spin_until(lambda: any(m.data[0] == t for m in state), 20.0, f"state t = {t}")
        return [m for m in state if m.data[0] == t][-1]

    def command_after(t, u):
        """Publish control (t, u) and return the status the bridge answers with."""
        n = len(status)
        ctl.publish(make_array(t, [u], ["t", "u"]))
        ros.spin_until(lambda: any(m.data[0] == t and m.data[1] == u for m in status[n:]), 20.0,
                       f"the bridge's answer to u = {u} at t = {t}")
        return [m for m in status[n:] if m.data[0] == t and m.data[1] == u][-1]

    # valid samples: the state is joint1's, t from the stamps (t = 0 at the first)
    for k in range(3):
        t = sample(k, 0.1 * (k + 1), -0.2 * (k + 1))
        m = state_at(t)
        assert list(m.data) == [t, 0.1 * (k + 1), -0.2 * (k + 1)]
        assert m.layout.dim[0].label == "t,x1,x2"
    st = command_after(t, 0.6)
    assert list(st.data[1:]) == [0.6, J * 0.6, 0.0]
    ros.spin_until(lambda: any(list(c.data) == [0.0, J * 0.6] for c in commands), 20.0,
                   "the command [0, J u] in the controller's joint order [joint2, joint1]")
    assert all(not c.layout.dim for c in commands)

    # bad samples: each dropped with its cause, command 0 at once and for the next control
    expected = {}
    bad = [("joint_missing", lambda k: sample(k, 0.5, 0.0, names=["gripper", "joint2"])),
           ("non_finite", lambda k: sample(k, math.nan, 0.0)),
           ("time_backwards", lambda k: sample(1, 0.5, 0.0))]
    k = 10
    for cause, send in bad:
        n = len(commands)
        send(k)
        expected[f"joint_states:{cause}"] = 1
        ros.spin_until(lambda: any(list(c.data) == [0.0, 0.0] for c in commands[n:]), 20.0,
                       f"command 0 after {cause}")
        st = command_after(t, 0.7)          # the controller still answers: gated to 0
        assert list(st.data[1:]) == [0.7, 0.0, 1.0], f"after {cause}: {list(st.data)}"
        t = sample(k + 1, 0.3, 0.1)           # a valid sample again: the control passes
        assert list(state_at(t).data) == [t, 0.3, 0.1]
        st = command_after(t, -0.4)
        assert list(st.data[1:]) == [-0.4, J * -0.4, 0.0], f"after {cause}: {list(st.data)}"
        k += 10

    # a control for a sample the bridge has not published: dropped
    ctl.publish(make_array(t + 1.0, [5.0], ["t", "u"]))
    expected["control:unknown_time"] = 1
    # a NaN control: dropped, the command stays what it was (no NaN ever leaves)
    ctl.publish(make_array(t, [math.nan], ["t", "u"]))
    expected["control:non_finite"] = 1
    _, _, v = wait_diagnostics(ros, diag, f"/{BRIDGE}", lambda lvl, msg, v: _dropped(v) == expected,
                               15.0, f"the bridge's diagnostics to count {expected}")
    print(f"\nbridge dropped: {_dropped(v)}")
    assert v["clamped.joint1"] == "0" and v["guard"] == "ok"

    # beyond the limit: J u = 10 sent as 5, counted
    t = sample(k, 0.2, 0.0)
    state_at(t)
    st = command_after(t, 2 * limit / J)
    assert list(st.data[1:]) == [2 * limit / J, limit, 0.0], list(st.data)
    ros.spin_until(lambda: any(list(c.data) == [0.0, limit] for c in commands), 20.0,
                   "the command clamped to the limit")
    # beyond 100 x the limit: the guard trips, every command 0, latched
    t = sample(k + 1, 0.2, 0.0)
    state_at(t)
    st = command_after(t, 1e12)
    assert list(st.data[1:]) == [1e12, 0.0, 1.0], list(st.data)
    lvl, msg, v = wait_diagnostics(ros, diag, f"/{BRIDGE}",
                                   lambda lvl, msg, v: v.get("guard", "ok") != "ok", 15.0,
                                   "the guard on /diagnostics")
    assert lvl == DiagnosticStatus.ERROR[0] and "joint1" in v["guard"], (lvl, msg, v)
    assert v["clamped.joint1"] == "1", v
    t = sample(k + 2, 0.2, 0.0)
    state_at(t)
    st = command_after(t, 0.6)
    assert list(st.data[1:]) == [0.6, 0.0, 1.0], f"the guard released by itself: {st.data}"
    # ~/reset releases it: the next joint sample is t = 0 and the control passes again
    ros.call_trigger(f"/{BRIDGE}/reset")
    n = len(state)
    sample(k + 3, 0.1, 0.0)
    ros.spin_until(lambda: any(m.data[0] == 0.0 for m in state[n:]), 20.0, "the new t = 0")
    assert [list(m.data) for m in state[n:]] == [[0.0, 0.1, 0.0]]
    st = command_after(0.0, 0.6)
    assert list(st.data[1:]) == [0.6, J * 0.6, 0.0], list(st.data)

    # no joint sample for > joint_timeout (3 s): command 0 from the watchdog, stale_joint
    n = len(commands)
    wait_diagnostics(ros, diag, f"/{BRIDGE}",
                     lambda lvl, msg, v: int(v.get("events.stale_joint", 0)) >= 1, 20.0,
                     "events.stale_joint")
    ros.spin_until(lambda: any(list(c.data) == [0.0, 0.0] for c in commands[n:]), 10.0,
                   "the watchdog's command 0")
    every = np.array([list(c.data) for c in commands])
    assert every.shape[1] == 2 and np.all(np.isfinite(every))
    assert set(every[:, 0]) == {0.0}          # joint2 is never commanded
    assert proc.poll() is None and alive(ros) == ["bridge_node"]


#: The loop's variants: the shipped effort joint (n = 2), and a velocity joint (n = 1).
VARIANTS = {
    "effort": ({"plant": {"autostart": False}}, "effort_controller"),
    "velocity": ({"/**": {"order": 1, "system.a": [0.0], "system.c": [1.0]},
                  "plant": {"autostart": False, "x0": [1.0],
                            "controller_name": "velocity_controller"},
                  BRIDGE: {"controller_name": "velocity_controller"},
                  "controller": {"ntv.k": 3.0}}, "velocity_controller"),
}


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_plant_joint_mode_bridge_and_controller_converge_in_real_time(ros, variant):
    changes, controller_name = VARIANTS[variant]
    params = derived_params(ROBOT, ros.tmp / "robot.yaml", **changes)
    state = ros.collect("state")
    joints = ros.collect("joint_states", JointState)
    commands = ros.collect(f"{controller_name}/commands")
    status = ros.collect("/plant/status")
    diag = ros.collect("/diagnostics", DiagnosticArray)
    ros.start("pt_controller", "controller_node", params)
    ros.start("pt_ros2_control_bridge", "bridge_node", params)
    ros.start("pt_plant_sim", "plant_node", params)
    ros.wait_matched([state.sub, joints.sub, commands.sub, status.sub, diag.sub])
    ros.call_trigger("/plant/reset")
    ros.spin_until(lambda: len(status) and status[-1].data[2] == 1.0, 90.0,
                   "the real-time episode to end")
    spin_for(ros, 2.0)     # the last samples through bridge and probe (the plant is silent)
    t, x = samples_by_time(state)
    norm = np.linalg.norm(x, axis=1)
    final = norm[-1]
    # the joint's own report agrees with the bridge's state (the same samples)
    last = joints[-1]
    i = list(last.name).index("joint1")
    assert list(last.name) == ["joint1", "joint2"] and last.position[1] == 0.0
    q = np.array([[m.position[i], m.velocity[i]] for m in joints[:]])
    assert np.all(np.isfinite(q)) and len(last.effort) == (2 if variant == "effort" else 0)
    every = np.array([list(c.data) for c in commands])
    assert np.all(np.isfinite(every)) and set(every[:, 1]) == {0.0}
    print(f"\nrobot loop ({variant}): {len(t)} states over t = [{t[0]}, {t[-1]}] s, "
          f"||x|| {norm[0]:.3g} -> {final:.3g}, max |command| = "
          f"{np.max(np.abs(every[:, 0])):.3g}")
    assert t[0] == 0.0 and norm[0] > 0.9
    # wall-clock timing and 1-2 periods of delay through three processes: the final norm
    # depends on the load (measured 5e-9 to 8e-7 with other test suites running; 6.5e-9 and
    # 0.13 with three CPU-bound processes more on the 2 cores, 25 % of the states lost):
    # converged, not exact; the bound of test_closed_loop's real-time test
    assert t[-1] > 5.5 and final < 0.2 * norm[0]
    _, _, d = wait_diagnostics(ros, diag, "/plant", lambda lvl, msg, v: v.get("done") == "True",
                               10.0, "the plant's diagnostics after the episode")
    assert int(d["commands_received"]) > 100 and not _dropped(d)
    assert alive(ros) == ["controller_node", "bridge_node", "plant_node"]


def test_plant_joint_mode_drops_commands_a_forward_controller_rejects(ros):
    params = derived_params(ROBOT, ros.tmp / "robot.yaml", plant={"duration": 0.0})
    joints = ros.collect("joint_states", JointState)
    diag = ros.collect("/diagnostics", DiagnosticArray)
    ros.start("pt_plant_sim", "plant_node", params)
    cmd = ros.node.create_publisher(Float64MultiArray, "effort_controller/commands", COMMAND_QOS)
    ros.spin_until(lambda: cmd.get_subscription_count() > 0, 30.0, "the plant's commands input")
    ros.wait_matched([joints.sub, diag.sub])
    cmd.publish(Float64MultiArray(data=[1.0]))                  # one value for two joints
    cmd.publish(Float64MultiArray(data=[1.0, 2.0, 3.0]))
    cmd.publish(Float64MultiArray(data=[math.nan, 0.0]))
    cmd.publish(Float64MultiArray(data=[J * 2.0, 0.0]))         # valid: u = 2 held
    want = {"commands:length": 2, "commands:non_finite": 1}
    _, _, v = wait_diagnostics(ros, diag, "/plant",
                               lambda lvl, msg, v: _dropped(v) == want
                               and v.get("command_u") == "2.0", 20.0, f"plant to count {want}")
    # u = 2 held: q'' = 2, so q' grows by 2 dt per sample (RK4 is exact for it).  Judged on
    # the samples that carry the held effort: this process may take the diagnostics before
    # a backlog of older joint samples (two loaded runs saw the last 20 with q' = 0)
    def held():
        return [m for m in joints if m.effort[0] == J * 2.0]

    ros.spin_until(lambda: len(held()) > 25, 20.0, "joint samples with J u = 2 held")
    v = np.array([m.velocity[0] for m in held()[-20:]])
    np.testing.assert_allclose(np.diff(v), 2.0 / 200.0, rtol=0, atol=1e-12)
    assert all(m.position[1] == 0.0 and m.effort[1] == 0.0 for m in held())
    assert alive(ros) == ["plant_node"]


# -- ros2 launch pt_bringup pt_control.launch.py robot:=true (the real CLI, tests/cli_harness) --
def test_ros2_launch_robot_runs_the_ros2_control_loop(cli):
    """The shipped robot file with the plant's ``autostart: false``: the episode starts with
    ``~/reset`` once this process's subscriptions are matched, so the first state is t = 0.
    """
    from cli_harness import assert_clean, started_pids, wait_status
    params = derived_params(ROBOT, cli.ros.tmp / "robot.yaml", plant={"autostart": False})
    state = cli.ros.collect("state")
    status = cli.ros.collect("/plant/status")
    p = cli.launch("robot:=true", f"config:={params}")
    cli.ros.wait_matched([state.sub, status.sub])
    cli.ros.call_trigger("/plant/reset")
    wait_status(cli.ros, status, lambda d: d[2] == 1.0, 180.0, "the robot episode to end")
    spin_for(cli.ros, 2.0)
    rc, _ = cli.interrupt(p)
    out = cli.output(p)
    assert rc == 0, out[-4000:]
    assert_clean(out, "ros2 launch robot:=true")
    assert len(started_pids(out)) == 4      # controller, bridge, plant, lifecycle manager
    assert "bridge_node" in out and "observer_node" not in out
    t, x = samples_by_time(state)
    norm = np.linalg.norm(x, axis=1)
    print(f"\nros2 launch robot:=true: {len(t)} states, ||x|| {norm[0]:.3g} -> {norm[-1]:.3g}")
    # as the DDS test above: real time, converged, not exact (measured 4e-9 here)
    assert t[0] == 0.0 and t[-1] > 5.5 and norm[0] > 0.9 and norm[-1] < 0.2 * norm[0]


def test_ros2_launch_robot_refuses_an_example_and_a_loop_that_does_not_fit(cli):
    p = cli.launch("robot:=true", "example:=3")
    assert p.wait(60) != 0 and "not example:=3" in cli.output(p)
    p = cli.launch("robot:=true", "config:=example3_smc_tp2", name="launch2")
    assert p.wait(60) != 0
    out = cli.output(p)
    assert "plant.interface: must be joint" in out and "process started" not in out, out[-3000:]
