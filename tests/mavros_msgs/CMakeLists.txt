cmake_minimum_required(VERSION 3.0.2)
project(mavros_msgs)

find_package(catkin REQUIRED COMPONENTS message_generation std_msgs)

add_message_files(FILES State.msg)
add_service_files(FILES CommandBool.srv SetMode.srv)
generate_messages(DEPENDENCIES std_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs)
# The Pegasus set-up builds this package only where mavros_msgs is absent and uses it from the devel
# space; it is never installed beside a real mavros.
