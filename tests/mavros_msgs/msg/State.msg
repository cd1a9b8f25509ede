# Stand-in for mavros_msgs/State (mavros 1.x, Noetic): identical field list, so serialized bytes match.
std_msgs/Header header
bool connected
bool armed
bool guided
bool manual_input
string mode
uint8 system_status
