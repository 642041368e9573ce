"""Example 2 of Ye & Song: `ros2 launch pt_bringup example2.launch.py [record:=true] ...`.

An alias of `pt_control.launch.py example:=2`, with all of its arguments.
"""

from pt_bringup.launch_helpers import pt_control_launch


def generate_launch_description():
    return pt_control_launch(example="2")
