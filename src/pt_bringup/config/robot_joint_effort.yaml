# One effort-controlled robot joint through ros2_control (docs/usage.md, "A ros2_control robot"):
# J q'' = tau with J = 0.5 kg m^2, so x1 = q, x2 = q', u = tau / J (a = 0), driven from
# q = 1 rad to rest at 0 in tp = 4 s by Theorem 1's law (n = 2, k = 6).  Real time at 200 Hz.
# ros2 launch pt_bringup pt_control.launch.py robot:=true runs it against the plant's joint
# mode; for a real robot keep the controller and ros2_control_bridge sections (set joints,
# joint.name, joint.inertia, controller_name to the robot's) and leave out the plant.
/**:
  ros__parameters:
    order: 2
    system.a: [0.0, 0.0]
    system.c: [1.0, 0.0]
    rate_hz: 200.0
    lockstep: false
/**/plant:
  ros__parameters:
    interface: joint
    joints: [joint1, joint2]
    joint.name: joint1
    joint.inertia: 0.5
    controller_name: effort_controller
    x0: [1.0, 0.0]
    duration: 6.0
/**/controller:
  ros__parameters:
    law: ntv
    feedback: state
    tp: 4.0
    ntv.r: 1
    ntv.k: 6.0
    ntv.k_post: 1.0
    guard.freeze_before: 0.3
/**/ros2_control_bridge:
  ros__parameters:
    joints: [joint1, joint2]
    joint.name: joint1
    joint.inertia: 0.5
    controller_name: effort_controller
    joint_timeout: 0.1
    control_timeout: 0.1
