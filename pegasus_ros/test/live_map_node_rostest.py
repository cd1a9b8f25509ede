#!/usr/bin/env python3
"""rostest: pegasus_live_map on a short simulated survey fed as the image clients' records (two drones, 3 x 3
viewpoints, one image every half second): the images are counted, the live mosaic is drawn on the ground over the
survey, the planned viewpoints are marked by coverage (a viewpoint far from every image is uncovered), bad records
and bad images are refused with their reason while the node goes on, ``~finish`` before the first image answers
an error, after the survey it writes the final map (map_report.json, orthophoto.tif) and answers the same twice,
and a record after the finish is refused."""
import json
import os
import shutil
import tempfile
import threading
import unittest

import numpy as np
import rosgraph
import rospy
import rostest
from geometry_msgs.msg import Point, Point32, PolygonStamped, PoseStamped
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from pegasus_testing.fake_fleet import THESIS_ORIGIN
from pegasus_testing.survey_sim import lawnmower_grid, simulate_survey
from pegasus_testing.wait import wait_until

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIM_CAMERA = os.path.join(ROOT, 'pegasus_uav_ros', 'calibration', 'sim_camera.yaml')
NODE = '/pegasus_live_map'
SURVEY = dict(drones=2, columns=3, rows=3, width=24.0, length=24.0, centre=(10.0, 10.0), seed=4)
FAR_VIEWPOINT = (60.0, 60.0)  # in the region, no image near it
REGION = [(-20.0, -20.0), (70.0, -20.0), (70.0, 70.0), (-20.0, 70.0)]


def record(path, success=True):
    return String(data=json.dumps({'success': success, 'reason': '' if success else 'timeout', 'path': path,
                                   'agent': os.path.basename(path).split('-')[0]}))


def cloud_points(msg):
    data = np.frombuffer(msg.data, dtype=[('x', '<f4'), ('y', '<f4'), ('z', '<f4'), ('rgb', '<u4')])
    return np.column_stack([data['x'], data['y']]).astype(float)


class LiveMapNodeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.base = tempfile.mkdtemp(prefix='pegasus_live_map_test_')
        cls.images = os.path.join(cls.base, 'images')
        cls.truth = simulate_survey(cls.images, SIM_CAMERA, **SURVEY)
        # bad images: no geotag (a plain JPEG), not a JPEG at all
        import cv2
        cv2.imwrite(os.path.join(cls.images, 'uav0-90.jpeg'), np.full((480, 640, 3), 128, np.uint8))
        with open(os.path.join(cls.images, 'uav1-91.jpeg'), 'wb') as stream:
            stream.write(b'\xff\xd8 this is not an image' * 20)
        cls.lock = threading.Lock()
        cls.status, cls.clouds, cls.coverage = None, {}, None
        rospy.Subscriber(NODE + '/status', String, cls.on_status, queue_size=5)
        for name in ('mosaic', 'orthophoto'):
            rospy.Subscriber('/pegasus/live_map/%s' % name, PointCloud2, cls.on_cloud, callback_args=name,
                             queue_size=2)
        rospy.Subscriber('/pegasus/live_map/coverage', MarkerArray, cls.on_coverage, queue_size=2)
        cls.records = {ns: rospy.Publisher('/%s/image_transfer' % ns, String, queue_size=20) for ns in ('uav0', 'uav1')}
        cls.origin = rospy.Publisher('/local_xy_origin', PoseStamped, queue_size=1, latch=True)
        cls.plan = rospy.Publisher('/pegasus/grid_markers', MarkerArray, queue_size=1, latch=True)
        cls.region = rospy.Publisher('/pegasus/region', PolygonStamped, queue_size=1, latch=True)
        rospy.wait_for_service(NODE + '/finish', timeout=60)
        cls.finish = rospy.ServiceProxy(NODE + '/finish', Trigger)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.base, ignore_errors=True)
        shutil.rmtree(rospy.get_param('~out_dir'), ignore_errors=True)

    @classmethod
    def on_status(cls, msg):
        with cls.lock:
            cls.status = json.loads(msg.data)

    @classmethod
    def on_cloud(cls, msg, name):
        with cls.lock:
            cls.clouds[name] = msg

    @classmethod
    def on_coverage(cls, msg):
        with cls.lock:
            cls.coverage = msg

    def current(self):
        with self.lock:
            return dict(self.status or {})

    def connected(self, publisher):
        return publisher.get_num_connections() > 0

    def publish_inputs(self):
        origin = PoseStamped()
        origin.header.frame_id = 'pegasus_map'
        origin.pose.position.y, origin.pose.position.x, origin.pose.position.z = THESIS_ORIGIN
        origin.pose.orientation.w = 1.0
        self.origin.publish(origin)
        viewpoints = lawnmower_grid(SURVEY['width'], SURVEY['length'], SURVEY['columns'], SURVEY['rows'],
                                    SURVEY['centre']) + [FAR_VIEWPOINT]
        marker = Marker(ns='viewpoints', type=Marker.POINTS, points=[Point(x=x, y=y) for x, y in viewpoints])
        marker.header.frame_id = 'pegasus_map'
        self.plan.publish(MarkerArray(markers=[marker]))
        region = PolygonStamped()
        region.header.frame_id = 'pegasus_map'
        region.polygon.points = [Point32(x=x, y=y) for x, y in REGION]
        self.region.publish(region)
        return viewpoints

    def send(self, name, success=True):
        self.records[name.split('-')[0]].publish(record(os.path.join(self.images, name), success))

    def test_a_survey_grows_the_live_map_and_finishes_it(self):
        for publisher in self.records.values():
            wait_until(lambda p=publisher: self.connected(p), 30, 'the node subscribing to the records')
        wait_until(lambda: self.current().get('state') == 'waiting', 30, 'the first status')

        # before any image: ~finish answers an error, the node goes on
        answer = self.finish()
        self.assertFalse(answer.success)
        self.assertIn('no image', answer.message)

        viewpoints = self.publish_inputs()
        wait_until(lambda: all(self.connected(p) for p in (self.origin, self.plan, self.region)), 30,
                   'the node subscribing to the origin, the plan and the region')
        rospy.sleep(0.5)  # the latched inputs delivered

        good = [t['name'] for t in self.truth]
        # bad records among the good images: not JSON, no path, a failed transfer (not an image: not counted)
        self.records['uav0'].publish(String(data='{not json'))
        self.records['uav1'].publish(String(data=json.dumps({'success': True})))
        self.send('uav0-77.jpeg', success=False)
        for index, name in enumerate(good):
            self.send(name)
            if index == 2:
                self.send('uav0-90.jpeg')   # no geotag
                self.send('uav1-91.jpeg')   # not a JPEG
            rospy.sleep(0.5)
        self.send(good[0])  # heard again (a latched record): counted once

        def counted():
            records = self.current().get('records') or {}
            refused = sum((records.get('refused') or {}).values())
            return records.get('accepted') == len(good) and refused >= 4 and records.get('queued') == 0
        wait_until(counted, 60, 'every record counted', describe=lambda: json.dumps(self.current()))
        status = self.current()
        self.assertEqual(status['state'], 'running')
        refused = status['records']['refused']
        self.assertEqual(refused.get('bad record (not JSON)'), 1, refused)
        self.assertEqual(refused.get('bad record (no path)'), 1, refused)
        skipped = {reason: count for reason, count in refused.items() if not reason.startswith('bad record')}
        self.assertEqual(sum(skipped.values()), 2, refused)  # the two bad images, each with the engine's reason
        self.assertEqual(status['records']['received'], len(good) + 6)

        # the live mosaic on the ground over the survey (pegasus_map, near the viewpoints)
        wait_until(lambda: 'mosaic' in self.clouds, 60, 'the live mosaic drawn')
        with self.lock:
            mosaic = self.clouds['mosaic']
        self.assertEqual(mosaic.header.frame_id, 'pegasus_map')
        points = cloud_points(mosaic)
        self.assertGreater(len(points), 100)
        centre = np.array(SURVEY['centre'])
        self.assertLess(np.linalg.norm(points.mean(axis=0) - centre), 6.0)
        for x, y in viewpoints[:-1]:
            self.assertLess(np.min(np.hypot(points[:, 0] - x, points[:, 1] - y)), 2.0, (x, y))
        self.assertGreater(np.min(np.hypot(points[:, 0] - FAR_VIEWPOINT[0], points[:, 1] - FAR_VIEWPOINT[1])), 10.0)

        # coverage: every planned viewpoint marked; the far one uncovered, those under the images not
        def marked():
            with self.lock:
                array = self.coverage
            if array is None:
                return None
            found = {}
            for marker in array.markers:
                if marker.action == Marker.ADD:
                    for p in marker.points:
                        found[(round(p.x, 2), round(p.y, 2))] = marker.ns.split('/')[-1]
            return found if len(found) == len(viewpoints) else None
        found = wait_until(marked, 60, 'the coverage markers of every viewpoint')
        self.assertEqual(found[(round(FAR_VIEWPOINT[0], 2), round(FAR_VIEWPOINT[1], 2))], 'uncovered')
        under = [found[(round(x, 2), round(y, 2))] for x, y in viewpoints[:-1]]
        self.assertTrue(all(s in ('imaged', 'registered') for s in under), under)

        # the final map, from ~finish; the same answer twice; images after it refused
        answer = self.finish()
        self.assertTrue(answer.success, answer.message)
        out_dir = rospy.get_param('~out_dir')
        self.assertIn(out_dir, answer.message)
        report = json.load(open(os.path.join(out_dir, 'map_report.json')))
        self.assertEqual(report['images_total'], len(good))
        self.assertGreaterEqual(report['images_registered'], 0.9 * len(good))
        self.assertTrue(os.path.isfile(os.path.join(out_dir, 'orthophoto.tif')))
        again = self.finish()
        self.assertEqual((again.success, again.message), (answer.success, answer.message))
        wait_until(lambda: self.current().get('state') == 'finished', 30, 'the finished status')
        self.assertEqual(self.current()['final']['images_registered'], report['images_registered'])
        self.send(good[-1].replace('.jpeg', '-late.jpeg'))
        wait_until(lambda: (self.current()['records']['refused'] or {}).get('after the finish') == 1, 30,
                   'a record after the finish refused')
        self.assertTrue(rosgraph.Master('/live_map_test').lookupNode(NODE))  # still alive


if __name__ == '__main__':
    rospy.init_node('live_map_test')
    rostest.rosrun('pegasus_ros', 'live_map_node', LiveMapNodeTest)
