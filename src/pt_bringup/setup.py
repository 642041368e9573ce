"""ament_python package pt_bringup (what it holds: its package.xml)."""

from glob import glob

from setuptools import find_packages, setup

package_name = "pt_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pt_control maintainers",
    maintainer_email="maintainers@pt-control.invalid",
    description="Parameter files, launch files and the demo runner of pt_control.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["demo = pt_bringup.demo:main",
                                     "lifecycle_manager = pt_bringup.lifecycle_manager:main",
                                     "pt_composed = pt_bringup.composed:main"]},
)
