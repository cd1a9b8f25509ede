#!/usr/bin/env python3
"""rostest: through pegasus_net_sim every datagram is lost while the drone is out of everyone's range, and
the drone is reachable again (OLSR finds it) once it comes back."""
import time
import unittest

import rospy
import rostest

from net_sim_testlib import DroneApp, GcsApp, Mesh, wait_for

OFFSET = 15000
STATION = 'control_station'
LOST = 20


class RangeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.mesh = Mesh(['uav0'])
        cls.mesh.move('uav0', 20.0)
        cls.drone = DroneApp(4444 + OFFSET)
        cls.gcs = GcsApp(6444 + OFFSET, 3444 + OFFSET)
        cls.mesh.wait_ready(timeout=100)

    def test_out_of_range_loses_everything_and_recovers(self):
        wait_for(lambda: self.gcs.reachable(), 30, 'a reply from uav0 at 20 m')
        self.mesh.move('uav0', 500.0)
        # the move is applied when the replies stop (three probes in a row unanswered)
        wait_for(lambda: not self.gcs.reachable(attempts=3), 10, 'uav0 to stop answering at 500 m')
        sent_before = self.mesh.fresh_statistics() and self.mesh.endpoint(STATION, 3444 + OFFSET)['from_app']
        for k in range(LOST):
            self.gcs.send(b'lost-%d' % k)
            time.sleep(0.02)
        # the emulator took every one of them into the mesh ...
        wait_for(lambda: self.mesh.fresh_statistics() and
                 self.mesh.endpoint(STATION, 3444 + OFFSET)['from_app'] >= sent_before + LOST, 10,
                 'the emulator to receive the datagrams sent out of range')
        self.mesh.move('uav0', 20.0)
        back = time.monotonic()
        wait_for(lambda: self.gcs.reachable(), 40, 'uav0 to be reachable again at 20 m')
        rospy.loginfo('uav0 reachable again %.1f s after coming back' % (time.monotonic() - back))
        # ... and none of them ever reached the drone, even late
        self.assertEqual(self.drone.got(b'lost-'), [])
        answered = [self.gcs.round_trip(timeout=1.0) for _ in range(5)]
        self.assertTrue(all(answered), 'lost after recovery: %r' % answered)


if __name__ == '__main__':
    rospy.init_node('net_sim_range_test')
    rostest.rosrun('pegasus_ros', 'net_sim_range', RangeTest)
