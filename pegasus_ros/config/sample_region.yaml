# The thesis' three-drone simulation region (section 4.2.2 plans 25 viewpoints on it): a 50 x 50 m square with
# the control station at its corner (0, 0). Coordinates in metres in pegasus_map (x east, y north).
# Plan it without ROS:  rosrun pegasus_ros pegasus_plan.py $(rospack find pegasus_ros)/config/sample_region.yaml
frame_id: pegasus_map
polygon:
  - [0.0, 0.0]
  - [50.0, 0.0]
  - [50.0, 50.0]
  - [0.0, 50.0]
