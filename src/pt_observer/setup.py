"""ament_python package pt_observer (what it holds: its package.xml)."""

from setuptools import find_packages, setup

package_name = "pt_observer"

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
    description=("Prescribed-time observer node (Lemma 2, Holloway and Krstic) publishing the "
                 "state estimate."),
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": ["observer_node = pt_observer.observer_node:main"]},
)
