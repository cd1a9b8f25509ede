<launch>
  <!-- pegasus_net_sim (the mesh emulated with ns-3 in real time) and pegasus_network_status_util_node (its SNR
       traces as /pegasus/network/snr/<node>). Defaults: the thesis' three-drone simulation and its ports.
       Wait for /pegasus_net_sim/ready (latched) before starting the applications: start-up takes 15-30 s. -->
  <arg name="count" default="3"/>
  <arg name="port_offset" default="0"/>
  <arg name="station_position" default="[0, 0, 0]"/>
  <arg name="stack" default="adhoc"/>
  <arg name="tx_power_dbm" default="16"/>
  <arg name="trace_source_port" default="1999"/>
  <arg name="trace_port" default="2999"/>
  <arg name="pcap_prefix" default=""/>
  <arg name="statistics_prefix" default=""/>
  <arg name="status_node" default="true"/>

  <node pkg="pegasus_ros" type="pegasus_net_sim.py" name="pegasus_net_sim" output="screen" required="true">
    <param name="count" value="$(arg count)"/>
    <param name="port_offset" value="$(arg port_offset)"/>
    <rosparam param="station_position" subst_value="true">$(arg station_position)</rosparam>
    <param name="stack" value="$(arg stack)"/>
    <param name="tx_power_dbm" value="$(arg tx_power_dbm)"/>
    <param name="trace_source_port" value="$(arg trace_source_port)"/>
    <param name="trace_port" value="$(arg trace_port)"/>
    <param name="pcap_prefix" value="$(arg pcap_prefix)"/>
    <param name="statistics_prefix" value="$(arg statistics_prefix)"/>
  </node>
  <node if="$(arg status_node)" pkg="pegasus_ros" type="pegasus_network_status_util_node.py"
        name="pegasus_network_status_util_node" output="screen">
    <param name="udp_port" value="$(arg trace_port)"/>
  </node>
</launch>
