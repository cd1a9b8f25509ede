"""Pegasus-ROS, ground control station: planning, motion, images, mapping, network."""
