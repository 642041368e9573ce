# Golden parameter file of tests/data/golden_robot_arm_mujoco/ (tools/make_golden_bags.py):
# the nodes of that recording ran with exactly this file.
# the two-link MuJoCo arm with computed torque, both joints to their setpoints in tp = 2 s, lockstep at 200 Hz for 3 s; every 2nd sample of each joint's state and control kept (the laws are memoryless within a segment).
# Verbatim copy of src/pt_bringup/config/robot_arm_mujoco.yaml.
# The two-link arm of pt_mujoco_sim (MuJoCo, gravity, damping) as a ros2_control robot
# (docs/robots.md): joint_states and effort_controller/commands, both joints driven, each by
# its own controller (/joint1/controller, /joint2/controller: Theorem 1's law, n = 2, k = 6)
# from rest at q = 0 to its own setpoint in tp = 2 s.  The bridge sends the computed torque
# tau = M(q) u + c(q, q') of the arm's model (dynamics.model), so each joint is the double
# integrator (system.a = 0), limited to the model's actuator ranges (20 and 10 N m).
# Lockstep at 200 Hz: deterministic, the same as pt_mujoco_sim.episode.run_lockstep.
#   ros2 launch pt_bringup pt_control.launch.py robot:=mujoco model:=two_link_arm
# On a real arm: keep the bridge and controller sections (joints, controller_name and
# dynamics.model the robot's), set lockstep: false and guard.freeze_before: 0.3 (real time:
# one to two periods of delay), leave out the mujoco_sim section.
/**:
  ros__parameters:
    order: 2
    system.a: [0.0, 0.0]
    system.c: [1.0, 0.0]
    rate_hz: 200.0
    lockstep: true
/**/mujoco_sim:
  ros__parameters:
    model: two_link_arm
    joints: [joint1, joint2]
    controller_name: effort_controller
    q0: [0.0, 0.0]
    qd0: [0.0, 0.0]
    substeps: 5
    duration: 3.0
/**/ros2_control_bridge:
  ros__parameters:
    joints: [joint1, joint2]
    controlled_joints: [joint1, joint2]
    controller_name: effort_controller
    dynamics.model: two_link_arm
    joint_timeout: 0.5
    control_timeout: 0.5
/**/controller:
  ros__parameters:
    law: ntv
    feedback: state
    tp: 2.0
    ntv.r: 1
    ntv.k: 6.0
    ntv.k_post: 1.0
    guard.freeze_before: 0.05
/**/joint1/controller:
  ros__parameters:
    reference.setpoint: 0.8
/**/joint2/controller:
  ros__parameters:
    reference.setpoint: -0.6
