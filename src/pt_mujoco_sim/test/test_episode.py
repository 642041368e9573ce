"""The offline lockstep loop of the shipped robot files: the claims of docs/robots.md."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from pt_core.robot import load_robot_file
from pt_mujoco_sim.episode import run_lockstep

CONFIG = Path(__file__).resolve().parents[2] / "pt_bringup" / "config"


def test_arm_with_computed_torque_reaches_both_targets_at_tp():
    robot = load_robot_file(str(CONFIG / "robot_arm_mujoco.yaml"))
    ep = run_lockstep(robot)
    err = ep.error_at(2.0)
    assert max(err.values()) < 1e-10                 # measured 1.3e-11 and 1.0e-11
    assert ep.tripped is None and ep.clamped == {"joint1": 0, "joint2": 0}
    assert np.all(np.abs(ep.command) <= [20.0, 10.0])
    np.testing.assert_array_equal(ep.r[0], [0.8, -0.6])


def test_linearised_pendulum_from_motion_is_stopped_by_the_guard():
    """q' = 2 rad/s: m g l (sin q - q) defeats the law that assumes the linear model; the
    command sits at the 10 N m limit until the guard stops the robot (lockstep).
    """
    robot = load_robot_file(str(CONFIG / "robot_pendulum_mujoco.yaml"))
    robot["sim"]["lockstep"] = True
    rest = run_lockstep(robot)            # from rest the linear model is close enough
    assert rest.tripped is None and abs(rest.q[600, 0]) < 1e-7      # t = tp; measured 1.05e-8
    assert np.max(np.abs(rest.command)) < 4.2                        # measured 4.07 N m
    robot = copy.deepcopy(robot)
    robot["sim"]["qd0"] = [2.0]
    ep = run_lockstep(robot)
    assert ep.tripped is not None and "joint1" in ep.tripped and "saturated" in ep.tripped
    assert np.max(np.abs(ep.command)) == 10.0
    stop = int(np.nonzero(np.abs(ep.command[:, 0]) == 10.0)[0][-1]) + 1
    assert np.all(ep.command[stop:] == 0.0) and stop < ep.t.size - 1
    # with the computed torque of the model instead: converged
    robot["bridge"]["dynamics.model"] = "pendulum"
    for c in robot["controllers"].values():
        c["system.a"] = [0.0, 0.0]
    ep = run_lockstep(robot)
    assert ep.tripped is None and abs(ep.q[np.searchsorted(ep.t, 3.0 - 1e-12), 0]) < 4e-8
