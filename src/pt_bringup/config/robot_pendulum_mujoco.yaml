# The pendulum of pt_mujoco_sim (MuJoCo: 1 kg at 0.5 m, gravity, damping 0.05 N m s) as a
# ros2_control robot of one joint (docs/robots.md), driven in real time at 200 Hz by
# Theorem 1's law (n = 2, k = 6) from q = 1 rad at rest to the bottom in tp = 3 s.  Without a
# robot model the bridge sends tau = J u, and the law cancels gravity as its linearisation
# system.a = [-m g l / J, -b / J] (J = m l^2 + 4e-6 = 0.250004 kg m^2); the rest, m g l
# (sin q - q), it does not know.  Every command is limited to the motor's 10 N m
# (joint.effort_limit) and the divergence guard stops the robot when the law runs away.
# With dynamics.model: pendulum (and system.a: [0.0, 0.0]) the bridge sends the computed
# torque instead.
/**:
  ros__parameters:
    order: 2
    system.a: [-19.61968608502264, -0.1999968000511992]
    system.c: [1.0, 0.0]
    rate_hz: 200.0
    lockstep: false
/**/mujoco_sim:
  ros__parameters:
    model: pendulum
    joints: [joint1]
    controller_name: effort_controller
    q0: [1.0]
    qd0: [0.0]
    substeps: 5
    duration: 5.0
/**/ros2_control_bridge:
  ros__parameters:
    joints: [joint1]
    joint.name: joint1
    joint.inertia: 0.250004
    joint.effort_limit: [10.0]
    controller_name: effort_controller
    joint_timeout: 0.1
    control_timeout: 0.1
/**/controller:
  ros__parameters:
    law: ntv
    feedback: state
    tp: 3.0
    ntv.r: 1
    ntv.k: 6.0
    ntv.k_post: 1.0
    guard.freeze_before: 0.3
