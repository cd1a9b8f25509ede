cmake_minimum_required(VERSION 3.0.2)
project(pegasus_ros)

find_package(catkin REQUIRED)

catkin_python_setup()

catkin_package()


catkin_install_python(PROGRAMS
  scripts/pegasus_plan.py
  scripts/pegasus_fleet_params.py
  scripts/pegasus_planner.py
  scripts/pegasus_mission.py
  scripts/pegasus_controller.py
  scripts/pegasus_image_subscriber.py
  scripts/pegasus_image_clients.py
  scripts/pegasus_net_sim.py
  scripts/pegasus_network_status_util_node.py
  scripts/pegasus_image_rectify.py
  scripts/pegasus_map_builder.py
  scripts/pegasus_live_map.py
  scripts/pegasus_origin.py
  scripts/pegasus_region.py
  scripts/pegasus_display.py
  scripts/pegasus_console.py
  scripts/pegasus_report.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

install(DIRECTORY config launch rviz
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  add_rostest(test/planner.test)
  add_rostest(test/planner_original_params.test)
  add_rostest(test/planner_limits.test)
  add_rostest(test/net_sim_mesh.test)
  add_rostest(test/network_status.test)
  add_rostest(test/console_node.test)
  add_rostest(test/net_sim_snr.test)
  add_rostest(test/net_sim_heartbeat.test)
  add_rostest(test/net_sim_hostile.test)
  add_rostest(test/controller_fake_drones.test)
  add_rostest(test/controller_sim_one.test)
  add_rostest(test/controller_sim_three.test)
  add_rostest(test/controller_sim_abort.test)
  add_rostest(test/controller_sim_lost.test)
  add_rostest(test/controller_sim_rejoin.test)
  add_rostest(test/sim_fleet_host.test)
  add_rostest(test/image_grab_sim.test)
  add_rostest(test/image_grab_failures.test)
  add_rostest(test/image_rectify.test)
  add_rostest(test/map_builder_node.test)
  add_rostest(test/ros_names.test)
  add_rostest(test/station_origin.test)
  add_rostest(test/station_origin_auto.test)
  add_rostest(test/station_origin_errors.test)
  add_rostest(test/station_display.test)
  add_rostest(test/station_region.test)
  add_rostest(test/station_rviz.test)
  add_rostest(test/live_map_node.test)
endif()
