"""ament_python / setuptools build script for stmot_ros."""
from __future__ import annotations

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "stmot_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    # msg_adapters/typestore.py reads the vision_msgs .msg definitions from interfaces/vision_msgs/msg in the source
    # tree and from msg_adapters/msg in an installed copy: the files are installed there (data only, no modules)
    packages=[*find_packages(exclude=["test", "test.*"]), "msg_adapters.msg"],
    package_dir={"msg_adapters.msg": "interfaces/vision_msgs/msg"},
    package_data={"msg_adapters.msg": ["*.msg"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    include_package_data=True,
    # What the installed code imports at run time (ROS itself, rclpy and the message packages, comes from the ROS
    # install or the ros-jazzy-* wheels and is declared in package.xml). scripts/setup.sh installs this checkout
    # with --no-deps (it installs requirements.txt and trackeval itself), so this list does not affect it.
    install_requires=[
        "numpy>=1.26,<3",
        "scipy>=1.11",
        "opencv-python-headless>=4.8",
        "pyyaml>=6",
        "tabulate>=0.9",
        "matplotlib>=3.8",
        "tqdm>=4.66",
        "rosbags>=0.11",         # typestore (definitions, RIHS01 hashes), bag readers, the recorder's Writer
        "mcap>=1.6",             # stmot_ros/bags/writer.py writes the MCAP files with its Writer (flush: 1.6)
        "threadpoolctl>=3.1",    # stmot_ros/runtime.py: both entry points run BLAS single-threaded
        # stmot_ros/evaluation.py (stmot eval). Its metadata also asks for the GUI build of OpenCV (opencv-python),
        # which clashes with the headless one over cv2: scripts/setup.sh installs it with --no-deps.
        "trackeval",
    ],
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
