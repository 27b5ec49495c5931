<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- The ROS 2 (ament_python) face of vinenav: clone the repository into a workspace's src/,
     install the dependencies below with rosdep, `colcon build`, then
     `ros2 run vinenav vinenav_node` or `ros2 launch vinenav vinenav.launch.py`.
     The pip route (pyproject.toml) is unchanged; setup.py only adds the files colcon installs
     into share/. See docs/guide/ros.md. -->
<package format="3">
  <name>vinenav</name>
  <version>0.1.0</version>
  <description>Local motion planner for vineyard rows with an RGB-D camera: depth-window control with a CNN backup (ROS 2 and ROS 1 nodes)</description>
  <maintainer email="maintainers@users.noreply.vinenav.example">vinenav maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <!-- optional: the camera mount from TF (ros.mount_tf_frame) -->
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- onnxruntime (the CNN backup) has no rosdep key: pip install onnxruntime -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
