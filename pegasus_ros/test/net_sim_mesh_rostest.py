#!/usr/bin/env python3
"""rostest: through pegasus_net_sim datagrams reach a drone one hop away, and a drone beyond direct range
through the other drone (OLSR's route goes through it); replies come back through the emulator from the
ports the applications expect; everything is lost while a drone is out of everyone's range, and it is
reachable again when it comes back; poses in another frame or not finite are ignored. Each test sets the
positions it needs, so the order does not matter."""
import time
import unittest

import rospy
import rostest

from pegasus_testing.net_sim import DroneApp, GcsApp, Mesh
from pegasus_testing.wait import wait_until

STATION_PORT, GCS_PORT, DRONE_PORT, APP_PORT = 31100, 31110, 31120, 31130  # + drone index
STATION = 'control_station'
LOST = 20


class MeshTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.mesh = Mesh(['uav0', 'uav1'])
        cls.drones = [DroneApp(APP_PORT + i) for i in range(2)]
        cls.gcs = [GcsApp(GCS_PORT + i, STATION_PORT + i) for i in range(2)]
        cls.place_on_line()
        cls.mesh.wait_ready(timeout=120)

    @classmethod
    def place_on_line(cls):
        cls.mesh.move('uav0', 30.0)
        cls.mesh.move('uav1', 70.0)

    def wait_relayed(self, timeout=40):
        # OLSR converges in each direction on its own: wait for both routes
        wait_until(lambda: (self.mesh.route(STATION, 'uav1') or {}).get('hops') == 2
                   and (self.mesh.route('uav1', STATION) or {}).get('hops') == 2, timeout,
                   'two-hop routes between the station and uav1, both ways')

    def test_one_hop(self):
        self.place_on_line()
        wait_until(lambda: self.mesh.route(STATION, 'uav0'), 20, 'a route from the station to uav0')
        route = self.mesh.route(STATION, 'uav0')
        self.assertEqual((route['next_hop'], route['hops']), ('uav0', 1))
        wait_until(lambda: self.gcs[0].reachable(), 20, 'a reply from uav0')
        answered = [self.gcs[0].round_trip(timeout=1.0) for _ in range(10)]
        self.assertTrue(all(answered), 'lost at one hop: %r' % answered)
        # the GCS sees replies from the port it sends to; the drone sees requests from its reply port
        self.assertEqual({source for _, source in answered}, {('127.0.0.1', STATION_PORT)})
        self.assertEqual(self.drones[0].sources, {('127.0.0.1', DRONE_PORT)})

    def test_relay_beyond_direct_range(self):
        self.place_on_line()
        self.wait_relayed()
        self.assertEqual(self.mesh.route(STATION, 'uav1')['next_hop'], 'uav0')
        self.assertEqual(self.mesh.route('uav1', STATION)['next_hop'], 'uav0')
        wait_until(lambda: self.gcs[1].reachable(), 20, 'a reply from uav1')
        before = self.flow_packets('uav1/control')
        delivered = self.mesh.endpoint('uav1', DRONE_PORT + 1)['to_app']
        answered = [self.gcs[1].round_trip(timeout=1.0) for _ in range(10)]
        self.assertTrue(all(answered), 'lost over two hops: %r' % answered)
        self.assertEqual({source for _, source in answered}, {('127.0.0.1', STATION_PORT + 1)})
        self.assertEqual(self.drones[1].sources, {('127.0.0.1', DRONE_PORT + 1)})
        # each round trip is two datagrams, each sent twice on the air (station -> uav0 -> uav1 and back)
        wait_until(lambda: self.flow_packets('uav1/control') >= before + 40, 10, 'the relayed frames in the statistics')
        self.assertGreaterEqual(self.mesh.endpoint('uav1', DRONE_PORT + 1)['to_app'], delivered + 10)

    def test_out_of_range_loses_everything_and_recovers(self):
        self.place_on_line()
        self.wait_relayed()
        wait_until(lambda: self.gcs[1].reachable(), 20, 'a reply from uav1 at 70 m')
        self.mesh.move('uav1', 500.0)
        # the move is applied when the replies stop (three probes in a row unanswered)
        wait_until(lambda: not self.gcs[1].reachable(attempts=3), 10, 'uav1 to stop answering at 500 m')
        sent_before = self.mesh.fresh_statistics() and self.mesh.endpoint(STATION, STATION_PORT + 1)['from_app']
        for k in range(LOST):
            self.gcs[1].send(b'lost-%d' % k)
            time.sleep(0.02)
        # the emulator took every one of them into the mesh ...
        wait_until(lambda: self.mesh.fresh_statistics() and
                   self.mesh.endpoint(STATION, STATION_PORT + 1)['from_app'] >= sent_before + LOST, 10,
                   'the emulator to receive the datagrams sent out of range')
        self.mesh.move('uav1', 70.0)
        back = time.monotonic()
        wait_until(lambda: self.gcs[1].reachable(), 40, 'uav1 to be reachable again at 70 m')
        rospy.loginfo('uav1 reachable again %.1f s after coming back' % (time.monotonic() - back))
        # ... and none of them ever reached the drone, even late
        self.assertEqual(self.drones[1].got(b'lost-'), [])
        answered = [self.gcs[1].round_trip(timeout=1.0) for _ in range(5)]
        self.assertTrue(all(answered), 'lost after recovery: %r' % answered)

    def test_bad_poses_are_ignored(self):
        self.place_on_line()
        wait_until(lambda: self.gcs[0].reachable(), 30, 'a reply from uav0 at 30 m')
        ignored = self.mesh.fresh_statistics()['ignored_poses']['uav0']
        self.mesh.move('uav0', 500.0, frame='map')
        wait_until(lambda: self.mesh.fresh_statistics()['ignored_poses']['uav0'] >= ignored + 1, 10,
                   'the emulator to ignore the pose in another frame')
        self.mesh.move('uav0', float('nan'))
        wait_until(lambda: self.mesh.fresh_statistics()['ignored_poses']['uav0'] >= ignored + 2, 10,
                   'the emulator to ignore the pose that is not finite')
        self.assertEqual(self.mesh.statistics['positions']['uav0'], [30.0, 0.0, 0.0])
        answered = [self.gcs[0].round_trip(timeout=1.0) for _ in range(5)]
        self.assertTrue(all(answered), 'uav0 moved on a bad pose: %r' % answered)

    def flow_packets(self, flow):
        return self.mesh.fresh_statistics()['air']['by_flow'].get(flow, {}).get('packets', 0)


if __name__ == '__main__':
    rospy.init_node('net_sim_mesh_test')
    rostest.rosrun('pegasus_ros', 'net_sim_mesh', MeshTest)
