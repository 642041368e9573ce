"""ament_python package pt_ros2_control_bridge (what it holds: its package.xml)."""

from setuptools import find_packages, setup

package_name = "pt_ros2_control_bridge"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pt_control maintainers",
    maintainer_email="maintainers@pt-control.invalid",
    description=("ros2_control bridge node: one joint of joint_states as the loop's state, the "
                 "control as a forward command controller's command."),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["bridge_node = pt_ros2_control_bridge.bridge_node:main"]},
)
