<launch>
  <!-- The ground control station of a fleet file, in the root namespace as the original: the planner
       (/pegasus_planner), the controller with the fleet's drones (/pegasus_controller, /start_mission ...), one
       image client per drone (/NAME/pegasus_image_subscriber, /NAME/grab_image), the network status node and,
       with gui, the operator's station (origin, region editor, fleet display, rviz); with mission:=true
       pegasus_mission plays the operator (region, start; the origin too without gui) and ends the launch with
       the mission; with live_map (the default) pegasus_live_map builds the map as the images arrive and finishes
       it when the mission ends (pegasus_mission waits for it); with a map_engine the map builder builds the map
       when the mission completes.
         roslaunch pegasus_ros gcs.launch fleet_file:=fleet.yaml gui:=true
       Every value comes from the fleet file (pegasus_fleet.py params FLEET ROLE prints them); a bad file stops
       roslaunch before anything starts, with the fields and the reasons. -->
  <arg name="fleet_file" doc="the fleet file (pegasus_ros/config/fleet.yaml documents it)"/>
  <arg name="gui" default="true" doc="the operator's station (origin, region editor, fleet display, rviz); false: headless"/>
  <arg name="gps_topic" default="gps" doc="the GCS's GPS (sensor_msgs/NavSatFix), for a fleet with origin: auto"/>
  <arg name="mission" default="false" doc="true: pegasus_mission flies region_file and the launch ends with it"/>
  <arg name="region_file" default="" doc="the survey polygon (YAML/CSV in metres, GeoJSON, KML): flown with mission:=true, shown by the region editor with gui"/>
  <arg name="output_dir" default="$(eval optenv('ROS_HOME', env('HOME') + '/.ros') + '/pegasus_mission')"
       doc="the mission report, the images, the map and the launch files written from the fleet file"/>
  <arg name="image_dir" default="$(arg output_dir)/images"/>
  <arg name="map_engine" default="none" doc="none | sfm | odm: build the map when the mission completes"/>
  <arg name="live_map" default="true" doc="true: pegasus_live_map builds the map while the drones fly and finishes it when the mission ends (into output_dir/map; output_dir/live_map beside a map_engine)"/>
  <arg name="node_url" default="" doc="NodeODM or ClusterODM URL for map_engine:=odm"/>
  <arg name="mission_timeout" default="" doc="s (pegasus_mission's default 900)"/>
  <!-- direct: UDP straight to the drones' addresses; ns3: through the mesh emulator (pegasus_net_sim, started
       beside, as mission_sim.launch does), every node on this machine -->
  <arg name="network" default="direct"/>
  <!-- signing: the fleet file's keys; a drone without one stops the launch at load, unless insecure:=true flies
       with the original, unauthenticated MD5 framing on purpose -->
  <arg name="insecure" default="false" doc="true: drones without a key in the fleet file are fine, MD5 framing"/>
  <arg name="output" default="screen" doc="screen | log: the planner's, image clients', network status' and map builder's"/>
  <arg name="image_host" default="false" doc="true: every drone's image client in one process (pegasus_image_clients), same services and topics"/>
  <arg name="_fleet" value="$(find pegasus_uav_ros)/pegasus_fleet.py"/>
  <arg name="_clients_kind" value="$(eval 'image_clients_host' if image_host else 'image_clients')"/>

  <node pkg="pegasus_ros" type="pegasus_planner.py" name="pegasus_planner" output="$(arg output)"/>
  <!-- the mission's states on the console (output only applies to the other nodes) -->
  <node pkg="pegasus_ros" type="pegasus_controller.py" name="pegasus_controller" output="screen"/>

  <!-- one image client per drone (image_host: all in one process): roslaunch has no loops, so pegasus_fleet.py
       writes them from the fleet file while roslaunch reads this one (the parameter keeps the written file's
       path), and it is included next -->
  <param name="pegasus_fleet/image_clients_launch"
         command="$(arg _fleet) launch $(arg fleet_file) $(arg _clients_kind) --network $(arg network) --insecure=$(arg insecure) --out $(arg output_dir)/launch/image_clients.launch"/>
  <include file="$(arg output_dir)/launch/image_clients.launch">
    <arg name="save_directory" value="$(arg image_dir)"/>
    <arg name="output" value="$(arg output)"/>
  </include>

  <!-- the mesh's signal-to-noise ratio per node (/pegasus/network/snr/NODE) from the traces on UDP 2999 -->
  <node pkg="pegasus_ros" type="pegasus_network_status_util_node.py" name="pegasus_network_status_util_node"
        output="$(arg output)"/>

  <group if="$(arg mission)">
    <node pkg="pegasus_ros" type="pegasus_mission.py" name="pegasus_mission" output="screen" required="true">
      <param name="region_file" value="$(arg region_file)"/>
      <!-- with gui the station's pegasus_origin publishes the origin -->
      <param name="publish_origin" value="false" if="$(arg gui)"/>
      <param name="output_dir" value="$(arg output_dir)"/>
      <param name="image_dir" value="$(arg image_dir)"/>
      <param name="mission_timeout" value="$(arg mission_timeout)" if="$(eval arg('mission_timeout') != '')"/>
      <!-- the emulator needs 15-30 s before it forwards -->
      <param name="ready_topic" value="/pegasus_net_sim/ready" if="$(eval network == 'ns3')"/>
      <!-- the mission ends the launch: it waits for the live map's final map first -->
      <param name="map_finish_service" value="pegasus_live_map/finish" if="$(arg live_map)"/>
    </node>
  </group>

  <!-- the map while the drones fly: the image clients' records in, mosaic, refined map and coverage out for rviz
       (pegasus/live_map/...), the final map in out_dir when the mission ends -->
  <node if="$(arg live_map)" pkg="pegasus_ros" type="pegasus_live_map.py" name="pegasus_live_map"
        output="$(arg output)">
    <param name="out_dir" value="$(eval output_dir + ('/map' if map_engine == 'none' else '/live_map'))"/>
  </node>

  <group if="$(eval map_engine != 'none')">
    <include file="$(find pegasus_ros)/launch/map_builder.launch">
      <arg name="images_dir" value="$(arg image_dir)"/>
      <arg name="out_dir" value="$(arg output_dir)/map"/>
      <arg name="engine" value="$(arg map_engine)"/>
      <arg name="node_url" value="$(arg node_url)"/>
      <arg name="output" value="$(arg output)"/>
    </include>
  </group>

  <!-- the operator's station: the map origin (pegasus_origin: the fleet's origin, or auto from the GCS's GPS on
       gps_topic), the region editor (pegasus_region: Publish Point clicks, region_file), the fleet display
       (pegasus_display: the drones, the plan, the images, the map once built) and rviz with pegasus.rviz -->
  <include if="$(arg gui)" file="$(find pegasus_ros)/launch/operator_station.launch">
    <arg name="region_file" value="$(arg region_file)"/>
    <!-- with mission:=true pegasus_mission publishes the region and starts the mission -->
    <arg name="auto_plan" value="$(eval 'false' if mission else '')"/>
    <arg name="gps_topic" value="$(arg gps_topic)"/>
    <!-- the map builder's orthophoto; the live map draws its own -->
    <arg name="orthophoto_file" value="$(eval '' if live_map and map_engine == 'none' else output_dir + '/map/orthophoto.tif')"/>
    <arg name="output" value="$(arg output)"/>
  </include>

  <!-- the parameters of the planner, the controller, the mission runner, the map builder and the station's origin
       and display from the fleet file: pegasus_fleet.py writes them to a file while roslaunch reads this one (the
       parameter keeps its path). Last on purpose: operator_station.launch sets the origin and the display from
       its arguments, and the later value wins. -->
  <param name="pegasus_fleet/gcs_parameters_file"
         command="$(arg _fleet) params $(arg fleet_file) gcs --network $(arg network) --insecure=$(arg insecure) --out $(arg output_dir)/launch/gcs.yaml"/>
  <rosparam command="load" file="$(arg output_dir)/launch/gcs.yaml"/>
</launch>
