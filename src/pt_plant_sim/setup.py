"""ament_python package pt_plant_sim (what it holds: its package.xml)."""

from setuptools import find_packages, setup

package_name = "pt_plant_sim"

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
    description=("Plant simulator node: a canonical-form plant (eq. 1) integrated between samples,"
                 " publishing state, output and /clock."),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["plant_node = pt_plant_sim.plant_node:main"]},
)
