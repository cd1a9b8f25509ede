"""ROS node implementations of pegasus_ros (the scripts/ entry points import these)."""
