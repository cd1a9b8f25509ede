"""Test support for rostests (uses rospy): the flight harness of the simulated drone and of real mavros."""
