<launch>
  <!-- The headless simulated mission (./pegasus mission) built on the bring-up launch files: a fleet file for
       `count` simulated drones (pegasus_fleet.py sim, written to output_dir/fleet.yaml; or fleet_file), all of
       them hosted in one process (pegasus_sim_fleet: per drone the PX4 + mavros and camera stand-ins, its
       commander and image server, under the same names and ports; sim_host:=false: drone.launch sim:=true per
       drone, four processes each, the thesis' layout),
       the GCS by gcs.launch (planner, controller, image clients, network status) with pegasus_mission playing
       the operator (origin, polygon, start_mission), which ends the launch when the mission is over; with
       network:=ns3 the traffic crosses the mesh emulator (pegasus_net_sim). Any count. -->
  <arg name="count" default="3" doc="simulated drones, any number"/>
  <arg name="fleet_file" default="" doc="a fleet file of simulated drones on this machine instead of count's"/>
  <arg name="region_file" default="$(find pegasus_ros)/config/sample_region.yaml"/>
  <arg name="output_dir" default="$(eval optenv('ROS_HOME', env('HOME') + '/.ros') + '/pegasus_mission')"/>
  <arg name="image_dir" default="$(arg output_dir)/images"/>
  <!-- the map origin, also the simulated world's (empty: the thesis origin) -->
  <arg name="origin_latitude" default=""/>
  <arg name="origin_longitude" default=""/>
  <arg name="origin_altitude" default=""/>
  <!-- the thesis' simulation: 30 m hover height and a 5 m calibration square (the nodes' defaults are the real
       flight's 20 m and 15 m); its mesh range 40 m and strafe movement are the fleet's defaults. These and the
       origin shape the fleet written for `count`; a fleet_file has its own. -->
  <arg name="agents_hover_height" default="30"/>
  <arg name="calibration_size" default="5"/>
  <arg name="mesh_distance" default=""/>
  <arg name="movement" default=""/>
  <arg name="mission_timeout" default="" doc="s (node default 900)"/>
  <arg name="output" default="log"/>
  <!-- live_map:=false: no pegasus_live_map; ./pegasus mission then builds the map after the flight -->
  <arg name="live_map" default="true"/>
  <!-- direct: UDP straight between GCS and drones; ns3: through pegasus_net_sim (the mesh emulated with ns-3,
       OLSR, nodes following the drones), as the thesis' simulation did -->
  <arg name="network" default="direct"/>
  <!-- with ns3: the emulator's packet threads at SCHED_RR (root or CAP_SYS_NICE; else a warning), so that a
       busy machine does not put the mesh seconds behind real time (doc/link-loss.md); 0: the normal policy -->
  <arg name="realtime_priority" default="10" doc="0..99, the emulator's packet threads (ns3)"/>
  <!-- record:=true: a rosbag of the mission's topics (/pegasus/...: poses, states, paths, plan figures, SNR; the
       images' geotags; the origin) as <output_dir>/mission.bag, at most 512 MB -->
  <arg name="record" default="false"/>
  <!-- gui:=true: the operator's station in rviz (operator_station.launch) watching the simulated mission: the
       region, the plan and its figures, the drones, their links; rviz closes with the launch when the mission
       ends -->
  <arg name="gui" default="false" doc="true: the operator's station in rviz (needs a display)"/>
  <!-- signing: by default a fresh key per run, made at launch load (before any node starts) in the output folder
       with mode 0600, the generated fleet's key_file; its path (never the key) is recorded as /pegasus/key_file.
       key_file:=FILE uses that key instead (never overwritten); insecure:=true flies with the original,
       unauthenticated MD5 framing. A fleet_file has its own key_file (or needs insecure:=true). -->
  <arg name="key_file" default="" doc="signing key file; empty: a fresh one per run, output_dir/mission.key"/>
  <arg name="insecure" default="false" doc="true: no key, the original MD5 framing"/>
  <!-- true: every simulated drone hosted in one pegasus_sim_fleet process (the fleet must be one it can host:
       drones uav<i>, ports base + i, one key); false: drone.launch sim:=true per drone, four processes each -->
  <arg name="sim_host" default="true" doc="true: every simulated drone in one process (pegasus_sim_fleet); false: four processes per drone"/>
  <arg name="_key_file" value="$(eval arg('key_file') or ('' if insecure else arg('output_dir') + '/mission.key'))"/>
  <arg name="_fleet" value="$(eval arg('fleet_file') or arg('output_dir') + '/fleet.yaml')"/>
  <arg name="_tool" value="$(find pegasus_uav_ros)/pegasus_fleet.py"/>
  <arg name="image_host" default="$(arg sim_host)" doc="true: the GCS's image clients of every drone in one process (pegasus_image_clients); false: one process each"/>
  <arg name="_drones_kind" value="$(eval 'sim_host' if sim_host else 'drones')"/>

  <param if="$(eval arg('key_file') == '' and not insecure and fleet_file == '')" name="pegasus/key_file"
         command="$(find pegasus_uav_ros)/pegasus_keygen.py --force --parents --print-path $(arg _key_file)"/>

  <!-- the fleet of `count` drones (its ports those of the network: the thesis' proxy table with ns3) -->
  <param if="$(eval fleet_file == '')" name="pegasus_fleet/sim_fleet"
         command="$(arg _tool) sim $(arg count) --out $(arg _fleet) --network $(arg network) --key-file=$(arg _key_file) --latitude=$(arg origin_latitude) --longitude=$(arg origin_longitude) --altitude=$(arg origin_altitude) --flight-height=$(arg agents_hover_height) --calibration-size=$(arg calibration_size) --mesh-range=$(arg mesh_distance) --movement=$(arg movement)"/>

  <include if="$(eval network == 'ns3')" file="$(find pegasus_ros)/launch/net_sim.launch">
    <arg name="fleet_file" value="$(arg _fleet)"/>
    <arg name="generated_dir" value="$(arg output_dir)/launch"/>
    <arg name="statistics_prefix" value="$(arg output_dir)/network"/>
    <!-- gcs.launch starts it -->
    <arg name="status_node" value="false"/>
  </include>
  <param if="$(eval network == 'ns3')" name="pegasus_net_sim/realtime_priority" value="$(arg realtime_priority)"/>

  <!-- the simulated drones, written from the fleet file as the image clients are: all in one pegasus_sim_fleet
       process (sim_host), or drone.launch sim:=true of every drone -->
  <param name="pegasus_fleet/drones_launch"
         command="$(arg _tool) launch $(arg _fleet) $(arg _drones_kind) --network $(arg network) --insecure=$(arg insecure) --out $(arg output_dir)/launch/drones.launch"/>
  <include file="$(arg output_dir)/launch/drones.launch">
    <arg name="output" value="$(arg output)"/>
    <arg name="insecure" value="$(arg insecure)"/>
  </include>

  <include file="$(find pegasus_ros)/launch/gcs.launch">
    <arg name="fleet_file" value="$(arg _fleet)"/>
    <arg name="gui" value="$(arg gui)"/>
    <arg name="mission" value="true"/>
    <arg name="region_file" value="$(arg region_file)"/>
    <arg name="output_dir" value="$(arg output_dir)"/>
    <arg name="image_dir" value="$(arg image_dir)"/>
    <arg name="mission_timeout" value="$(arg mission_timeout)"/>
    <arg name="network" value="$(arg network)"/>
    <arg name="insecure" value="$(arg insecure)"/>
    <arg name="image_host" value="$(arg image_host)"/>
    <arg name="output" value="$(arg output)"/>
    <arg name="live_map" value="$(arg live_map)"/>
  </include>

  <node if="$(arg record)" pkg="rosbag" type="record" name="pegasus_record"
        args="--output-name=$(arg output_dir)/mission.bag --size=512 --lz4 --regex '/pegasus/.*|/.*/image_geotag|/local_xy_origin|/pegasus_net_sim/ready'"/>
</launch>
