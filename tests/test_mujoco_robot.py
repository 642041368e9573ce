"""MuJoCo robots through ros2_control, as real processes over DDS.

``mujoco_sim_node`` (pt_mujoco_sim: the pendulum and the two-link arm of MuJoCo) <->
``bridge_node`` <-> one ``controller_node`` per joint (``/joint1/controller``, ...):

* lockstep, the arm with computed torque (``dynamics.model``), from rest and from motion:
  every joint sample, state and command equal to ``pt_mujoco_sim.episode.run_lockstep``
  of the same file (bit for bit), |e| at tp per joint within the bound;
* lockstep, the arm without a model (J u, gravity unmodelled): never a command beyond the
  limits, the guard or convergence;
* real time, the pendulum at 200 Hz, from rest with computed torque (converges) and
  linearised from 2 rad/s (converges or stops by the guard; never beyond the limit);
* a setpoint changed at run time for one joint (``reference.setpoint`` of
  ``/joint2/controller``).

Measured |e| are printed (``pytest -s``) and written beside each bound.
"""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState

from pt_core.joint import BRIDGE
from pt_core.robot import SIM, load_robot_file
from pt_mujoco_sim.episode import run_lockstep
from ros_harness import CONFIG, alive, derived_params, samples_by_time, wait_diagnostics

ARM = CONFIG / "robot_arm_mujoco.yaml"
PENDULUM = CONFIG / "robot_pendulum_mujoco.yaml"


def start_robot(ros, params):
    """Start simulator, bridge and one controller per joint of ``params``; the loaded file."""
    robot = load_robot_file(str(params))
    chains = robot["chains"]
    for name in ([] if chains.single else chains.names):
        ros.start("pt_controller", "controller_node", params, ("-r", f"__ns:=/{name}"),
                  name=f"controller_{name}")
    if chains.single:
        ros.start("pt_controller", "controller_node", params)
    ros.start("pt_ros2_control_bridge", "bridge_node", params)
    ros.start("pt_mujoco_sim", "mujoco_sim_node", params)
    return robot


def state_topics(robot) -> list[str]:
    ch = robot["chains"]
    return ["state"] if ch.single else [f"{j}/state" for j in ch.names]


def run_episode(ros, params, timeout=120.0):
    """One episode: ``(robot, {chain: (t, x)}, joint_states, commands, sim status)``."""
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
    last_t = status[-1].data[0]
    ros.spin_until(lambda: all(len(b) and b[-1].data[0] == last_t for b in states.values()),
                   20.0, "the last sample through the bridge")
    return robot, {k: samples_by_time(b) for k, b in states.items()}, js, commands, status


def _commands(box) -> np.ndarray:
    return np.array([list(m.data) for m in box])


# -- lockstep: the arm with computed torque, bit for bit against the offline loop ---------------
#: The largest |e| at tp of the joints (lockstep, computed torque, 200 Hz, tp = 2 s); measured
#: 1.3e-11 (joint1; joint2 1.0e-11) from rest, 4.0e-11 (joint2; joint1 1.2e-12) from 2 rad/s
ARM_BOUND = 1e-10


@pytest.mark.parametrize("start", ["rest", "motion"])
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
