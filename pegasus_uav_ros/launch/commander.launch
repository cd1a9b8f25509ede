<launch>
  <!-- pegasus_commander of drone `ns`, talking to mavros under ns/mavros. Ports as in the original: 8444 + index
       direct (one machine, several drones), 4444 + index behind the network simulator. -->
  <arg name="index" default="0"/>
  <arg name="ns" default="$(eval 'uav' + str(index))"/>
  <arg name="udp_port" default="$(eval 8444 + int(index))"/>
  <arg name="bind_address" default="0.0.0.0"/>
  <arg name="mavros_namespace" default="mavros"/>
  <arg name="heartbeat_timeout" default="15.0"/>
  <arg name="goto_tolerance_m" default="0.5"/>
  <arg name="goto_tolerance_deg" default="0.5"/>
  <arg name="output" default="screen"/>

  <group ns="$(arg ns)">
    <node pkg="pegasus_uav_ros" type="pegasus_commander.py" name="pegasus_commander" output="$(arg output)">
      <param name="udp_port" value="$(arg udp_port)"/>
      <param name="bind_address" value="$(arg bind_address)"/>
      <param name="mavros_namespace" value="$(arg mavros_namespace)"/>
      <param name="heartbeat_timeout" value="$(arg heartbeat_timeout)"/>
      <param name="goto_tolerance_m" value="$(arg goto_tolerance_m)"/>
      <param name="goto_tolerance_deg" value="$(arg goto_tolerance_deg)"/>
    </node>
  </group>
</launch>
