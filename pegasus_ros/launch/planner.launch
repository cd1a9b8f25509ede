<launch>
  <!-- pegasus_planner: coverage paths for several drones over the polygon selected in rviz/mapviz.
       Defaults: the thesis' three-drone simulation. -->
  <arg name="agents" default="[uav0, uav1, uav2]"/>
  <arg name="agents_hover_height" default="30"/>
  <arg name="grid_size" default="10"/>
  <arg name="mesh_distance" default="40"/>
  <arg name="control_station_position" default="[0, 0]"/>
  <arg name="mesh_constraint" default="connected"/>
  <arg name="station_distance" default="3d"/>
  <arg name="algorithm" default=""/>
  <arg name="depth_exit" default="16"/>
  <arg name="c_power" default="0.4"/>
  <arg name="retry_threshold" default="8"/>
  <arg name="early_exit" default="1024"/>
  <arg name="num_directions" default="9"/>
  <arg name="max_cells" default="2000"/>
  <arg name="camera_file" default=""/>
  <arg name="front_overlap" default="70"/>
  <arg name="side_overlap" default="70"/>

  <node pkg="pegasus_ros" type="pegasus_planner.py" name="pegasus_planner" output="screen">
    <rosparam param="agents" subst_value="true">$(arg agents)</rosparam>
    <rosparam param="control_station_position" subst_value="true">$(arg control_station_position)</rosparam>
    <param name="agents_hover_height" value="$(arg agents_hover_height)"/>
    <param name="grid_size" value="$(arg grid_size)"/>
    <param name="mesh_distance" value="$(arg mesh_distance)"/>
    <param name="mesh_constraint" value="$(arg mesh_constraint)"/>
    <param name="station_distance" value="$(arg station_distance)"/>
    <param name="algorithm" value="$(arg algorithm)" if="$(eval arg('algorithm') != '')"/>
    <param name="depth_exit" value="$(arg depth_exit)"/>
    <param name="c_power" value="$(arg c_power)"/>
    <param name="retry_threshold" value="$(arg retry_threshold)"/>
    <param name="early_exit" value="$(arg early_exit)"/>
    <param name="num_directions" value="$(arg num_directions)"/>
    <param name="max_cells" value="$(arg max_cells)"/>
    <!-- with a camera file the cell size is the camera's viewpoint spacing at the hover height -->
    <param name="camera_file" value="$(arg camera_file)" if="$(eval arg('camera_file') != '')"/>
    <param name="front_overlap" value="$(arg front_overlap)" if="$(eval arg('camera_file') != '')"/>
    <param name="side_overlap" value="$(arg side_overlap)" if="$(eval arg('camera_file') != '')"/>
  </node>
</launch>
