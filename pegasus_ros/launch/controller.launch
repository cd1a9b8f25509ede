<launch>
  <!-- pegasus_controller: mission control of the drones over UDP (thesis 3.3.3.1), in the root namespace as in
       the original (services /start_mission, /abort_mission, ...; topics /pegasus/<ns>/...).
       Defaults: three drones on this machine, each drone's commander on 4444+i, replies to 6444+i. -->
  <arg name="agents" default="[[uav0, [127.0.0.1, 4444], 6444], [uav1, [127.0.0.1, 4445], 6445], [uav2, [127.0.0.1, 4446], 6446]]"/>
  <arg name="agents_hover_height" default="30"/>
  <arg name="calibration_size" default="5"/>
  <arg name="movement" default="strafe"/>
  <arg name="transform_method" default="rigid"/>
  <arg name="map_origin_topic" default="/local_xy_origin"/>
  <arg name="output" default="screen"/>

  <node pkg="pegasus_ros" type="pegasus_controller.py" name="pegasus_controller" output="$(arg output)">
    <rosparam param="agents" subst_value="true">$(arg agents)</rosparam>
    <param name="agents_hover_height" value="$(arg agents_hover_height)"/>
    <param name="calibration_size" value="$(arg calibration_size)"/>
    <param name="movement" value="$(arg movement)"/>
    <param name="transform_method" value="$(arg transform_method)"/>
    <param name="map_origin_topic" value="$(arg map_origin_topic)"/>
  </node>
</launch>
