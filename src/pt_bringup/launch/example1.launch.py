"""Example 1 of Ye & Song: `ros2 launch pt_bringup example1.launch.py [config:=...] [record:=true]`."""

from pt_bringup.launch_helpers import example_launch


def generate_launch_description():
    return example_launch("example1_ntv.yaml", with_observer=False)
