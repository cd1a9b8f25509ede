<launch>
  <arg name="realtime_priority" default="10"/>
  <!-- fleet_benchmark.py's fleet: the ns-3 mesh emulator for `count` drones, the drones (host:=true: all in one
       pegasus_sim_fleet process; false: four processes each, as sim_drones.launch starts them), one image client
       per drone and the controller (agents from the script). The script plays the operator. -->
  <arg name="count"/>
  <arg name="agents"/>
  <arg name="host" default="true"/>
  <arg name="image_dir"/>
  <arg name="statistics_prefix"/>
  <include file="$(find pegasus_ros)/launch/net_sim.launch">
    <arg name="count" value="$(arg count)"/>
    <arg name="statistics_prefix" value="$(arg statistics_prefix)"/>
  </include>
  <!-- the emulator keeps up with real time on a busy machine when it may use SCHED_RR (root) -->
  <param name="/pegasus_net_sim/realtime_priority" value="$(arg realtime_priority)"/>
  <include if="$(arg host)" file="$(find pegasus_uav_ros)/launch/sim_fleet_host.launch">
    <arg name="insecure" value="true"/>
    <arg name="count" value="$(arg count)"/>
    <arg name="network" value="ns3"/>
    <arg name="output" value="log"/>
  </include>
  <group if="$(arg host)">
    <include file="$(dirname)/image_clients.launch">
      <arg name="count" value="$(arg count)"/>
      <arg name="image_dir" value="$(arg image_dir)"/>
    </include>
  </group>
  <include unless="$(arg host)" file="$(find pegasus_ros)/launch/sim_drones.launch">
    <arg name="network" value="ns3"/>
    <arg name="count" value="$(arg count)"/>
    <arg name="image_dir" value="$(arg image_dir)"/>
    <arg name="output" value="log"/>
  </include>
  <node pkg="pegasus_ros" type="pegasus_controller.py" name="pegasus_controller" output="log">
    <rosparam param="agents" subst_value="true">$(arg agents)</rosparam>
    <param name="agents_hover_height" value="30"/>
    <param name="calibration_size" value="5"/>
  </node>
</launch>
