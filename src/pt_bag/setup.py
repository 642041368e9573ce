"""ament_python package pt_bag (what it holds: its package.xml)."""

from setuptools import find_packages, setup

package_name = "pt_bag"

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
    description="rosbag2 bags of pt_control: recorder, replay, plots and CSV export.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": [
        "record_node = pt_bag.record_node:main",
        "pt-record = pt_bag.record_node:main",
        "pt-replay = pt_bag.replay:main",
        "pt-plot = pt_bag.plot_bag:main",
        "pt-export = pt_bag.export_bag:main",
    ]},
)
