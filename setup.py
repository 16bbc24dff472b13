"""ament_python package set-up for liftsim_ros (colcon and plain pip)."""

from glob import glob

from setuptools import find_packages, setup

package_name = "liftsim_ros"

NODES = [
    "building_sway",
    "drive_profile",
    "twin",
    "resonance_monitor",
    "impact_monitor",
    "ride_quality_monitor",
    "sway_operation",
    "policy",
    "example_controller",
    "recorder",
    "player",
    "zenoh_bridge",
    "foxglove_view",
]

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/fleet", glob("config/fleet/*")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/foxglove", glob("foxglove/*.json")),
        ("share/" + package_name + "/rviz", glob("rviz/*.rviz")),
    ],
    package_data={package_name: ["data/*.yaml", "data/interfaces/share/*/msg/*"]},
    # what liftsim_ros imports (lower bounds; the tested versions are pinned in constraints.txt).
    # ROS client libraries and messages (rclpy, *_msgs) come from the ROS install (package.xml) or,
    # for pip users, from the ros-* wheels in requirements.txt.
    install_requires=[
        "setuptools",
        "numpy>=1.26",
        "scipy>=1.11",
        "pyyaml>=6.0",
        "matplotlib>=3.8",
        "mcap>=1.2",
        "zstandard>=0.22",
        "eclipse-zenoh>=1.0",
        "foxglove-sdk>=0.30",
        "numba>=0.60",
    ],
    extras_require={
        "study": ["dask[distributed]>=2024.1", "pyarrow>=15"],
        "test": ["pytest>=8", "pytest-timeout>=2.3", "rosbags>=0.10", "mcap-ros2-support>=0.5", "websockets>=12",
                 "playwright>=1.40", "ruff>=0.5", "mypy>=1.10", "types-PyYAML"],
    },
    zip_safe=True,
    maintainer="liftsim_ros developers",
    maintainer_email="liftsim@example.com",
    description="ROS 2 digital twin of high-rise lift ropes under building sway",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["liftsim = liftsim_ros.cli:main"]
        + [f"{n} = liftsim_ros.nodes.{n}:main" for n in NODES],
    },
)
