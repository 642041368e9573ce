"""The MuJoCo robot and its computed torque, against closed forms and MuJoCo itself."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from pt_mujoco_sim.dynamics import InverseDynamics
from pt_mujoco_sim.robot import SHIPPED, Robot, model_path

G = 9.81
#: the pendulum: 1 kg at 0.5 m, the point mass's inertia 4e-6 kg m^2 (pendulum.xml)
M_BOB, L, J = 1.0, 0.5, 0.25 + 4e-6
#: the arm (two_link_arm.xml): masses, link 1's length, centres of mass, rod inertias
M1, M2, L1, LC1, LC2 = 1.0, 0.5, 0.5, 0.25, 0.2
I1, I2 = M1 * 0.5 ** 2 / 12, M2 * 0.4 ** 2 / 12


def test_every_shipped_model_loads_with_its_joints_and_limits():
    for name in SHIPPED:
        assert model_path(name).is_file()
    r = Robot("two_link_arm", ["joint1", "joint2"], 200.0, 5)
    assert r.names == ["joint1", "joint2"] and r.interface == "effort"
    np.testing.assert_array_equal(r.limits, [[-20, 20], [-10, 10]])
    assert r.model.opt.timestep == 1.0 / 1000.0
    assert r.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    # the URDF has no actuators: a motor per joint with the joint's effort limit
    u = Robot("two_link_arm_urdf", ["joint2", "joint1"], 200.0, 5)
    np.testing.assert_array_equal(u.limits, [[-10, 10], [-20, 20]])
    with pytest.raises(ValueError, match="model: no file 'nope.xml'"):
        model_path("nope.xml")
    with pytest.raises(ValueError, match="has no joint 'elbow'"):
        Robot("two_link_arm", ["elbow"], 200.0)


def test_pendulum_without_damping_keeps_its_energy():
    r = Robot("pendulum", ["joint1"], 1000.0, 1)
    r.model.dof_damping[:] = 0.0
    r.reset([1.0], [0.0])

    def energy():
        return 0.5 * J * r.velocities()[0] ** 2 - M_BOB * G * L * math.cos(r.positions()[0])

    e0, worst = energy(), 0.0
    for _ in range(2000):          # 2 s of RK4 at 1 kHz
        r.step()
        worst = max(worst, abs(energy() - e0))
    assert worst < 7e-12 * abs(e0)      # measured 7.1e-13 relative


def test_pendulum_small_angle_period():
    """T = 2 pi sqrt(J / (m g l)) (1 + q0^2 / 16) to second order in the amplitude q0."""
    r = Robot("pendulum", ["joint1"], 1000.0, 1)
    r.model.dof_damping[:] = 0.0
    q0 = 0.01
    r.reset([q0], [0.0])
    q = []
    for _ in range(3000):
        r.step()
        q.append(r.positions()[0])
    q, t = np.array(q), np.arange(1, 3001) / 1000.0
    i = np.nonzero((q[:-1] > 0) & (q[1:] <= 0))[0]
    crossings = t[i] + (t[i + 1] - t[i]) * q[i] / (q[i] - q[i + 1])
    period = np.mean(np.diff(crossings))
    t0 = 2 * math.pi * math.sqrt(J / (M_BOB * G * L))
    assert abs(period - t0 * (1 + q0 ** 2 / 16)) < 4e-9 * t0     # measured 3.9e-10 t0


def _arm_mass_matrix(q2: float) -> np.ndarray:
    c = math.cos(q2)
    m12 = I2 + M2 * (LC2 ** 2 + L1 * LC2 * c)
    return np.array([[I1 + M1 * LC1 ** 2 + I2 + M2 * (L1 ** 2 + LC2 ** 2 + 2 * L1 * LC2 * c), m12],
                     [m12, I2 + M2 * LC2 ** 2]])


@pytest.mark.parametrize("model", ["two_link_arm", "two_link_arm_urdf"])
def test_arm_mass_matrix_and_gravity_in_closed_form(model):
    dyn = InverseDynamics(model, ["joint1", "joint2"])
    rng = np.random.default_rng(7)
    for q in rng.uniform(-math.pi, math.pi, (25, 2)):
        np.testing.assert_allclose(dyn.mass_matrix(q), _arm_mass_matrix(q[1]), rtol=0,
                                   atol=1e-12)                    # measured 3e-14
        # holding torque at rest: minus gravity's (q > 0 turns the links downwards)
        hold = -G * np.array([(M1 * LC1 + M2 * L1) * math.cos(q[0])
                              + M2 * LC2 * math.cos(q[0] + q[1]),
                              M2 * LC2 * math.cos(q[0] + q[1])])
        np.testing.assert_allclose(dyn.torque(q, [0.0, 0.0], [0.0, 0.0]), hold, rtol=0,
                                   atol=1e-12)


def test_computed_torque_gives_the_law_s_acceleration_in_mujoco():
    """tau = M(q) u + c(q, q') applied through the arm's motors: MuJoCo's forward dynamics
    gives q'' = u (damping, Coriolis and gravity cancelled).
    """
    dyn = InverseDynamics("two_link_arm", ["joint1", "joint2"])
    arm = Robot("two_link_arm", ["joint1", "joint2"], 200.0, 5)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, qd, u = rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2), rng.uniform(-5, 5, 2)
        arm.reset(q, qd)
        tau = dyn.torque(q, qd, u)
        assert not any(arm.apply(tau))
        mujoco.mj_forward(arm.model, arm.data)
        np.testing.assert_allclose(arm.data.qacc, u, rtol=0, atol=1e-13)   # measured 1.8e-14


def test_urdf_and_mjcf_arm_move_alike():
    a = Robot("two_link_arm", ["joint1", "joint2"], 200.0, 5)
    b = Robot("two_link_arm_urdf", ["joint1", "joint2"], 200.0, 5)
    for r in (a, b):
        r.reset([0.3, -0.4], [1.0, -2.0])
    rng = np.random.default_rng(11)
    for _ in range(200):            # 1 s, a new command every period
        c = rng.uniform(-5, 5, 2)
        a.apply(c)
        b.apply(c)
        a.step()
        b.step()
        # measured 1.1e-14 and 6.9e-14 (the URDF's inertia is diagonalised in another frame)
        np.testing.assert_allclose(b.positions(), a.positions(), rtol=0, atol=1e-13)
        np.testing.assert_allclose(b.velocities(), a.velocities(), rtol=0, atol=5e-13)


def test_commands_are_clamped_and_counted_and_bad_ones_refused():
    r = Robot("two_link_arm", ["joint2", "joint1"], 200.0, 5)
    assert r.apply([12.0, -25.0]) == [True, True]
    assert r.command() == [10.0, -20.0] and r.clamped == [1, 1]
    assert r.apply([-3.0, 4.0]) == [False, False] and r.clamped == [1, 1]
    r.step()
    assert r.efforts() == [4.0, -3.0]               # joint_states' order: joint1, joint2
    for bad, rule in (([1.0], "1 values for the 2 joints"), ([math.nan, 0.0], "NaN")):
        with pytest.raises(ValueError, match=rule):
            r.apply(bad)
    assert r.command() == [-3.0, 4.0]               # nothing applied
    with pytest.raises(ValueError, match="q0: must have one value per joint"):
        r.reset([0.0])
    r.reset([0.5, 0.25], [1.0, 0.0])
    assert r.positions() == [0.5, 0.25] and r.velocities() == [1.0, 0.0] and r.time == 0.0


def test_a_velocity_servo_is_a_velocity_interface(tmp_path):
    xml = tmp_path / "slider.xml"
    xml.write_text("""<mujoco><option timestep="0.001"/><worldbody><body>
      <joint name="rail" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="2" diaginertia="1 1 1"/></body></worldbody>
      <actuator><velocity joint="rail" kv="400" ctrllimited="true" ctrlrange="-1 1"/>
      </actuator></mujoco>""")
    r = Robot(str(xml), ["rail"], 100.0, 10)
    assert r.interface == "velocity"
    r.apply([0.5])
    for _ in range(100):
        r.step()
    # the servo's first-order lag (time constant m / kv = 5 ms) has settled after 1 s
    assert r.velocities()[0] == pytest.approx(0.5, rel=1e-12)
    with pytest.raises(ValueError, match="computed torque needs effort actuators"):
        InverseDynamics(str(xml), ["rail"])
