"""One twin: building_sway, drive_profile, twin and the three monitors with their parameter files.

    ros2 launch liftsim_ros twin.launch.py [case:=/path/lift.yaml] [sway_source:=live]
        [use_sim_time:=true] [record:=true] [foxglove:=true]

Every node reads ``share/liftsim_ros/config/<node>.yaml`` (installed by setup.py); ``case``
("" = the embedded thesis case) overrides each node's case. ``record`` adds the recorder
(bag with /tf), ``foxglove`` the Foxglove WebSocket view on 127.0.0.1:8765. The accelerometer
input can be taken from another topic with ``accel_topic:=/site/roof/imu`` (a remapping of
``/building/sway/accel``). Requires a ROS 2 install with ``launch_ros`` (colcon users).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = "liftsim_ros"


def _params(file_name):
    return PathJoinSubstitution([FindPackageShare(PACKAGE), "config", file_name])


def generate_launch_description():
    case = LaunchConfiguration("case")
    sim = LaunchConfiguration("use_sim_time")
    common = {"use_sim_time": sim}
    return LaunchDescription(
        [
            DeclareLaunchArgument("case", default_value="", description="lift YAML ('' = embedded thesis case)"),
            DeclareLaunchArgument("sway_source", default_value="", description="harmonic | stochastic | live | replay"),
            DeclareLaunchArgument("use_sim_time", default_value="false"),
            DeclareLaunchArgument("record", default_value="false", description="also run the recorder"),
            DeclareLaunchArgument("foxglove", default_value="false", description="also serve Foxglove on :8765"),
            DeclareLaunchArgument("accel_topic", default_value="/building/sway/accel",
                                  description="topic of the building accelerometer (live source)"),
            Node(
                package=PACKAGE, executable="building_sway", name="building_sway", output="screen",
                parameters=[_params("building_sway.yaml"), {"case": case, "source": LaunchConfiguration("sway_source")},
                            common],
                remappings=[("/building/sway/accel", LaunchConfiguration("accel_topic"))],
            ),
            Node(
                package=PACKAGE, executable="drive_profile", name="drive_profile", output="screen",
                parameters=[_params("drive_profile.yaml"), {"case": case}, common],
            ),
            Node(
                package=PACKAGE, executable="twin", name="twin", output="screen",
                parameters=[_params("twin.yaml"), {"case": case}, common],
            ),
            Node(
                package=PACKAGE, executable="resonance_monitor", name="resonance_monitor", output="screen",
                parameters=[_params("resonance_monitor.yaml"), {"case": case}, common],
            ),
            Node(
                package=PACKAGE, executable="impact_monitor", name="impact_monitor", output="screen",
                parameters=[_params("impact_monitor.yaml"), {"clearances_file": case}, common],
            ),
            Node(
                package=PACKAGE, executable="ride_quality_monitor", name="ride_quality_monitor", output="screen",
                parameters=[_params("ride_quality_monitor.yaml"), common],
            ),
            Node(
                package=PACKAGE, executable="recorder", name="recorder", output="screen",
                parameters=[_params("recorder.yaml"), {"case": case}, common],
                condition=IfCondition(LaunchConfiguration("record")),
            ),
            Node(
                package=PACKAGE, executable="foxglove_view", name="foxglove_view", output="screen",
                parameters=[_params("foxglove_view.yaml"), {"case": case}, common],
                condition=IfCondition(LaunchConfiguration("foxglove")),
            ),
        ]
    )  # fmt: skip
