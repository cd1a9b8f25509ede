<launch>
  <!-- `count` simulated drones uav<first> ... in one process (pegasus_sim_fleet.py): each with the topics,
       services and UDP servers of its own pegasus_sim_uav, pegasus_sim_camera, pegasus_commander and
       pegasus_image_publisher (commander 8444 + i direct, 4444 + i behind the network emulator; images 7400 + i).
       An empty argument leaves the parameter to the node's default. -->
  <arg name="count" default="" doc="drones (node default 3)"/>
  <arg name="first" default="" doc="index of the first (node default 0)"/>
  <arg name="network" default="direct" doc="direct | ns3: the commanders' ports of the reference"/>
  <arg name="heartbeat_timeout" default="" doc="s without a heartbeat before AUTO.RTL (node default 15)"/>
  <arg name="output" default="screen"/>
  <!-- signing: every hosted commander and image server speaks the signed framing under key_file, as the
       standalone nodes; insecure:=true flies with the original MD5 framing on purpose. Neither given: the launch
       stops at load with this message. -->
  <arg name="key_file" default="" doc="signing key file (64 hex characters, mode 0600; rosrun pegasus_uav_ros pegasus_keygen.py FILE)"/>
  <arg name="insecure" default="false" doc="true: no key, the original unauthenticated MD5 framing, on purpose"/>
  <arg name="_key_check" value="$(eval arg('key_file') != '' or insecure or arg('ERROR: no key_file. Give key_file:=FILE (make one with: rosrun pegasus_uav_ros pegasus_keygen.py FILE; mode 0600) or insecure:=true to use the unauthenticated MD5 framing on purpose'))"/>
  <node pkg="pegasus_uav_ros" type="pegasus_sim_fleet.py" name="pegasus_sim_fleet" output="$(arg output)">
    <param name="count" value="$(arg count)" if="$(eval arg('count') != '')"/>
    <param name="first" value="$(arg first)" if="$(eval arg('first') != '')"/>
    <param name="commander_port" value="4444" if="$(eval network == 'ns3')"/>
    <param name="heartbeat_timeout" value="$(arg heartbeat_timeout)" if="$(eval arg('heartbeat_timeout') != '')"/>
    <param name="key_file" value="$(arg key_file)" if="$(eval arg('key_file') != '')"/>
  </node>
</launch>
