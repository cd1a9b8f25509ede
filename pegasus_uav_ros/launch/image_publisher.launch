<launch>
  <!-- pegasus_image_publisher of drone `index` in namespace `ns`: UDP 7400 + index (the reference's ports on
       one machine), camera and mavros under the namespace. -->
  <arg name="ns" default="uav0"/>
  <arg name="index" default="0"/>
  <arg name="udp_port" default="$(eval 7400 + int(index))"/>
  <arg name="camera_topic" default="camera/image_raw"/>
  <arg name="camera_info_file" default=""/>
  <arg name="sensor_width_mm" default="0.0"/>
  <arg name="jpeg_quality" default="90"/>
  <arg name="output" default="screen"/>
  <group ns="$(arg ns)">
    <node pkg="pegasus_uav_ros" type="pegasus_image_publisher.py" name="pegasus_image_publisher"
          output="$(arg output)">
      <param name="udp_port" value="$(arg udp_port)"/>
      <param name="camera_topic" value="$(arg camera_topic)"/>
      <param name="camera_info_file" value="$(arg camera_info_file)"/>
      <param name="sensor_width_mm" value="$(arg sensor_width_mm)"/>
      <param name="jpeg_quality" value="$(arg jpeg_quality)"/>
    </node>
  </group>
</launch>
