<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cable_buoy_ros</name>
  <version>0.1.0</version>
  <description>
    Mooring monitoring for a taut cable with a subsurface buoy: static equilibrium in a
    current, in-plane and out-of-plane natural frequencies and a vortex-induced-vibration
    lock-in screen, published as ROS 2 topics and diagnostics.
  </description>
  <maintainer email="maintainers@users.noreply.cablebuoyros.example">cable_buoy_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- rosbags (bag reading/writing without a ROS install) has no rosdep key:
       install it with pip (`pip install rosbags`, pinned in requirements.txt). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
