<launch>
  <!-- pegasus_net_sim (the mesh emulated with ns-3 in real time) and pegasus_network_status_util_node (its SNR
       traces as /pegasus/network/snr/<node>). The nodes' defaults are the thesis' three-drone simulation and
       its ports; an empty argument leaves the parameter to them.
       Wait for /pegasus_net_sim/ready (latched) before starting the applications: start-up takes 15-30 s. -->
  <arg name="fleet_file" default="" doc="a fleet file of simulated drones: its drones and their proxy table (pegasus_fleet.py params FLEET net_sim), instead of count's"/>
  <arg name="count" default="" doc="drones uav0 .. uav{count-1} with the reference's proxy table (node default 3)"/>
  <arg name="port_offset" default="" doc="added to every port of the reference's proxy table"/>
  <arg name="station_position" default="" doc="[x, y, z] of the GCS in world"/>
  <arg name="stack" default="" doc="adhoc | 80211s"/>
  <arg name="tx_power_dbm" default=""/>
  <arg name="trace_source_port" default=""/>
  <arg name="trace_port" default="" doc="where the SNR traces go (both nodes; node default 2999)"/>
  <arg name="pcap_prefix" default="" doc="when set, a pcap per device"/>
  <arg name="statistics_prefix" default="" doc="node default $ROS_HOME/pegasus_net_sim"/>
  <arg name="status_node" default="true"/>

  <arg name="generated_dir" default="$(eval optenv('ROS_HOME', env('HOME') + '/.ros') + '/pegasus_fleet')"
       doc="with fleet_file: where the emulator's parameters written from it go (net_sim.yaml)"/>

  <!-- with a fleet file: the drones and the proxy table from it (pegasus_fleet.py writes them to a file while
       roslaunch reads this one; the parameter keeps its path) -->
  <group if="$(eval fleet_file != '')">
    <param name="pegasus_fleet/net_sim_parameters_file"
           command="$(find pegasus_uav_ros)/pegasus_fleet.py params $(arg fleet_file) net_sim --out $(arg generated_dir)/net_sim.yaml"/>
    <rosparam command="load" ns="pegasus_net_sim" file="$(arg generated_dir)/net_sim.yaml"/>
  </group>
  <!-- clear_params: a proxy table is a mapping, so rows of an earlier launch on the same roscore (more drones)
       would stay and be refused -->
  <node pkg="pegasus_ros" type="pegasus_net_sim.py" name="pegasus_net_sim" output="screen" required="true"
        clear_params="true">
    <param name="count" value="$(arg count)" if="$(eval arg('count') != '')"/>
    <param name="port_offset" value="$(arg port_offset)" if="$(eval arg('port_offset') != '')"/>
    <rosparam param="station_position" subst_value="true"
              if="$(eval arg('station_position') != '')">$(arg station_position)</rosparam>
    <param name="stack" value="$(arg stack)" if="$(eval arg('stack') != '')"/>
    <param name="tx_power_dbm" value="$(arg tx_power_dbm)" if="$(eval arg('tx_power_dbm') != '')"/>
    <param name="trace_source_port" value="$(arg trace_source_port)" if="$(eval arg('trace_source_port') != '')"/>
    <param name="trace_port" value="$(arg trace_port)" if="$(eval arg('trace_port') != '')"/>
    <param name="pcap_prefix" value="$(arg pcap_prefix)" if="$(eval arg('pcap_prefix') != '')"/>
    <param name="statistics_prefix" value="$(arg statistics_prefix)" if="$(eval arg('statistics_prefix') != '')"/>
  </node>
  <node if="$(arg status_node)" pkg="pegasus_ros" type="pegasus_network_status_util_node.py"
        name="pegasus_network_status_util_node" output="screen">
    <param name="udp_port" value="$(arg trace_port)" if="$(eval arg('trace_port') != '')"/>
  </node>
</launch>
