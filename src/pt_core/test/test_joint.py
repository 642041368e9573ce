"""pt_core.joint: one ros2_control joint as the canonical-form state.

References: the joint's equation of motion written out by hand (J q'' = tau for the effort
joint, q' = v for the velocity joint), integer nanosecond arithmetic for the time base, and
forward_command_controller's rule (one finite value per joint, in its order).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pt_core.config import ClosedLoopConfig, build_plant
from pt_core.joint import (BRIDGE, JointMap, JointStateReader, Rejected, build_joint_map,
                           check_robot_loop)
from pt_core.nodes import node_specs, resolve_params
from pt_core.paramfile import load_params_file

ROBOT_FILE = "src/pt_bringup/config/robot_joint_effort.yaml"


def _root():
    from pathlib import Path
    return Path(__file__).resolve().parents[3]


def test_effort_joint_command_is_inertia_times_u_in_the_controllers_joint_order():
    m = JointMap(2, ["shoulder", "elbow", "wrist"], "elbow", inertia=0.37,
                 controller_name="arm_effort_controller")
    assert m.commands_topic == "arm_effort_controller/commands" and m.interface == "effort"
    assert m.command(2.5) == [0.0, 0.37 * 2.5, 0.0]
    assert m.state(0.1, -0.2) == [0.1, -0.2]
    # the plant side inverts it: u = tau / J
    assert m.control([0.0, 0.37 * 2.5, 0.0]) == pytest.approx(2.5, rel=1e-15, abs=0)
    # never NaN / Inf on the wire
    assert m.command(math.nan) == [0.0, 0.0, 0.0] and m.command(1e308 * 10) == [0.0] * 3
    assert JointMap(2, ["j"], "j", 4.0).command(1e308) == [0.0]   # 4e308 overflows: zeros


def test_velocity_joint_command_is_u():
    m = JointMap(1, ["a", "b"], "b", inertia=7.0)
    assert m.interface == "velocity" and m.controller_name == "velocity_controller"
    assert m.command(-0.25) == [0.0, -0.25] and m.control([3.0, -0.25]) == -0.25
    assert m.state(0.5, 99.0) == [0.5]


def test_effort_joint_closed_loop_equals_the_canonical_form():
    """J q'' = tau with tau = J u(q, q') is x1' = x2, x2' = u: the same trajectory as the
    canonical form (solve_ivp both, u = -2 x1 - 3 x2 written out by hand).
    """
    m = JointMap(2, ["j0", "j1"], "j1", inertia=0.8)

    def law(x):
        return -2.0 * x[0] - 3.0 * x[1]

    def robot(t, q):
        tau = m.command(law(m.state(q[0], q[1])))[m.index]
        return [q[1], tau / 0.8]

    def canonical(t, x):
        return [x[1], law(x)]

    a = solve_ivp(robot, (0, 3), [1.0, 0.0], rtol=1e-11, atol=1e-13, dense_output=True)
    b = solve_ivp(canonical, (0, 3), [1.0, 0.0], rtol=1e-11, atol=1e-13, dense_output=True)
    t = np.linspace(0, 3, 31)
    np.testing.assert_allclose(a.sol(t), b.sol(t), rtol=0, atol=1e-9)   # measured 3e-12


def test_forward_command_rules():
    m = JointMap(2, ["a", "b"], "a", 2.0)
    with pytest.raises(Rejected) as e:
        m.control([1.0])
    assert e.value.cause == "length"
    with pytest.raises(Rejected) as e:
        m.control([1.0, 2.0, 3.0])
    assert e.value.cause == "length"
    with pytest.raises(Rejected) as e:
        m.control([1.0, math.nan])   # a NaN for another joint: the whole message goes
    assert e.value.cause == "non_finite"


def test_plant_side_joint_values():
    m2 = JointMap(2, ["a", "b", "c"], "b", 0.5)
    assert m2.joint_values([0.3, -0.1], 2.0, [0.0, 0.0]) == (
        [0.0, 0.3, 0.0], [0.0, -0.1, 0.0], [0.0, 1.0, 0.0])
    m1 = JointMap(1, ["a"], "a")
    pos, vel, eff = m1.joint_values([0.3], 2.0, [-1.5])
    assert pos == [0.3] and vel == [-1.5 * 0.3 + 2.0] and eff == []


def test_reader_time_base_is_exact_and_picks_the_joint_among_others():
    r = JointStateReader(JointMap(2, ["j1"], "j1"))
    start = 1_765_000_000_123_456_789           # a ROS time stamp in 2025, ns
    names = ["gripper", "j1", "base"]
    for k in range(5):
        stamp = start + k * 5_000_000            # 200 Hz
        t, x = r.read(stamp, names, [9.0, 0.1 * k, 8.0], [7.0, -0.2 * k, 6.0])
        assert t == k * 5_000_000 / 1e9 and x == [0.1 * k, -0.2 * k]
    r.reset()
    t, _ = r.read(start + 10**12, names, [0.0] * 3, [0.0] * 3)
    assert t == 0.0                                # a new episode


@pytest.mark.parametrize("stamp,names,pos,vel,cause", [
    (0, ["j1"], [0.0], [0.0], "no_stamp"),
    (2_000, ["j1"], [0.0], [0.0], "time_repeated"),
    (1_500, ["j1"], [0.0], [0.0], "time_backwards"),
    (3_000, ["j2"], [0.0], [0.0], "joint_missing"),
    (3_000, ["j1", "j1"], [0.0, 0.0], [0.0, 0.0], "duplicate_joint"),
    (3_000, ["j1", "j2"], [0.0], [0.0, 0.0], "length"),
    (3_000, ["j1"], [], [0.0], "no_position"),
    (3_000, ["j1"], [0.0], [], "no_velocity"),
    (3_000, ["j1"], [math.nan], [0.0], "non_finite"),
    (3_000, ["j1"], [0.0], [math.inf], "non_finite"),
])
def test_reader_rejects_with_the_cause_and_keeps_its_state(stamp, names, pos, vel, cause):
    r = JointStateReader(JointMap(2, ["j1", "j2"], "j1"))
    r.read(1_000, ["j1"], [0.0], [0.0])
    r.read(2_000, ["j1"], [0.0], [0.0])
    with pytest.raises(Rejected) as e:
        r.read(stamp, names, pos, vel)
    assert e.value.cause == cause
    t, _ = r.read(4_000, ["j1", "j2"], [1.0, math.nan], [2.0, math.nan])   # others unchecked
    assert t == 3e-6


def test_velocity_joint_needs_no_velocity_field():
    r = JointStateReader(JointMap(1, ["j1"], "j1"))
    assert r.read(5, ["j1"], [0.25], []) == (0.0, [0.25])


@pytest.mark.parametrize("kw,rule", [
    (dict(n=3), r"order: a ros2_control joint is n = 1 .* got 3"),
    (dict(joints=[]), r"joints: must be a non-empty list"),
    (dict(joints=["a", "a"], joint="a"), r"joints: names must be unique"),
    (dict(joint="z"), r"joint.name: must be one of joints"),
    (dict(inertia=0.0), r"joint.inertia: must be > 0"),
    (dict(controller_name="9bad"), r"controller_name: must be a ROS name"),
    (dict(controller_name="bad name"), r"controller_name: must be a ROS name"),
])
def test_joint_map_refuses_with_the_rule(kw, rule):
    args = dict(n=2, joints=["a", "b"], joint="a", inertia=1.0, controller_name=None)
    args.update(kw)
    with pytest.raises(ValueError, match=rule):
        JointMap(**args)


def test_bridge_parameters_and_plant_joint_mode_rules():
    p = resolve_params(BRIDGE, {"order": 1})
    assert p["controller_name"] == "velocity_controller" and p["joints"] == ["joint1"]
    assert build_joint_map(p).commands_topic == "velocity_controller/commands"
    with pytest.raises(ValueError, match=r"ros2_control_bridge\.joints: expected string_array"):
        resolve_params(BRIDGE, {"order": 2, "joints": "joint1"})
    assert {s.name for s in node_specs(BRIDGE)} >= {"joints", "joint.name", "joint_timeout"}
    plant = resolve_params("plant", {"order": 2, "interface": "joint"})
    with pytest.raises(ValueError, match="interface: joint needs lockstep: false"):
        build_plant(plant)
    plant = resolve_params("plant", {"order": 3, "interface": "joint", "lockstep": False})
    with pytest.raises(ValueError, match="order: a ros2_control joint"):
        build_plant(plant)


def test_robot_file_is_a_consistent_loop():
    path = str(_root() / ROBOT_FILE)
    cfg = ClosedLoopConfig.from_file(path)
    bridge = resolve_params(BRIDGE, load_params_file(path)[BRIDGE])
    jmap = check_robot_loop(cfg.plant, cfg.controller, bridge)
    assert jmap.joint == "joint1" and jmap.inertia == 0.5 and jmap.joints == ["joint1", "joint2"]
    with pytest.raises(ValueError, match="joint.inertia: must be the same for plant and"):
        check_robot_loop(cfg.plant, cfg.controller, {**bridge, "joint.inertia": 0.6})
