"""ament_python / setuptools build script for stmot_ros."""
from __future__ import annotations

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "stmot_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    package_data={"stmot_ros.core": ["presets/*.yaml"]},
    include_package_data=True,
    install_requires=["numpy", "scipy", "opencv-python-headless", "pyyaml", "tqdm", "trackeval"],
    zip_safe=True,
    maintainer="stmot_ros developers",
    maintainer_email="stmot@example.com",
    description="Online spatiotemporal multi-object tracker (ROS 2 Jazzy)",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "stmot = stmot_ros.cli:main",
            "stmot_node = stmot_ros.node.node:main",
        ],
    },
)
