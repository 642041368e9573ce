"""pt_core.robot: the chains of a robot, the command limits and the guard, its files."""

from __future__ import annotations

import math

import pytest
import yaml

from pt_core.joint import Rejected
from pt_core.nodes import resolve_params
from pt_core.robot import (Chains, CommandLimits, build_bridge, joint_vector, load_robot_file,
                           node_params)


def test_chains_single_joint_is_today_s_bridge():
    ch = Chains(2, ["joint1", "joint2"], [], "joint1", inertia=0.5)
    assert ch.single and ch.names == ["joint1"] and ch.topic(0, "state") == "state"
    assert ch.command([2.0]) == [1.0, 0.0] and ch.limits == [math.inf, math.inf]


def test_chains_every_joint_has_its_topics_inertia_and_command():
    ch = Chains(2, ["a", "b", "c"], ["c", "a"], "a", inertias=[2.0, 3.0], effort_limit=[5.0])
    assert ch.topic(0, "control") == "c/control" and ch.topic(1, "state") == "a/state"
    assert ch.command([1.0, -1.0]) == [-3.0, 0.0, 2.0]
    assert ch.accelerations([1.0, -1.0], ["a", "b", "c"]) == [-1.0, 0.0, 1.0]
    assert ch.limits == [5.0, 5.0, 5.0]
    for kwargs, rule in (({"controlled": ["a", "a"]}, "unique"),
                         ({"controlled": ["a", "x"]}, "must be one of joints"),
                         ({"inertias": [1.0]}, "inertias: must have one value per joint"),
                         ({"effort_limit": [1.0, 2.0]}, "one per joint \\(3\\)"),
                         ({"effort_limit": [0.0]}, "must be > 0")):
        args = {"controlled": ["a", "b"]} | kwargs
        with pytest.raises(ValueError, match=rule):
            Chains(2, ["a", "b", "c"], args.pop("controlled"), "a", **args)


def test_limits_clamp_count_and_the_guard_latches():
    lim = CommandLimits(["j1", "j2"], [10.0, 5.0], saturated_time=0.05, command_ratio=100.0)
    assert lim.apply(0.0, [3.0, -4.0]) == [3.0, -4.0]
    assert lim.apply(0.01, [12.0, -6.0]) == [10.0, -5.0]
    assert lim.clamped == {"j1": 1, "j2": 1} and lim.tripped is None
    lim.apply(0.02, [3.0, -6.0])       # j1 free again, j2 clamped since t = 0.01
    lim.apply(0.06, [3.0, -6.0])       # 0.05 s: not longer yet
    assert lim.tripped is None
    assert lim.apply(0.07, [3.0, -6.0]) == [0.0, 0.0]
    assert "j2" in lim.tripped and "saturated" in lim.tripped
    assert lim.apply(0.08, [1.0, 1.0]) == [0.0, 0.0]          # latched
    lim.reset()
    assert lim.apply(0.0, [1.0, 1.0]) == [1.0, 1.0]
    assert lim.apply(0.01, [1001.0, 0.0]) == [0.0, 0.0] and "diverging" in lim.tripped
    lim.reset()
    assert lim.apply(0.0, [math.nan, 0.0]) == [0.0, 0.0] and "not finite" in lim.tripped
    off = CommandLimits(["j"], [1.0], saturated_time=0.0, command_ratio=0.0)
    assert off.apply(100.0, [1e9]) == [1.0] and off.tripped is None    # guard off: clamp only


def test_joint_vector_takes_every_joint_or_rejects():
    assert joint_vector(["b", "a"], [2.0, 1.0], ["a", "b"], "position") == [1.0, 2.0]
    for names, values, cause in ((["a"], [1.0], "joint_missing"), (["a", "b"], [1.0], "length"),
                                 (["a", "b"], [], "no_position"),
                                 (["a", "b"], [1.0, math.inf], "non_finite")):
        with pytest.raises(Rejected) as info:
            joint_vector(names, values, ["a", "b"], "position")
        assert info.value.cause == cause


def test_bridge_parameters_build_and_a_model_needs_effort_joints():
    p = resolve_params("ros2_control_bridge", {"order": 2, "joints": ["j1", "j2"],
                                               "controlled_joints": ["j1", "j2"],
                                               "joint.effort_limit": [3.0, 4.0]})
    chains, limits = build_bridge(p)
    assert chains.names == ["j1", "j2"] and limits.limits == [3.0, 4.0]
    p = resolve_params("ros2_control_bridge", {"order": 1, "dynamics.model": "arm.xml"})
    with pytest.raises(ValueError, match="computed torque needs effort joints"):
        build_bridge(p)


def test_node_params_apply_sections_in_file_order_as_rcl():
    """rcl applies every section that matches the node, later ones over earlier ones
    (checked with rclpy 7.1.6: a later ``/**`` beats an earlier ``/**/controller``).
    """
    doc = {"/**": {"ros__parameters": {"a": 1, "b": 1}},
           "/**/controller": {"ros__parameters": {"b": 2, "c": 2}},
           "/joint1/controller": {"ros__parameters": {"c": 3}},
           "/*/plant": {"ros__parameters": {"d": 4}}}
    assert node_params(doc, "/joint1/controller") == {"a": 1, "b": 2, "c": 3}
    assert node_params(doc, "/joint2/controller") == {"a": 1, "b": 2, "c": 2}
    assert node_params(doc, "/controller") == {"a": 1, "b": 2, "c": 2}
    assert node_params(doc, "/x/plant") == {"a": 1, "b": 1, "d": 4}
    assert node_params(doc, "/plant") == {"a": 1, "b": 1}
    late = {"/**/controller": {"ros__parameters": {"b": 2}}, "/**": {"ros__parameters": {"b": 1}}}
    assert node_params(late, "/c/controller") == {"b": 1}


def _robot_file(tmp_path, **changes):
    doc = {"/**": {"ros__parameters": {"order": 2, "rate_hz": 200.0, "lockstep": True}},
           "/**/mujoco_sim": {"ros__parameters": {"joints": ["joint1", "joint2"]}},
           "/**/ros2_control_bridge": {"ros__parameters": {
               "joints": ["joint1", "joint2"], "controlled_joints": ["joint1", "joint2"],
               "controller_name": "effort_controller"}},
           "/**/controller": {"ros__parameters": {"tp": 2.0}},
           "/joint2/controller": {"ros__parameters": {"reference.setpoint": 0.5}}}
    for key, values in changes.items():
        doc.setdefault(key, {"ros__parameters": {}})["ros__parameters"].update(values)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(doc))
    return str(path)


def test_a_robot_file_gives_one_controller_per_joint_and_is_checked(tmp_path):
    robot = load_robot_file(_robot_file(tmp_path))
    c = robot["controllers"]
    assert sorted(c) == ["joint1", "joint2"]
    assert c["joint1"]["tp"] == c["joint2"]["tp"] == 2.0
    assert c["joint1"]["reference.setpoint"] != 0.5 and c["joint2"]["reference.setpoint"] == 0.5
    for changes, rule in (
            ({"/**/mujoco_sim": {"joints": ["joint2", "joint1"]}},
             "joints: must be the same for mujoco_sim and ros2_control_bridge"),
            ({"/joint1/controller": {"rate_hz": 100.0}},
             "rate_hz: must be the same for joint1/controller"),
            ({"/joint2/controller": {"feedback": "state_estimate"}},
             "joint2/controller.feedback: must be state"),
            ({"/joint1/controller": {"ntv.k": 1.0}}, "joint1/controller: ntv.k"),
            ({"/**/ros2_control_bridge": {"dynamics.model": "two_link_arm"},
              "/joint2/controller": {"system.a": [-1.0, 0.0]}},
             "joint2/controller.system.a: must be zeros with the computed torque"),
            ({"/**/ros2_control_bridge": {"controlled_joints": ["joint3"]}},
             "controlled_joints: .*joint3")):
        with pytest.raises(ValueError, match=rule):
            load_robot_file(_robot_file(tmp_path, **changes))
