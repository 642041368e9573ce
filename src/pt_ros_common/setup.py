"""ament_python package pt_ros_common (what it holds: its package.xml)."""

from setuptools import find_packages, setup

package_name = "pt_ros_common"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["fastdds_deep_history.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pt_control maintainers",
    maintainer_email="maintainers@pt-control.invalid",
    description=("Shared ROS 2 plumbing of pt_control: the Float64MultiArray wire convention, "
                 "parameter declaration from pt_core specs, diagnostics."),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [],
        # pt_core reads the deployment parameters of a file through this layer
        "pt_core.parameter_layers": ["ros_deployment = pt_ros_common.deployment:LAYER"],
    },
)
