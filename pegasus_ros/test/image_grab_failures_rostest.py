#!/usr/bin/env python3
"""rostest: grab_image fails with a reason, within its timeout and without a file, when the drone's image
server is silent, answers ERR, sends garbage, or breaks off the transfer."""
import json
import os
import shutil
import socket
import threading
import time
import unittest

import rospy
import rostest
from std_msgs.msg import String
from std_srvs.srv import Trigger

from pegasus_uav_ros.protocol.messages import Codec, ImageCommand, ImageRequest, make_image_message

CODEC = Codec()
TIMEOUT, MAX_RETRIES = 0.2, 2  # as in image_grab_failures.test


def silent(datagram):
    return []


def erring(datagram):
    return [CODEC.encode(make_image_message(ImageCommand.ERR, data=b'no camera frame newer than the request'))]


def noisy(datagram):
    return [os.urandom(200), datagram[:10], b'\xff' * 1200]


def broken(datagram):
    """REPLY with 5 packets, then only packets 0 and 1 ever come: the transfer breaks off."""
    request = CODEC.decode(datagram, ImageRequest)
    if request.command == ImageCommand.REQUEST:
        reply = make_image_message(ImageCommand.REPLY, total_pkts=5)
        reply.token = request.token
        return [CODEC.encode(reply)]
    if request.pkt_no < 2:
        chunk = make_image_message(ImageCommand.PKT, total_pkts=5, pkt_no=request.pkt_no, data=b'\xff\xd8' * 400)
        chunk.token = request.token
        return [CODEC.encode(chunk)]
    return []


class FakePublisher(threading.Thread):
    def __init__(self, port, respond):
        threading.Thread.__init__(self, daemon=True)
        self.respond = respond
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(('127.0.0.1', port))
        self.received = 0

    def run(self):
        while True:
            datagram, source = self.sock.recvfrom(65535)
            self.received += 1
            for reply in self.respond(datagram):
                self.sock.sendto(reply, source)


class ImageGrabFailuresTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.fakes = {}
        for name, port, respond in (('silent', 27461, silent), ('erring', 27462, erring),
                                    ('noisy', 27463, noisy), ('broken', 27464, broken)):
            cls.fakes[name] = FakePublisher(port, respond)
            cls.fakes[name].start()

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(rospy.get_param('~save_directory'), ignore_errors=True)

    def grab(self, namespace):
        service = '/%s/grab_image' % namespace
        rospy.wait_for_service(service, timeout=30)
        started = time.monotonic()
        response = rospy.ServiceProxy(service, Trigger)()
        return response, time.monotonic() - started

    def assert_no_file(self):
        directory = rospy.get_param('~save_directory')
        self.assertEqual(os.listdir(directory) if os.path.isdir(directory) else [], [])

    def assert_failed(self, namespace, reason, attempts_bound):
        response, elapsed = self.grab(namespace)
        self.assertFalse(response.success)
        self.assertIn(reason, response.message)
        # it gives up after its retries: (max_retries + 1) waits of at most `timeout`, plus slack
        self.assertLess(elapsed, attempts_bound * TIMEOUT + 2.0)
        self.assert_no_file()
        record = json.loads(rospy.wait_for_message('/%s/image_transfer' % namespace, String, timeout=10).data)
        self.assertFalse(record['success'])
        self.assertIn(reason, record['reason'])
        return record

    def test_silent_publisher(self):
        record = self.assert_failed('silent', 'no REPLY to REQUEST after 3 attempts', MAX_RETRIES + 1)
        self.assertEqual(record['request_attempts'], MAX_RETRIES + 1)

    def test_erring_publisher(self):
        self.assert_failed('erring', 'ERR to REQUEST: no camera frame newer than the request', 1)

    def test_garbage_publisher(self):
        record = self.assert_failed('noisy', 'no REPLY to REQUEST', MAX_RETRIES + 1)
        self.assertEqual(record['invalid'], 3 * (MAX_RETRIES + 1))

    def test_broken_off_transfer(self):
        # packets 2..4 are each asked 1 + max_retries times with a doubling timeout, capped at `timeout`
        self.assert_failed('broken', 'not received after 3 requests', 2 * (MAX_RETRIES + 1))


if __name__ == '__main__':
    rospy.init_node('image_grab_failures_test')
    rostest.rosrun('pegasus_ros', 'image_grab_failures', ImageGrabFailuresTest)
