"""Every example of pt_control, its nodes brought up in order by lifecycle.

    ros2 launch pt_bringup pt_control.launch.py example:=1 [config:=FILE] [record:=true]
        [bag:=DIR] [namespace:=NS] [use_sim_time:=true] [log_level:=debug] [realtime:=true]
        [composed:=true]
    ros2 launch pt_bringup pt_control.launch.py robot:=true [config:=FILE]   # ros2_control loop
    ros2 launch pt_bringup pt_control.launch.py robot:=mujoco [model:=two_link_arm|pendulum]
        [config:=FILE] [realtime:=true] [record:=true]        # a MuJoCo robot, every joint

See pt_bringup.launch_helpers for what each argument does.
"""

from pt_bringup.launch_helpers import pt_control_launch


def generate_launch_description():
    return pt_control_launch()
