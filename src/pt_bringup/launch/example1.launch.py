"""Example 1 of Ye & Song: `ros2 launch pt_bringup example1.launch.py [record:=true] ...`.

An alias of `pt_control.launch.py example:=1`, with all of its arguments.
"""

from pt_bringup.launch_helpers import pt_control_launch


def generate_launch_description():
    return pt_control_launch(example="1")
