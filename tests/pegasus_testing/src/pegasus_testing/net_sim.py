"""Shared by the pegasus_net_sim rostests: applications on both sides of the emulator (loopback only), pose
publishers for the drones and the emulator's statistics."""
import json
import socket
import threading
import time

import rospy
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Bool, String

from pegasus_testing.wait import wait_until


class DroneApp:
    """A drone-side application on 127.0.0.1:port that answers every datagram to its source with b'echo:' +
    the datagram, and remembers what it got and from where."""

    def __init__(self, port):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(('127.0.0.1', port))
        self.sock.settimeout(0.2)
        self.received = []
        self.sources = set()
        self.lock = threading.Lock()
        threading.Thread(target=self._run, daemon=True).start()

    def _run(self):
        while not rospy.is_shutdown():
            try:
                data, source = self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            with self.lock:
                self.received.append(data)
                self.sources.add(source)
            self.sock.sendto(b'echo:' + data, source)

    def got(self, prefix):
        with self.lock:
            return [d for d in self.received if d.startswith(prefix)]


class GcsApp:
    """The GCS side of one drone's control flow: sends to the emulator's station port, listens on its own."""

    def __init__(self, listen_port, send_port):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(('127.0.0.1', listen_port))
        self.send_port = send_port
        self.counter = 0

    def send(self, payload):
        self.sock.sendto(payload, ('127.0.0.1', self.send_port))

    def round_trip(self, timeout=0.5, tag=b'probe'):
        """(round-trip seconds, source address of the reply), or None when no reply came in time."""
        self.counter += 1
        payload = b'%s-%d' % (tag, self.counter)
        start = time.monotonic()
        self.send(payload)
        deadline = start + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            self.sock.settimeout(remaining)
            try:
                data, source = self.sock.recvfrom(65536)
            except socket.timeout:
                return None
            if data == b'echo:' + payload:
                return time.monotonic() - start, source

    def reachable(self, attempts=1, timeout=0.3):
        for _ in range(attempts):
            if self.round_trip(timeout):
                return True
        return False


class Mesh:
    """The test's view of the emulator: drone poses, readiness, statistics."""

    def __init__(self, drones, emulator='/pegasus_net_sim'):
        # a queue of one would drop a pose published right after another before it is sent
        self.pose_pubs = {d: rospy.Publisher('/%s/ground_truth/pose' % d, PoseStamped, queue_size=10, latch=True)
                          for d in drones}
        self.statistics = None
        self.statistics_count = 0
        self.ready = False
        rospy.Subscriber(emulator + '/statistics', String, self._on_statistics, queue_size=1)
        rospy.Subscriber(emulator + '/ready', Bool, self._on_ready, queue_size=1)

    def _on_statistics(self, msg):
        self.statistics = json.loads(msg.data)
        self.statistics_count += 1

    def _on_ready(self, msg):
        self.ready = msg.data

    def move(self, drone, x, y=0.0, z=0.0, frame='world'):
        msg = PoseStamped()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = frame
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
        msg.pose.orientation.w = 1.0
        self.pose_pubs[drone].publish(msg)

    def wait_ready(self, timeout=90):
        wait_until(lambda: self.ready, timeout, 'the emulator to be ready')

    def fresh_statistics(self, timeout=10):
        """A statistics message published after this call."""
        count = self.statistics_count
        wait_until(lambda: self.statistics_count > count + 1, timeout, 'statistics')
        return self.statistics

    def route(self, source, destination):
        for route in (self.statistics or {}).get('routes', {}).get(source, []):
            if route['destination'] == destination:
                return route
        return None

    def endpoint(self, node, port):
        for endpoint in (self.statistics or {}).get('endpoints', []):
            if endpoint['node'] == node and endpoint['port'] == port:
                return endpoint
        raise AssertionError('no endpoint %s:%d in the statistics' % (node, port))
