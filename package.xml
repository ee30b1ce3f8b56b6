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
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- No rosdep keys, installed with pip (pinned in requirements.txt):
       rosbags==0.11.9 (bag reading/writing without a ROS install; BagWriter.write_many was
       verified against this version, any other writes through rosbags' public API) and
       threadpoolctl==3.8.0 (BLAS threads of the computation).  Optional, for
       `cable-buoy replay-archive`: dask[distributed] and pyarrow (the `archive` extra). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
