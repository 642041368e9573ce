"""Example 2 of Ye & Song: `ros2 launch pt_bringup example2.launch.py [config:=...] [record:=true]`."""

from pt_bringup.launch_helpers import example_launch


def generate_launch_description():
    return example_launch("example2_output_feedback.yaml", with_observer=True)
