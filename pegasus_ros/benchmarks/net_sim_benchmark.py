#!/usr/bin/env python3
"""Figures of pegasus_net_sim (issue 8), measured on this machine through the real node:

- median / p95 round-trip time of small datagrams at one hop (30 m) and at two hops (70 m, relayed);
- loss of a stream of 1000-byte datagrams at 200/s over two hops;
- time until a drone that left range (long enough for OLSR to drop it) is reachable again after it returns;
- the emulator's CPU use (percent of one core) idle and under a 3-drone mission load: poses at 50 Hz,
  control heartbeats at 1 Hz per drone, and a stop-and-wait image transfer of 1000-byte chunks.

Starts its own roscore on a free port and the node with ports shifted by --port-offset (loopback only).
Run: ./pegasus env python pegasus_ros/benchmarks/net_sim_benchmark.py
"""
import argparse
import json
import math
import os
import signal
import socket
import statistics
import subprocess
import sys
import threading
import time

from pegasus_testing.measure import free_port


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q / 100.0 * (len(ordered) - 1))))]


def cpu_seconds(pid):
    with open('/proc/%d/stat' % pid) as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def thread_cpu_seconds(pid):
    """{thread name: CPU seconds} of a process (threads of the same name added up)."""
    result = {}
    for tid in os.listdir('/proc/%d/task' % pid):
        try:
            with open('/proc/%d/task/%s/comm' % (pid, tid)) as stream:
                name = stream.read().strip()
            result[name] = result.get(name, 0.0) + cpu_seconds_of('/proc/%d/task/%s/stat' % (pid, tid))
        except OSError:
            continue
    return result


def cpu_seconds_of(path):
    with open(path) as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class Echo:
    """Drone-side application: answers every datagram to its source (image requests with a 1000-byte chunk)."""

    def __init__(self, port):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.bind(('127.0.0.1', port))
        self.received = 0
        self.stream_seen = set()
        threading.Thread(target=self.run, daemon=True).start()

    def run(self):
        while True:
            data, source = self.sock.recvfrom(65536)
            self.received += 1
            if data.startswith(b'stream'):
                self.stream_seen.add(data[:16])
                continue
            if data.startswith(b'img'):
                self.sock.sendto(data[:16].ljust(1000, b'x'), source)
            else:
                self.sock.sendto(data, source)


class Client:
    def __init__(self, listen, send):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(('127.0.0.1', listen))
        self.target = ('127.0.0.1', send)
        self.lock = threading.Lock()
        self.n = 0

    def round_trip(self, size=64, timeout=0.5, kind=b'ping'):
        with self.lock:
            self.n += 1
            tag = (b'%s%010d' % (kind, self.n))[:16].ljust(16, b'-')
            start = time.perf_counter()
            self.sock.sendto(tag.ljust(size, b'.'), self.target)
            deadline = start + timeout
            while True:
                remaining = deadline - time.perf_counter()
                if remaining <= 0:
                    return None
                self.sock.settimeout(remaining)
                try:
                    data = self.sock.recv(65536)
                except socket.timeout:
                    return None
                if data[:16] == tag:
                    return time.perf_counter() - start


class Bench:
    def __init__(self, args):
        self.args = args
        self.offset = args.port_offset
        self.processes = []

    def start(self):
        import rospy
        from geometry_msgs.msg import PoseStamped
        from std_msgs.msg import Bool, String
        master_port = free_port()
        env = dict(os.environ, ROS_MASTER_URI='http://127.0.0.1:%d' % master_port)
        os.environ['ROS_MASTER_URI'] = env['ROS_MASTER_URI']
        self.processes.append(subprocess.Popen(['roscore', '-p', str(master_port)], env=env,
                                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                               start_new_session=True))
        time.sleep(3.0)
        o = self.offset
        self.node = subprocess.Popen(
            ['rosrun', 'pegasus_ros', 'pegasus_net_sim.py', '__name:=pegasus_net_sim', '_count:=3',
             '_port_offset:=%d' % o, '_trace_source_port:=%d' % (1999 + o), '_trace_port:=%d' % (2999 + o),
             '_statistics_prefix:=/tmp/net_sim_benchmark'],
            env=env, stdout=subprocess.DEVNULL if not self.args.verbose else None, stderr=subprocess.STDOUT,
            start_new_session=True)
        self.processes.append(self.node)
        rospy.init_node('net_sim_benchmark', disable_signals=True)
        self.rospy = rospy
        self.positions = {'uav0': [30.0, 0.0, 20.0], 'uav1': [35.0, 5.0, 20.0], 'uav2': [20.0, -10.0, 20.0]}
        self.pose_lock = threading.Lock()
        self.pose_pubs = {d: rospy.Publisher('/%s/ground_truth/pose' % d, PoseStamped, queue_size=1)
                          for d in self.positions}
        self.PoseStamped = PoseStamped
        self.statistics = None
        self.ready = threading.Event()
        rospy.Subscriber('/pegasus_net_sim/ready', Bool, lambda m: m.data and self.ready.set())
        rospy.Subscriber('/pegasus_net_sim/statistics', String,
                         lambda m: setattr(self, 'statistics', json.loads(m.data)))
        threading.Thread(target=self.publish_poses, daemon=True).start()
        self.drones = [Echo(4444 + i + o) for i in range(3)]
        self.images = [Echo(7400 + i + o) for i in range(3)]
        self.control = [Client(6444 + i + o, 3444 + i + o) for i in range(3)]
        self.image_clients = [Client(8200 + i + o, 7200 + i + o) for i in range(3)]
        started = time.monotonic()
        if not self.ready.wait(timeout=180):
            raise SystemExit('the emulator did not get ready in 180 s')
        print('start-up until ready: %.1f s' % (time.monotonic() - started))

    def publish_poses(self):
        rate = self.rospy.Rate(50)
        while not self.rospy.is_shutdown():
            with self.pose_lock:
                positions = {d: list(p) for d, p in self.positions.items()}
            for drone, (x, y, z) in positions.items():
                msg = self.PoseStamped()
                msg.header.stamp = self.rospy.Time.now()
                msg.header.frame_id = 'world'
                msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
                msg.pose.orientation.w = 1.0
                self.pose_pubs[drone].publish(msg)
            rate.sleep()

    def place(self, **positions):
        with self.pose_lock:
            for drone, position in positions.items():
                self.positions[drone] = list(position)

    def route(self, source, destination):
        for r in (self.statistics or {}).get('routes', {}).get(source, []):
            if r['destination'] == destination:
                return r
        return None

    def wait(self, condition, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            time.sleep(0.1)
        return False

    def rtt(self, client, count):
        times, lost = [], 0
        for _ in range(count):
            t = client.round_trip(timeout=0.5)
            if t is None:
                lost += 1
            else:
                times.append(t * 1000.0)
            time.sleep(0.02)
        return times, lost

    def report_rtt(self, label, times, lost):
        if not times:
            print('%s: no reply' % label)
            return
        print('%s: median %.2f ms, p95 %.2f ms, max %.2f ms, %d of %d lost'
              % (label, statistics.median(times), percentile(times, 95), max(times), lost, len(times) + lost))

    def run(self):
        a = self.args
        # geometry: uav0 at 30 m (one hop); uav1 half-way at 35 m; uav2 at 70 m (two hops through uav1)
        self.place(uav0=(30.0, 0.0, 0.0), uav1=(35.0, 5.0, 0.0), uav2=(70.0, 0.0, 0.0))
        if not self.wait(lambda: (self.route('control_station', 'uav2') or {}).get('hops') == 2, 30):
            print('warning: no two-hop route to uav2 after 30 s: %s' % self.route('control_station', 'uav2'))
        idle_cpu = self.cpu_during(5.0)
        print('CPU idle (3 drones, poses at 50 Hz, OLSR only): %.1f %% of one core' % idle_cpu)
        self.control[0].round_trip()
        self.report_rtt('RTT one hop, 30 m, 64 B', *self.rtt(self.control[0], a.rtt_count))
        route = self.route('control_station', 'uav2')
        self.control[2].round_trip()
        self.report_rtt('RTT two hops, 70 m via %s, 64 B' % (route or {}).get('next_hop'),
                        *self.rtt(self.control[2], a.rtt_count))
        self.stream_loss()
        self.recovery()
        self.mission_cpu(self.args.image_rate)
        self.mission_cpu(None)
        self.mission_cpu(None, window=16)

    def cpu_during(self, seconds):
        """Percent of one core used by the node over ``seconds``; also prints the split by thread."""
        pid = self.emulator_pid()
        c0, threads0, t0 = cpu_seconds(pid), thread_cpu_seconds(pid), time.monotonic()
        time.sleep(seconds)
        elapsed = time.monotonic() - t0
        threads = thread_cpu_seconds(pid)
        split = sorted(((100.0 * (v - threads0.get(k, 0.0)) / elapsed, k) for k, v in threads.items()), reverse=True)
        print('    by thread: %s' % ', '.join('%s %.1f %%' % (k, v) for v, k in split if v >= 0.5))
        return 100.0 * (cpu_seconds(pid) - c0) / elapsed

    def emulator_pid(self):
        """rosrun execs the node's script: the Python process is the child of rosrun's shell or rosrun."""
        pid = self.node.pid
        for _ in range(3):
            with open('/proc/%d/cmdline' % pid, 'rb') as stream:
                if b'pegasus_net_sim.py' in stream.read() and self._is_python(pid):
                    return pid
            children = open('/proc/%d/task/%d/children' % (pid, pid)).read().split()
            if not children:
                break
            pid = int(children[0])
        return pid

    @staticmethod
    def _is_python(pid):
        return 'python' in os.path.basename(os.readlink('/proc/%d/exe' % pid))

    def stream_loss(self):
        a = self.args
        client, drone = self.control[2], self.drones[2]
        drone.stream_seen.clear()
        count = int(a.stream_rate * a.stream_seconds)
        start = time.perf_counter()
        for k in range(count):
            client.sock.sendto((b'stream%010d' % k).ljust(1000, b's'), client.target)
            next_at = start + (k + 1) / a.stream_rate
            delay = next_at - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        time.sleep(1.0)
        got = len(drone.stream_seen)
        print('stream 1000 B at %d/s for %.0f s over two hops: %d of %d delivered, loss %.2f %%'
              % (a.stream_rate, a.stream_seconds, got, count, 100.0 * (count - got) / count))

    def fresh_statistics(self):
        seen = self.statistics
        self.wait(lambda: self.statistics is not seen, 5)
        return self.statistics

    def recovery(self):
        """Out of range until OLSR has dropped the route (its neighbour hold time), then back at 30 m."""
        times = []
        for _ in range(self.args.recovery_repeats):
            self.place(uav0=(30.0, 0.0, 0.0))
            self.wait(lambda: self.control[0].round_trip(timeout=0.3) is not None, 30)
            self.place(uav0=(500.0, 0.0, 0.0))
            gone = time.monotonic()
            self.wait(lambda: self.control[0].round_trip(timeout=0.2) is None, 10)
            dropped = self.wait(lambda: self.fresh_statistics() and
                                self.route('control_station', 'uav0') is None, 30)
            route_gone = time.monotonic() - gone
            self.place(uav0=(30.0, 0.0, 0.0))
            back = time.monotonic()
            ok = self.wait(lambda: self.control[0].round_trip(timeout=0.05) is not None, 60)
            times.append(time.monotonic() - back if ok else math.inf)
            print('  left range: OLSR dropped the route after %.1f s%s; reachable %.2f s after coming back'
                  % (route_gone, '' if dropped else ' (not dropped)', times[-1]))
        print('time to reachable again after leaving range: median %.2f s, max %.2f s (%d runs)'
              % (statistics.median(times), max(times), len(times)))

    def mission_cpu(self, image_rate, window=1):
        """3 drones flying circles within range, heartbeats at 1 Hz each, one image transfer: stop-and-wait
        paced at ``image_rate`` chunks per second (None: as fast as the round trips allow), or with ``window``
        requests outstanding (as pegasus_image_subscriber's client, window 16)."""
        stop = threading.Event()
        counts = {'chunks': 0, 'heartbeats': 0, 'lost': 0}
        heartbeat_rtts = []

        def fly():
            t0 = time.monotonic()
            while not stop.is_set():
                t = time.monotonic() - t0
                self.place(**{d: (25.0 * math.cos(0.05 * t + k) + 5 * k, 25.0 * math.sin(0.05 * t + k), 30.0)
                              for k, d in enumerate(('uav0', 'uav1', 'uav2'))})
                time.sleep(0.02)

        def heartbeats():
            while not stop.is_set():
                for client in self.control:
                    rtt = client.round_trip(size=300, timeout=0.5)
                    if rtt is None:
                        counts['lost'] += 1
                    else:
                        heartbeat_rtts.append(rtt * 1000.0)
                    counts['heartbeats'] += 1
                stop.wait(1.0)

        def images_windowed():
            client = self.image_clients[0]
            client.sock.settimeout(0.5)
            sent = 0
            while not stop.is_set():
                while sent - counts['chunks'] < window:
                    client.sock.sendto((b'img%013d' % sent).ljust(40, b'.'), client.target)
                    sent += 1
                try:
                    client.sock.recv(65536)
                    counts['chunks'] += 1
                except socket.timeout:
                    counts['lost'] += sent - counts['chunks']
                    sent = counts['chunks']

        def images():
            k = 0
            start = time.perf_counter()
            while not stop.is_set():
                client = self.image_clients[(k // 500) % 3]
                if client.round_trip(size=40, timeout=0.5, kind=b'img') is None:
                    counts['lost'] += 1
                counts['chunks'] += 1
                k += 1
                if image_rate:
                    delay = start + k / image_rate - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)

        self.place(uav0=(30.0, 0.0, 30.0), uav1=(0.0, 30.0, 30.0), uav2=(-30.0, 0.0, 30.0))
        self.wait(lambda: all(self.route('control_station', d) for d in ('uav0', 'uav1', 'uav2')), 30)
        threads = [threading.Thread(target=f, daemon=True)
                   for f in (fly, heartbeats, images if window == 1 else images_windowed)]
        for thread in threads:
            thread.start()
        time.sleep(2.0)
        chunks0 = counts['chunks']
        cpu = self.cpu_during(self.args.mission_seconds)
        rate = (counts['chunks'] - chunks0) / self.args.mission_seconds
        stop.set()
        for thread in threads:
            thread.join(timeout=2)
        print('CPU during a 3-drone mission load (%.0f s: poses 50 Hz x 3, heartbeats 1 Hz x 3, image chunks '
              '%.0f/s of 1000 B, %s): %.1f %% of one core; %d datagrams unanswered of %d'
              % (self.args.mission_seconds, rate, 'window %d' % window if window > 1 else
                 'paced' if image_rate else 'stop-and-wait at full speed', cpu,
                 counts['lost'], counts['chunks'] + counts['heartbeats']))
        if heartbeat_rtts:
            print('    heartbeat RTT under this load: median %.2f ms, p95 %.2f ms'
                  % (statistics.median(heartbeat_rtts), percentile(heartbeat_rtts, 95)))

    def stop(self):
        for process in reversed(self.processes):
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGINT)
                try:
                    process.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    os.killpg(process.pid, signal.SIGKILL)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--port-offset', type=int, default=25000)
    parser.add_argument('--rtt-count', type=int, default=300)
    parser.add_argument('--stream-rate', type=float, default=200.0)
    parser.add_argument('--stream-seconds', type=float, default=10.0)
    parser.add_argument('--recovery-repeats', type=int, default=5)
    parser.add_argument('--mission-seconds', type=float, default=20.0)
    parser.add_argument('--image-rate', type=float, default=300.0, help='image chunks per second')
    parser.add_argument('--verbose', action='store_true')
    args = parser.parse_args()
    bench = Bench(args)
    try:
        bench.start()
        bench.run()
    finally:
        bench.stop()


if __name__ == '__main__':
    sys.exit(main())
