"""ament_python package pt_controller (what it holds: its package.xml)."""

from setuptools import find_packages, setup

package_name = "pt_controller"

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
    description=("Prescribed-time controller node: NTV state/output feedback (Theorems 1-2), "
                 "sliding mode (Theorem 3) and baselines, with the phase switch at tp."),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["controller_node = pt_controller.controller_node:main"]},
)
