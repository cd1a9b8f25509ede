#!/usr/bin/env python3
"""rostest: pegasus_planner configured by the original's global parameters plans the thesis' real flight."""
import unittest

import rospy
import rostest
from geometry_msgs.msg import Point32, PolygonStamped
from nav_msgs.msg import Path
from std_srvs.srv import Trigger


class PlannerOriginalParamsTest(unittest.TestCase):
    def test_real_flight_scenario(self):
        rospy.wait_for_service('start_planning', timeout=60)
        start_planning = rospy.ServiceProxy('start_planning', Trigger)
        publisher = rospy.Publisher('/mapviz/region_selected', PolygonStamped, queue_size=1, latch=True)
        msg = PolygonStamped()
        msg.header.frame_id = 'pegasus_map'
        msg.polygon.points = [Point32(x=x, y=y) for x, y in [(0, 0), (35, 0), (35, 40), (0, 40)]]
        publisher.publish(msg)
        rospy.wait_for_message('/pegasus/region', PolygonStamped, timeout=30)
        response = start_planning()
        self.assertTrue(response.success, response.message)
        path = rospy.wait_for_message('/pegasus/uav0/path', Path, timeout=10)
        points = [(round(p.pose.position.x), round(p.pose.position.y)) for p in path.poses]
        self.assertEqual(set(points), {(5 + 10 * i, 5 + 10 * j) for i in range(4) for j in range(4)})
        self.assertTrue(all(abs(p.pose.position.z - 20.0) < 1e-9 for p in path.poses))


if __name__ == '__main__':
    rospy.init_node('planner_original_params_test')
    rostest.rosrun('pegasus_ros', 'planner_original_params', PlannerOriginalParamsTest)
