<launch>
  <!-- pegasus_map_builder as a node: builds the map of images_dir into out_dir when the controller's
       mission state turns COMPLETE (and on each call of ~build). -->
  <arg name="images_dir"/>
  <arg name="out_dir"/>
  <arg name="engine" default="sfm"/>
  <arg name="camera_files" default="[]"/>
  <arg name="node_url" default="http://localhost:3000"/>
  <arg name="build_on_start" default="false"/>
  <arg name="build_on_mission_complete" default="true"/>
  <arg name="mission_state_topic" default="pegasus/mission/state"/>
  <arg name="output" default="screen"/>

  <node pkg="pegasus_ros" type="pegasus_map_builder.py" name="pegasus_map_builder" output="$(arg output)">
    <param name="images_dir" value="$(arg images_dir)"/>
    <param name="out_dir" value="$(arg out_dir)"/>
    <param name="engine" value="$(arg engine)"/>
    <rosparam param="camera_files" subst_value="true">$(arg camera_files)</rosparam>
    <param name="node_url" value="$(arg node_url)"/>
    <param name="build_on_start" value="$(arg build_on_start)"/>
    <param name="build_on_mission_complete" value="$(arg build_on_mission_complete)"/>
    <param name="mission_state_topic" value="$(arg mission_state_topic)"/>
  </node>
</launch>
