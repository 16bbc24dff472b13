"""Two twins of the fleet (``config/fleet/README.md``), each on its own ROS_DOMAIN_ID with its
zenoh_bridge in its namespace, as clients of one zenohd router (start that first:
``zenohd -c config/fleet/zenohd.json5``).

    ros2 launch liftsim_ros fleet.launch.py [case:=/path/lift.yaml]

Twin a: domain 11, bridge ``/site_a/lift_1/zenoh_bridge`` (``config/fleet/twin_a.yaml``);
twin b: domain 12, ``/site_b/lift_1/zenoh_bridge`` (``twin_b.yaml``). Each twin's
building_sway listens to the live accelerometer the bridge brings in from Zenoh.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = "liftsim_ros"


def _params(file_name):
    return PathJoinSubstitution([FindPackageShare(PACKAGE), "config", file_name])


def _fleet_params(file_name):
    return PathJoinSubstitution([FindPackageShare(PACKAGE), "config", "fleet", file_name])


def _twin(site, domain_id, bridge_params, case):
    env = {"ROS_DOMAIN_ID": domain_id, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    return [
        Node(package=PACKAGE, executable="building_sway", name="building_sway", additional_env=env,
             parameters=[_params("building_sway.yaml"), {"case": case, "source": "live"}]),
        Node(package=PACKAGE, executable="drive_profile", name="drive_profile", additional_env=env,
             parameters=[_params("drive_profile.yaml"), {"case": case}]),
        Node(package=PACKAGE, executable="twin", name="twin", additional_env=env,
             parameters=[_params("twin.yaml"), {"case": case}]),
        Node(package=PACKAGE, executable="resonance_monitor", name="resonance_monitor", additional_env=env,
             parameters=[_params("resonance_monitor.yaml"), {"case": case}]),
        Node(package=PACKAGE, executable="impact_monitor", name="impact_monitor", additional_env=env,
             parameters=[_params("impact_monitor.yaml"), {"clearances_file": case}]),
        Node(package=PACKAGE, executable="zenoh_bridge", name="zenoh_bridge", namespace=f"/{site}/lift_1",
             additional_env=env, parameters=[bridge_params]),
    ]  # fmt: skip


def generate_launch_description():
    case = LaunchConfiguration("case")
    return LaunchDescription(
        [DeclareLaunchArgument("case", default_value="", description="lift YAML ('' = embedded thesis case)")]
        + _twin("site_a", "11", _fleet_params("twin_a.yaml"), case)
        + _twin("site_b", "12", _fleet_params("twin_b.yaml"), case)
    )
