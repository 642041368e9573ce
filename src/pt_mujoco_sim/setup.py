"""ament_python package pt_mujoco_sim (what it holds: its package.xml)."""

from glob import glob

from setuptools import find_packages, setup

package_name = "pt_mujoco_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/models", glob("models/*.xml") + glob("models/*.urdf")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pt_control maintainers",
    maintainer_email="maintainers@pt-control.invalid",
    description=("A MuJoCo robot as a ros2_control robot (joint_states, a forward command "
                 "controller's commands), lockstep or real time; the computed torque of a "
                 "robot model."),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["mujoco_sim_node = pt_mujoco_sim.sim_node:main"]},
)
