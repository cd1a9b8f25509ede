#!/usr/bin/env python3
"""rostest: datagrams through pegasus_net_sim reach a drone one hop away, and a drone beyond direct range
through the other drone (OLSR's route goes through it); replies come back through the emulator from the
ports the applications expect."""
import unittest

import rospy
import rostest

from net_sim_testlib import DroneApp, GcsApp, Mesh, wait_for

OFFSET = 20000
STATION = 'control_station'


class RelayTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.mesh = Mesh(['uav0', 'uav1'])
        cls.mesh.move('uav0', 30.0)
        cls.mesh.move('uav1', 70.0)
        cls.drones = [DroneApp(4444 + i + OFFSET) for i in range(2)]
        cls.gcs = [GcsApp(6444 + i + OFFSET, 3444 + i + OFFSET) for i in range(2)]
        cls.mesh.wait_ready(timeout=100)

    def test_one_hop(self):
        wait_for(lambda: self.mesh.route(STATION, 'uav0'), 20, 'a route from the station to uav0')
        route = self.mesh.route(STATION, 'uav0')
        self.assertEqual((route['next_hop'], route['hops']), ('uav0', 1))
        wait_for(lambda: self.gcs[0].reachable(), 20, 'a reply from uav0')
        answered = [self.gcs[0].round_trip(timeout=1.0) for _ in range(10)]
        self.assertTrue(all(answered), 'lost at one hop: %r' % answered)
        # the GCS sees replies from the port it sends to; the drone sees requests from its reply port
        self.assertEqual({source for _, source in answered}, {('127.0.0.1', 3444 + OFFSET)})
        self.assertEqual(self.drones[0].sources, {('127.0.0.1', 5444 + OFFSET)})

    def test_relay_beyond_direct_range(self):
        relayed = wait_for(lambda: (self.mesh.route(STATION, 'uav1') or {}).get('hops') == 2, 30,
                           'a two-hop route from the station to uav1')
        self.assertTrue(relayed)
        self.assertEqual(self.mesh.route(STATION, 'uav1')['next_hop'], 'uav0')
        self.assertEqual(self.mesh.route('uav1', STATION)['next_hop'], 'uav0')
        wait_for(lambda: self.gcs[1].reachable(), 20, 'a reply from uav1')
        before = self.mesh.fresh_statistics()['air']['by_flow'].get('uav1/control', {}).get('packets', 0)
        answered = [self.gcs[1].round_trip(timeout=1.0) for _ in range(10)]
        self.assertTrue(all(answered), 'lost over two hops: %r' % answered)
        self.assertEqual({source for _, source in answered}, {('127.0.0.1', 3445 + OFFSET)})
        self.assertEqual(self.drones[1].sources, {('127.0.0.1', 5445 + OFFSET)})
        # each round trip is two datagrams, each sent twice on the air (station -> uav0 -> uav1 and back)
        after = wait_for(lambda: self._flow_packets('uav1/control') >= before + 40, 10,
                         'the relayed frames in the statistics')
        self.assertTrue(after)
        self.assertGreaterEqual(self.mesh.endpoint('uav1', 5445 + OFFSET)['to_app'], 10)

    def _flow_packets(self, flow):
        return self.mesh.fresh_statistics()['air']['by_flow'].get(flow, {}).get('packets', 0)


if __name__ == '__main__':
    rospy.init_node('net_sim_relay_test')
    rostest.rosrun('pegasus_ros', 'net_sim_relay', RelayTest)
