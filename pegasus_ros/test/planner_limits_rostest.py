#!/usr/bin/env python3
"""rostest: pegasus_planner reads ~max_memory_mb and ~transition_check; a problem over the memory bound is
refused up front as a Trigger failure that says why and what to change, and the node keeps planning."""
import json
import unittest

import rospy
import rostest
from geometry_msgs.msg import Point32, PolygonStamped
from std_msgs.msg import String
from std_srvs.srv import Trigger

from pegasus_testing.wait import wait_until

LARGE = [(0, 0), (600, 0), (600, 600), (0, 600)]  # 3,600 viewpoints: about 120 MB of tables, over 80 MB
SMALL = [(0, 0), (50, 0), (50, 50), (0, 50)]  # 25 viewpoints


class PlannerLimitsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.wait_for_service('start_planning', timeout=60)
        cls.start_planning = rospy.ServiceProxy('start_planning', Trigger)
        cls.region_pub = rospy.Publisher('/pegasus/region_selected', PolygonStamped, queue_size=1, latch=True)

    def plan(self, vertices, predicate):
        """Publish the polygon, call start_planning until the answer satisfies ``predicate``."""
        msg = PolygonStamped()
        msg.header.frame_id = 'pegasus_map'
        msg.polygon.points = [Point32(x=x, y=y, z=0.0) for x, y in vertices]
        wait_until(lambda: self.region_pub.get_num_connections() > 0, 20, 'the planner to subscribe')
        self.region_pub.publish(msg)
        answers = []

        def answered():
            answers.append(self.start_planning())
            return answers[-1] if predicate(answers[-1]) else None
        return wait_until(answered, 60, 'start_planning to answer as expected', lambda: 'last: %s' % answers[-1:],
                          period=0.2)

    def test_refusal_then_plan(self):
        refused = self.plan(LARGE, lambda r: not r.success and 'max_memory_mb' in r.message)
        self.assertIn('3600 viewpoints', refused.message)
        self.assertIn('max_memory_mb 80', refused.message)
        self.assertIn('coarser grid', refused.message)
        # the node is still up and plans the next polygon, with the configured transition model
        planned = self.plan(SMALL, lambda r: r.success and '25 viewpoints' in r.message)
        self.assertIn('coverage 100.0 %', planned.message)
        stats = json.loads(rospy.wait_for_message('/pegasus/plan/stats', String, timeout=10).data)
        self.assertEqual(stats['viewpoints'], 25)
        self.assertEqual(stats['transition_check'], 'synchronous')
        self.assertLessEqual(stats['memory_estimate_mb'], 80.0)


if __name__ == '__main__':
    rospy.init_node('planner_limits_test')
    rostest.rosrun('pegasus_ros', 'planner_limits', PlannerLimitsTest)
