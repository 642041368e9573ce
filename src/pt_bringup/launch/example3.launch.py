"""Example 3 of Ye & Song: `ros2 launch pt_bringup example3.launch.py [config:=...] [record:=true]`."""

from pt_bringup.launch_helpers import example_launch


def generate_launch_description():
    return example_launch("example3_smc_tp2.yaml", with_observer=False)
