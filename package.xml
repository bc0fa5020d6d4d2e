<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>stmot_ros</name>
  <version>0.1.0</version>
  <description>
    Online spatiotemporal multi-object tracker for camera streams of autonomous vehicles: detection clean-up,
    time/space calibration with a safe distance, Kalman search areas, ILDA-weighted colour histograms and
    Horn-Schunck optical-flow histograms, Hungarian assignment. Pure-Python core, rclpy node, MOT15 tools.
  </description>
  <maintainer email="stmot@example.com">stmot_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>vision_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- launch/stmot.launch.py (ros2 launch stmot_ros stmot.launch.py) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- Also imported at run time, from PyPI (no rosdep key used here; see install_requires in setup.py):
       rosbags (>=0.11), mcap (>=1.6), threadpoolctl, trackeval (stmot eval only) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
