<launch>
  <!-- pegasus_planner: coverage paths for several drones over the polygon selected in rviz/mapviz, in the root
       namespace as in the original (/pegasus/<agent>/path, /pegasus/grid_markers, /mapviz/region_selected,
       start_planning). An empty argument leaves the parameter to the node's default (PlannerConfig: the
       thesis' three-drone simulation, hover height 20 m shared with pegasus_controller). -->
  <arg name="agents" default="" doc="drone namespaces, e.g. [uav0, uav1, uav2]"/>
  <arg name="agents_hover_height" default="" doc="z of every pose, m"/>
  <arg name="grid_size" default="" doc="viewpoint cell size, m"/>
  <arg name="mesh_distance" default="" doc="radio range between drones and to the station, m"/>
  <arg name="control_station_position" default="" doc="[x, y] of the GCS in pegasus_map"/>
  <arg name="mesh_constraint" default="" doc="connected | pairwise | original"/>
  <arg name="station_distance" default="" doc="3d | ground"/>
  <arg name="algorithm" default="" doc="auto | fleet | lockstep | thesis"/>
  <arg name="depth_exit" default=""/>
  <arg name="c_power" default=""/>
  <arg name="retry_threshold" default=""/>
  <arg name="early_exit" default=""/>
  <arg name="num_directions" default="" doc="9 or 4"/>
  <arg name="max_cells" default=""/>
  <arg name="max_memory_mb" default="" doc="refuse, up front, a problem whose planning needs more memory"/>
  <arg name="transition_check" default="" doc="auto | any_timing | synchronous | poses"/>
  <arg name="camera_file" default="" doc="camera_calibration YAML: the cell size from its footprint"/>
  <!-- with a camera file: the overlaps of a mapping survey (the node's own default is none) -->
  <arg name="front_overlap" default="70"/>
  <arg name="side_overlap" default="70"/>
  <!-- the plan's figures on pegasus/plan/stats (FlightModel): the calibration square, a camera for the ground
       sampling distance and overlaps when camera_file is not given, the battery endurance -->
  <arg name="calibration_size" default="" doc="side of the controller's calibration square, m (node default 15)"/>
  <arg name="stats_camera_file" default="" doc="camera_calibration YAML for the figures only"/>
  <arg name="endurance_s" default="" doc="flight time on a full battery, s (node default 1200)"/>
  <arg name="output" default="screen"/>

  <node pkg="pegasus_ros" type="pegasus_planner.py" name="pegasus_planner" output="$(arg output)">
    <rosparam param="agents" subst_value="true" if="$(eval arg('agents') != '')">$(arg agents)</rosparam>
    <rosparam param="control_station_position" subst_value="true"
              if="$(eval arg('control_station_position') != '')">$(arg control_station_position)</rosparam>
    <param name="agents_hover_height" value="$(arg agents_hover_height)" if="$(eval arg('agents_hover_height') != '')"/>
    <param name="grid_size" value="$(arg grid_size)" if="$(eval arg('grid_size') != '')"/>
    <param name="mesh_distance" value="$(arg mesh_distance)" if="$(eval arg('mesh_distance') != '')"/>
    <param name="mesh_constraint" value="$(arg mesh_constraint)" if="$(eval arg('mesh_constraint') != '')"/>
    <param name="station_distance" value="$(arg station_distance)" if="$(eval arg('station_distance') != '')"/>
    <param name="algorithm" value="$(arg algorithm)" if="$(eval arg('algorithm') != '')"/>
    <param name="depth_exit" value="$(arg depth_exit)" if="$(eval arg('depth_exit') != '')"/>
    <param name="c_power" value="$(arg c_power)" if="$(eval arg('c_power') != '')"/>
    <param name="retry_threshold" value="$(arg retry_threshold)" if="$(eval arg('retry_threshold') != '')"/>
    <param name="early_exit" value="$(arg early_exit)" if="$(eval arg('early_exit') != '')"/>
    <param name="num_directions" value="$(arg num_directions)" if="$(eval arg('num_directions') != '')"/>
    <param name="max_cells" value="$(arg max_cells)" if="$(eval arg('max_cells') != '')"/>
    <param name="max_memory_mb" value="$(arg max_memory_mb)" if="$(eval arg('max_memory_mb') != '')"/>
    <param name="transition_check" value="$(arg transition_check)" if="$(eval arg('transition_check') != '')"/>
    <!-- with a camera file the cell size is the camera's viewpoint spacing at the hover height -->
    <param name="camera_file" value="$(arg camera_file)" if="$(eval arg('camera_file') != '')"/>
    <param name="front_overlap" value="$(arg front_overlap)" if="$(eval arg('camera_file') != '')"/>
    <param name="side_overlap" value="$(arg side_overlap)" if="$(eval arg('camera_file') != '')"/>
    <param name="calibration_size" value="$(arg calibration_size)" if="$(eval arg('calibration_size') != '')"/>
    <param name="stats_camera_file" value="$(arg stats_camera_file)" if="$(eval arg('stats_camera_file') != '')"/>
    <param name="endurance_s" value="$(arg endurance_s)" if="$(eval arg('endurance_s') != '')"/>
  </node>
</launch>
