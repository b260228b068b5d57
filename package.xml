<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ccc_planner</name>
  <version>0.1.0</version>
  <description>
    Curvature-bounded paths of any desired length between two oriented points,
    built from three tangent circular arcs (CCC paths), with a ROS 2 node.
  </description>
  <maintainer email="ccc_planner@example.com">ccc_planner maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- setup.py compiles ccc_planner/native/kernels.c (the C compiler comes with ROS's build tools) -->
  <build_depend>python3-dev</build_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ccc_planner_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-yaml</test_depend>
  <test_depend>python3-ruamel.yaml</test_depend>
  <test_depend>python3-matplotlib</test_depend>
  <test_depend>ament_index_python</test_depend>
  <!-- not in rosdep, from PyPI (docs/install.md, "A normal ROS 2 Jazzy install"): rosbags (ccc-bag and its
       tests) and ompl (the tests' Dubins reference) -->
  <!-- optional, from PyPI: distributed (Dask) for plan_batch(client=...) and ccc-plan path|fleet
       - -scheduler; the core imports without it; test/test_batch_dask.py needs it -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
