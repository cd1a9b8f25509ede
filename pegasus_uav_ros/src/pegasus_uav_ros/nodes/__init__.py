"""ROS node implementations of pegasus_uav_ros (the scripts/ entry points import these)."""
