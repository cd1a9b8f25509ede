#!/usr/bin/env python3
"""rostest: drones hosted by pegasus_sim_fleet fly a mission with pegasus_controller and the image clients.

Each hosted drone is its own mavros (state, local pose, GPS), ground truth and camera to an outside observer;
the mission (paths published here, start_mission_no_plan) completes with one geotagged JPEG per viewpoint at
the drone's GPS fix; the host streams setpoints to every vehicle at more than PX4's 2 Hz, never a gap of a second.
Every hosted commander and image server speaks the signed framing (the controller and the image clients, hosted
in one pegasus_image_clients process, hold the key): an unsigned or forged datagram gets no answer and is counted
on /diagnostics under the hosted node's name; each hosted image client publishes its drone's transfer records.
"""
import json
import math
import os
import shutil
import socket
import time
import unittest

import exifread
import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from mavros_msgs.msg import State
from nav_msgs.msg import Path
from sensor_msgs.msg import Image, NavSatFix
from std_msgs.msg import String
from std_srvs.srv import Trigger

from pegasus_ros.motion.poses import Pose, pose_to_msg
from pegasus_testing import fuzzing
from pegasus_testing.diagnostics_watch import DiagnosticsWatch
from pegasus_testing.wait import wait_until
from pegasus_uav_ros.geodesy import PegasusMapFrame
from pegasus_uav_ros.protocol import messages as m

ORIGIN = (14.081104, 100.612743, 7.0)
DRONES = ('uav0', 'uav1', 'uav2')
COMMANDER_PORT, IMAGE_PORT = 16700, 16710  # drone 0's (sim_fleet_host.test)


def path_of(index, hover=15.0):
    x0 = 12.0 * index
    return [Pose(x0, 8.0, hover, 0.0), Pose(x0 + 8.0, 8.0, hover, 0.0), Pose(x0 + 8.0, 16.0, hover, 0.0)]


def exif_degrees(tags, key):
    d, m, s = [float(v.num) / float(v.den) for v in tags['GPS GPS%s' % key].values]
    value = d + m / 60.0 + s / 3600.0
    return -value if str(tags['GPS GPS%sRef' % key]) in ('S', 'W') else value


class SimFleetHostTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.states, cls.statistics = [], []
        rospy.Subscriber('/pegasus/mission/state', String, lambda m: cls.states.append(json.loads(m.data)))
        rospy.Subscriber('/pegasus_sim_fleet/statistics', String, lambda m: cls.statistics.append(json.loads(m.data)))
        cls.diagnostics = DiagnosticsWatch()
        cls.origin_pub = rospy.Publisher('/local_xy_origin', PoseStamped, queue_size=1, latch=True)
        origin = PoseStamped()
        origin.header.frame_id = '/far_field'
        origin.pose.position.y, origin.pose.position.x, origin.pose.position.z = ORIGIN
        cls.origin_pub.publish(origin)
        cls.path_pubs = []
        for index, name in enumerate(DRONES):
            path = Path()
            path.header.frame_id = 'pegasus_map'
            path.poses = [pose_to_msg(p, 'pegasus_map') for p in path_of(index)]
            pub = rospy.Publisher('/pegasus/%s/path' % name, Path, queue_size=1, latch=True)
            pub.publish(path)
            cls.path_pubs.append(pub)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(rospy.get_param('~save_directory'), ignore_errors=True)

    def describe(self):
        return 'last mission state: %s' % (json.dumps(self.states[-1]) if self.states else 'none')

    def test_a_hosted_drone_drops_unsigned_and_forged_datagrams_and_counts_them(self):
        wait_until(lambda: self.diagnostics.latest('/uav1/pegasus_commander'), 60, 'the host\'s diagnostics')
        other_key = fuzzing.ReferenceSigner(bytes(range(1, 33)))
        heartbeat = m.make_heartbeat(int(time.time())).SerializeToString()
        image_request = m.make_image_message(m.ImageCommand.REQUEST, data=b'12345678').SerializeToString()
        attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.addCleanup(attacker.close)
        attacker.bind(('127.0.0.1', 0))
        attacker.settimeout(0.5)
        for _ in range(5):
            attacker.sendto(m.Codec().encode(m.make_heartbeat(int(time.time()))), ('127.0.0.1', COMMANDER_PORT + 1))
            attacker.sendto(other_key.sign(0, 0, heartbeat), ('127.0.0.1', COMMANDER_PORT + 1))
            attacker.sendto(m.Codec().encode(m.make_image_message(m.ImageCommand.REQUEST, data=b'12345678')),
                            ('127.0.0.1', IMAGE_PORT + 1))
            attacker.sendto(other_key.sign(0, 2, image_request), ('127.0.0.1', IMAGE_PORT + 1))
        for name in ('/uav1/pegasus_commander', '/uav1/pegasus_image_publisher'):
            values = self.diagnostics.wait_for(name, lambda v: int(v['unsigned']) >= 5 and int(v['bad_tag']) >= 5,
                                               20, '%s to count 5 unsigned and 5 forged datagrams' % name)
            self.assertTrue(values['framing'].startswith('signed (key '), values)
        with self.assertRaises(socket.timeout):  # not a single answer to any of them
            attacker.recvfrom(65535)
        other = self.diagnostics.latest('/uav2/pegasus_commander')
        self.assertEqual((int(other['unsigned']), int(other['bad_tag'])), (0, 0), other)

    def test_hosted_drones_fly_a_mission_and_serve_their_images(self):
        for name in DRONES:  # every drone looks like its own mavros, ground truth and camera
            rospy.wait_for_message('/%s/mavros/state' % name, State, timeout=60)
            rospy.wait_for_message('/%s/mavros/global_position/global' % name, NavSatFix, timeout=30)
            rospy.wait_for_message('/%s/ground_truth/pose' % name, PoseStamped, timeout=30)
            rospy.wait_for_service('/%s/mavros/set_mode' % name, timeout=30)
            rospy.wait_for_service('/%s/grab_image' % name, timeout=60)
        image = rospy.wait_for_message('/uav1/camera/image_raw', Image, timeout=30)
        self.assertEqual(image.header.frame_id, 'uav1/camera')
        rospy.wait_for_service('/start_mission_no_plan', timeout=60)
        start = rospy.ServiceProxy('/start_mission_no_plan', Trigger)
        wait_until(lambda: start().success, 60, 'start_mission_no_plan to be accepted', self.describe)
        report = wait_until(lambda: self.states and self.states[-1].get('state') == 'IDLE'
                            and self.states[-1].get('report'), 360, 'the mission report', self.describe)
        self.assertEqual(report['result'], 'completed', report['reason'])
        frame = PegasusMapFrame(*ORIGIN)
        directory = rospy.get_param('~save_directory')
        for index, name in enumerate(DRONES):
            entry = report['agents'][name]
            self.assertEqual((entry['images'], entry['images_failed']), (3, 0), entry)
            for number, pose in enumerate(path_of(index)):
                path = os.path.join(directory, '%s-%d.jpeg' % (name, number))
                with open(path, 'rb') as stream:
                    tags = exifread.process_file(stream, details=False)
                x, y = frame.to_map(exif_degrees(tags, 'Latitude'), exif_degrees(tags, 'Longitude'))
                self.assertLess(math.hypot(x - pose.x, y - pose.y), 1.5, '%s geotagged at (%.1f, %.1f), viewpoint %s'
                                % (path, x, y, pose))
        for name in DRONES:  # the controller and the image clients were heard, signed
            for node in ('pegasus_commander', 'pegasus_image_publisher', 'pegasus_image_subscriber'):
                values = self.diagnostics.latest('/%s/%s' % (name, node))
                self.assertTrue(values['framing'].startswith('signed (key ') and int(values['accepted']) > 0, values)
        for name in DRONES:  # each hosted image client publishes its drone's transfer records, as the node would
            record = json.loads(rospy.wait_for_message('/%s/image_transfer' % name, String, timeout=10).data)
            self.assertEqual((record['agent'], record['success']), (name, True), record)
        flying = [s for s in self.statistics if all(s['setpoint_rate_hz'].values())]
        self.assertTrue(flying, 'no statistics of the host while the drones flew: %s' % self.statistics[-2:])
        for figures in flying:
            for name, rate in figures['setpoint_rate_hz'].items():
                # what PX4 needs: more than 2 Hz to stay in OFFBOARD, no gap of COM_OF_LOSS_T (1 s); the rate
                # reached on this machine is a figure of fleet_benchmark.py
                self.assertGreater(rate, 2.0, '%s setpoints at %.1f Hz' % (name, rate))
                self.assertLess(figures['setpoint_gap_max_s'][name], 1.0, '%s: a setpoint gap of COM_OF_LOSS_T' % name)


if __name__ == '__main__':
    rospy.init_node('sim_fleet_host_test')
    rostest.rosrun('pegasus_ros', 'sim_fleet_host', SimFleetHostTest)
