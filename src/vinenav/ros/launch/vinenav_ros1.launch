<!-- ROS 1 (roslaunch XML): the vinenav node with ROS 1's defaults.

     roslaunch vinenav vinenav_ros1.launch                     # realsense2_camera's topics
     roslaunch vinenav vinenav_ros1.launch cmd_vel:=/jackal_velocity_controller/cmd_vel

     Defaults (vinenav_ros1.yaml): camera/aligned_depth_to_color/image_raw and
     camera/color/image_raw in, geometry_msgs/Twist on cmd_vel (a Jackal's
     jackal_velocity_controller takes Twist), ~state and ~debug_image private.
     roslaunch must find the package `vinenav` (ROS_PACKAGE_PATH) and its node
     `vinenav_node_ros1` (docs/guide/ros.md); roslaunch itself did not run in the tests. -->
<launch>
  <arg name="params_file" default="$(dirname)/../params/vinenav_ros1.yaml"
       doc="parameter YAML (the plain layout, or the ROS 2 one)"/>
  <arg name="namespace" default="/" doc="namespace of the node and its topics"/>
  <arg name="cmd_vel" default="cmd_vel" doc="where the commands go (a Jackal: /jackal_velocity_controller/cmd_vel)"/>
  <arg name="model" default="default" doc="planner.model: default, none or a .onnx path"/>
  <group ns="$(arg namespace)">
    <!-- SIGINT on shutdown: the node sends a zero command before it exits. -->
    <node name="vinenav" pkg="vinenav" type="vinenav_node_ros1" output="screen"
          args="--params-file $(arg params_file)">
      <param name="planner/model" value="$(arg model)"/>
      <remap from="cmd_vel" to="$(arg cmd_vel)"/>
    </node>
  </group>
</launch>
