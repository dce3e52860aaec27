<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>aslip_planner_ros</name>
  <version>0.32.0</version>
  <description>Disturbance-aware running gaits for the actuated SLIP model: robust and minimum-effort planners, a testing simulation, and ROS 2 planner (lifecycle), simulator and recorder nodes.</description>
  <maintainer email="maintainers@example.com">aslip_planner_ros maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <!-- Every import of the installed code and launch files
       (test/test_packaging.py checks the list); rosdep keys. -->
  <exec_depend>aslip_planner_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <!-- CasADi (with IPOPT) and rosbags come from PyPI: rosdep installs them by pip. -->
  <exec_depend>casadi-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- Optional, not declared: dask[distributed], for `aslip library build -\-scheduler`. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
