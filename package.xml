<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>liftsim_ros</name>
  <version>0.1.0</version>
  <description>ROS 2 digital twin of the suspension and compensating ropes of a high-rise traction lift under building sway.</description>
  <maintainer email="liftsim@example.com">liftsim_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <!-- ROS packages (the nodes, the message types on the contract, /tf, the launch files) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <!-- Python libraries: rosdep keys of ros/rosdistro rosdep/python.yaml (system packages or pip) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-websockets</exec_depend>
  <!-- pip key; pulls in mcap (the MCAP reader/writer the bag I/O uses) -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!--
    No rosdep key exists (rosdistro, 2026-08) for: eclipse-zenoh (bridge/), foxglove-sdk
    (foxglove_view), zstandard (MCAP chunk compression), dask[distributed] and pyarrow
    (liftsim study). Install them with pip from the pinned set:
      pip install -c constraints.txt eclipse-zenoh foxglove-sdk zstandard "dask[distributed]" pyarrow
    (setup.py's install_requires names them too, so `pip install .` gets them.)
  -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
