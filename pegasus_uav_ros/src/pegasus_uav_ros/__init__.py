"""Pegasus-ROS, drone side: wire protocol, commander, image publisher, field of view, simulation."""
