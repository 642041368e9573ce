"""What every pt_bringup launch file does: start the example's nodes with its parameter file.

Used by ``launch/*.launch.py`` on a ROS 2 Jazzy install (``ros2 launch
pt_bringup example1.launch.py``); imports ``launch`` lazily so the rest of
the package works without it.
"""

from __future__ import annotations


def example_launch(default_config: str, with_observer: bool):
    """A LaunchDescription for one example.

    Launch arguments: ``config`` (a file name in pt_bringup/config, default
    ``default_config``), ``record`` (true: also run ``record_node`` into
    ``bag``), ``bag`` (bag directory).
    """
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.conditions import IfCondition
    from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
    from launch_ros.actions import Node
    from launch_ros.substitutions import FindPackageShare

    params = PathJoinSubstitution([FindPackageShare("pt_bringup"), "config",
                                   LaunchConfiguration("config")])
    nodes = [
        DeclareLaunchArgument("config", default_value=default_config,
                              description="parameter file in pt_bringup/config"),
        DeclareLaunchArgument("record", default_value="false",
                              description="also record the topics with record_node"),
        DeclareLaunchArgument("bag", default_value="pt_control_bag",
                              description="bag directory when record:=true"),
        Node(package="pt_bag", executable="record_node", name="record_node",
             arguments=["--out", LaunchConfiguration("bag")], output="screen",
             condition=IfCondition(LaunchConfiguration("record"))),
        Node(package="pt_controller", executable="controller_node", name="controller",
             parameters=[params], output="screen"),
    ]
    if with_observer:
        nodes.append(Node(package="pt_observer", executable="observer_node", name="observer",
                          parameters=[params], output="screen"))
    nodes.append(Node(package="pt_plant_sim", executable="plant_node", name="plant",
                      parameters=[params], output="screen"))
    return LaunchDescription(nodes)
