#!/usr/bin/env python3
"""Fleet benchmark (issue 16): 1, 3, 5 and 10 simulated drones flying the simulated mission through the ns-3 mesh
emulator, in real time, as ``./pegasus mission`` flies it (pegasus_ros/launch/mission_sim.launch: the fleet
file, the drones, the GCS with the planner, pegasus_mission playing the operator, signed with a fresh key).

Each fleet size gets a region sized to keep each drone busy for the same number of viewpoints on average
(``--viewpoints``, at the fleet's 10 m grid): a rectangle of ``count * viewpoints`` cells, as square as whole cells
allow, the station at its corner (0, 0); the planner shares it out. One row per fleet size:

- the plan's viewpoints (those out of the fleet's reach), mission time (the mission runner's start to its report),
  result, drones lost, images saved / expected (one per pose of the plan: a relay pose may revisit a viewpoint);
- CPU (percent of one core, averaged over the mission) and peak memory (RSS) of every process, grouped by
  component (the node name: sim_fleet, or sim_uav + sim_camera + commander + image_publisher with
  ``--processes``; image_subscriber, net_sim, controller, planner, mission, ...) and in total;
- heartbeat round trips (the controller's, p50 / p95, the worst drone), the setpoint rate at the vehicles (the
  lowest mean over the drones in RUN, seen on ``uavN/mavros/setpoint_position/local``) and the longest gap, the
  emulator's lag behind the wall clock (p95 / max of its scheduler lag) and the lag of datagrams entering it (p95).

``--host`` (default) hosts the drones in one pegasus_sim_fleet process (``sim_host:=true``) and the GCS's image
clients in one pegasus_image_clients process (``image_host:=true``; ``--separate-image-clients``: one each);
``--processes`` starts four processes per drone and one image client each (``sim_host:=false``, the thesis'
layout). Starts its own roscore on a free port;
run it in a private network namespace, nice'd:

  unshare -n bash -c 'ip link set lo up && nice ./pegasus env python pegasus_ros/benchmarks/fleet_benchmark.py'

Exit status 0 when every mission completed with every viewpoint imaged and no drone lost.
"""
import argparse
import collections
import json
import math
import os
import platform
import signal
import subprocess
import sys
import tempfile
import threading
import time

import rosgraph
import rospy
import yaml
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import String

from pegasus_testing.measure import free_port
from pegasus_testing.measure import percentile as nearest_rank

GRID = 10.0        # m, the simulated fleet's grid (pegasus_fleet.py sim)
CLK_TCK = os.sysconf('SC_CLK_TCK')
PAGE = os.sysconf('SC_PAGE_SIZE')


def percentile(values, q):
    return nearest_rank(values, q, empty=float('nan'))


def region_for(count, viewpoints):
    """The corners of a rectangle of ``count * viewpoints`` grid cells, columns x rows as square as whole cells
    allow (the most columns not above the square root's ceiling that divide the number), from the corner (0, 0)."""
    cells = count * viewpoints
    columns = max(c for c in range(1, int(math.ceil(math.sqrt(cells))) + 1) if cells % c == 0)
    rows = cells // columns
    width, height = GRID * max(columns, rows), GRID * min(columns, rows)
    return [[0.0, 0.0], [width, 0.0], [width, height], [0.0, height]]


# --- processes ----------------------------------------------------------------------------------------------
def component_of(pid):
    """The component a process belongs to, from its ROS node name (``__name:=``) or its command."""
    try:
        with open('/proc/%d/cmdline' % pid, 'rb') as stream:
            argv = [a.decode(errors='replace') for a in stream.read().split(b'\0') if a]
    except OSError:  # it ended between two reads of /proc
        return 'other'
    for arg in argv:
        if arg.startswith('__name:='):
            return arg[len('__name:='):].replace('pegasus_', '')
    text = ' '.join(argv)
    for name in ('rosmaster', 'roslaunch', 'rosout'):
        if name in text:
            return name
    return 'other'


def children_of(root):
    """Every descendant pid of ``root`` (from /proc)."""
    parents = collections.defaultdict(list)
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open('/proc/%s/stat' % entry) as stream:
                ppid = int(stream.read().rsplit(')', 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        parents[ppid].append(int(entry))
    found, todo = [], [root]
    while todo:
        pid = todo.pop()
        for child in parents.get(pid, []):
            found.append(child)
            todo.append(child)
    return found


def cpu_and_rss(pid):
    try:
        with open('/proc/%d/stat' % pid) as stream:
            fields = stream.read().rsplit(')', 1)[1].split()
        with open('/proc/%d/statm' % pid) as stream:
            rss = int(stream.read().split()[1]) * PAGE
    except (OSError, IndexError, ValueError):
        return None
    return (int(fields[11]) + int(fields[12])) / CLK_TCK, rss


class ProcessSampler(object):
    """CPU seconds and peak RSS per component of the processes under ``root``, sampled every ``period`` s."""

    def __init__(self, root, period=2.0):
        self.root, self.period = root, period
        self.first, self.last, self.peak, self.names = {}, {}, {}, {}
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.started = self.ended = None

    def start(self):
        self.started = time.monotonic()
        self.thread.start()

    def _sample(self):
        for pid in children_of(self.root):
            figures = cpu_and_rss(pid)
            if figures is None:
                continue
            if pid not in self.names:
                self.names[pid] = component_of(pid)
            self.first.setdefault(pid, figures[0])
            self.last[pid] = figures[0]
            self.peak[pid] = max(self.peak.get(pid, 0), figures[1])

    def _run(self):
        while not self.stop.is_set():
            self._sample()
            self.stop.wait(self.period)

    def finish(self):
        self._sample()
        self.ended = time.monotonic()
        self.stop.set()
        self.thread.join()
        elapsed = self.ended - self.started
        groups = collections.defaultdict(lambda: [0.0, 0, 0])
        for pid, name in self.names.items():
            group = groups[name]
            group[0] += 100.0 * (self.last[pid] - self.first[pid]) / elapsed
            group[1] += self.peak[pid]
            group[2] += 1
        return {name: dict(cpu_percent=round(v[0], 1), rss_mb=round(v[1] / 2 ** 20, 1), processes=v[2])
                for name, v in sorted(groups.items())}


# --- what the mission shows on ROS ---------------------------------------------------------------------------
class Watcher(object):
    """Collects the mission's states, the emulator's statistics and the setpoints reaching each vehicle in RUN."""

    def __init__(self, count):
        self.lock = threading.Lock()
        self.states, self.net = [], []
        self.running_since = None
        self.setpoints = collections.defaultdict(list)
        self.subscribers = [
            rospy.Subscriber('/pegasus/mission/state', String, self._on_state, queue_size=50),
            rospy.Subscriber('/pegasus_net_sim/statistics', String, self._on_net, queue_size=5)]
        for i in range(count):
            name = 'uav%d' % i
            self.subscribers.append(rospy.Subscriber('/%s/mavros/setpoint_position/local' % name, PoseStamped,
                                                     self._setpoint(name), queue_size=50))

    def _on_state(self, msg):
        state = json.loads(msg.data)
        with self.lock:
            self.states.append(state)
            if self.running_since is None and state.get('state') not in (None, 'IDLE'):
                self.running_since = time.monotonic()

    def _on_net(self, msg):
        with self.lock:
            self.net.append(json.loads(msg.data))

    def _setpoint(self, name):
        def on_setpoint(_msg):
            state = self.states[-1]['state'] if self.states else None
            if state == 'RUN':
                self.setpoints[name].append(time.monotonic())
        return on_setpoint

    def setpoint_figures(self):
        rates, gaps = [], []
        for times in self.setpoints.values():
            if len(times) > 2:
                rates.append((len(times) - 1) / (times[-1] - times[0]))
                gaps.append(max(b - a for a, b in zip(times, times[1:])))
        return (min(rates) if rates else float('nan')), (max(gaps) if gaps else float('nan'))

    def close(self):
        for sub in self.subscribers:
            sub.unregister()


def run_one(count, viewpoints, host, workdir, timeout, port, image_host, live_map=True, run=1):
    """One mission of ``count`` drones through mission_sim.launch (its own output folder, ``run`` numbering the
    repeats of a count); its row."""
    name = '%d' % count if run == 1 else '%d-%d' % (count, run)
    output_dir = os.path.join(workdir, 'mission-%s' % name)
    os.makedirs(output_dir)
    polygon = region_for(count, viewpoints)
    region_file = os.path.join(workdir, 'region-%s.yaml' % name)
    with open(region_file, 'w') as stream:
        yaml.safe_dump({'frame_id': 'pegasus_map', 'polygon': polygon}, stream)
    log = open(os.path.join(workdir, 'roslaunch-%s.log' % name), 'w')
    process = subprocess.Popen(['roslaunch', '-p', str(port), 'pegasus_ros', 'mission_sim.launch',
                                'count:=%d' % count, 'network:=ns3', 'region_file:=%s' % region_file,
                                'output_dir:=%s' % output_dir, 'sim_host:=%s' % ('true' if host else 'false'),
                                'mission_timeout:=%d' % timeout,
                                'image_host:=%s' % ('true' if image_host else 'false'),
                                'live_map:=%s' % ('true' if live_map else 'false')],
                               stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    watcher = Watcher(count)
    sampler = ProcessSampler(process.pid)
    report_file = os.path.join(output_dir, 'mission_report.json')
    try:
        sampler.start()
        deadline = time.monotonic() + timeout + 300
        while process.poll() is None and not os.path.exists(report_file):
            if time.monotonic() > deadline:
                raise RuntimeError('%d drones: no mission report within %.0f s' % (count, timeout + 300))
            time.sleep(0.5)
        ended = time.monotonic()
        components = sampler.finish()
    finally:
        watcher.close()
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(60)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        log.close()
    with open(report_file) as stream:
        report = json.load(stream)
    agents = report.get('agents') or {}
    rtts = [a['heartbeat_rtt_ms'] for a in agents.values() if a['heartbeat_rtt_ms']['samples']]
    rate, gap = watcher.setpoint_figures()
    lag = (watcher.net[-1] if watcher.net else {}).get('realtime_lag', {})
    started = watcher.running_since or sampler.started
    with open(os.path.join(output_dir, 'plan.json')) as stream:
        # the mission's own plan: viewpoints, unreachable, images expected (none when the mission failed first)
        plan = json.load(stream)['stats'] or {}
    images = [name for name in os.listdir(os.path.join(output_dir, 'images')) if name.endswith('.jpeg')]
    return dict(count=count, result=report['result'], lost=report.get('lost', []), mission_s=round(ended - started, 1),
                images=len(images), images_expected=plan.get('images_expected', 0),
                viewpoints=plan.get('viewpoints', 0), unreachable=plan.get('unreachable', 0),
                images_failed=sum(a['images_failed'] for a in agents.values()),
                cpu_percent=round(sum(c['cpu_percent'] for c in components.values()), 1),
                rss_mb=round(sum(c['rss_mb'] for c in components.values()), 1),
                processes=sum(c['processes'] for c in components.values()), components=components,
                rtt_p50_ms=max([r['p50_ms'] for r in rtts] or [float('nan')]),
                rtt_p95_ms=max([r['p95_ms'] for r in rtts] or [float('nan')]),
                setpoint_hz_min=round(rate, 1), setpoint_gap_max_s=round(gap, 3),
                lag_p95_ms=lag.get('scheduler', {}).get('p95_ms'), lag_max_ms=lag.get('scheduler', {}).get('max_ms'),
                datagram_lag_p95_ms=lag.get('datagrams', {}).get('p95_ms'), reason=report.get('reason'),
                region_m='%.0f x %.0f' % (polygon[2][0], polygon[2][1]))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--counts', type=int, nargs='+', default=[1, 3, 5, 10])
    parser.add_argument('--viewpoints', type=int, default=6, help='viewpoints per drone (on average)')
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument('--host', dest='host', action='store_true', default=True,
                      help='drones in one pegasus_sim_fleet process (sim_host:=true, default)')
    mode.add_argument('--processes', dest='host', action='store_false',
                      help='four processes per drone (sim_host:=false)')
    parser.add_argument('--separate-image-clients', dest='image_host', action='store_false', default=True,
                        help='one image client process per drone on the GCS (image_host:=false; default: all in one '
                             'pegasus_image_clients process with --host, one each with --processes)')
    parser.add_argument('--no-live-map', dest='live_map', action='store_false', default=True,
                        help='live_map:=false: no pegasus_live_map during the flight (default: on, as in the mission)')
    parser.add_argument('--timeout', type=int, default=900, help='s per mission (the mission runner\'s)')
    parser.add_argument('--json', help='also write the rows here')
    args = parser.parse_args()
    if not all(1 <= c <= 50 for c in args.counts) or not 1 <= args.viewpoints <= 50 or args.timeout < 60:
        parser.error('counts must be 1..50, viewpoints 1..50 and the timeout at least 60 s')

    port = free_port()
    os.environ['ROS_MASTER_URI'] = 'http://127.0.0.1:%d' % port
    workdir = tempfile.mkdtemp(prefix='pegasus-fleet-benchmark-')
    os.environ['ROS_LOG_DIR'] = os.path.join(workdir, 'logs')
    core = subprocess.Popen(['roscore', '-p', str(port)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    rows, loads = [], []
    started = time.strftime('%Y-%m-%d %H:%M')
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                rosgraph.Master('/fleet_benchmark').getPid()
                break
            except Exception:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        rospy.init_node('fleet_benchmark', disable_signals=True)
        for position, count in enumerate(args.counts):
            loads.append(os.getloadavg()[0])
            row = run_one(count, args.viewpoints, args.host, workdir, args.timeout, port, args.image_host and args.host,
                          args.live_map, run=args.counts[:position + 1].count(count))
            loads.append(os.getloadavg()[0])
            rows.append(row)
            if args.json:  # after every mission, so that a later failure keeps the rows so far
                with open(args.json, 'w') as stream:
                    json.dump(rows, stream, indent=2)
            print('[fleet_benchmark] %d drones: %s in %.0f s, %d/%d images, lost %s, heartbeat RTT p95 %s ms, '
                  'setpoints %s Hz (lowest), emulator lag p95 %s ms' % (
                      count, row['result'], row['mission_s'], row['images'], row['images_expected'], row['lost'],
                      row['rtt_p95_ms'], row['setpoint_hz_min'], row['lag_p95_ms']), flush=True)
    finally:
        os.killpg(core.pid, signal.SIGINT)
        core.wait(30)

    print('\nfleet benchmark %s to %s on %s (%s, %d cores, load average %.1f-%.1f), mission_sim.launch network:=ns3, '
          '%s, %d viewpoints per drone, outputs in %s'
          % (started, time.strftime('%H:%M'), platform.node(), platform.machine(), os.cpu_count(), min(loads),
             max(loads), ('one host process (sim_host)' if args.host else 'four processes per drone') + (
                 ', image clients in one process' if args.image_host and args.host else ', one image client process '
                 'per drone') + (', live map on' if args.live_map else ', live map off'), args.viewpoints,
             workdir))
    header = ('drones', 'region m', 'viewpoints (unreachable)', 'result', 'lost', 'mission s', 'images / expected',
              'procs', 'CPU %', 'RSS MB',
              'RTT p50 ms', 'RTT p95 ms', 'setpoint Hz (min)', 'setpoint gap s', 'lag p95 ms', 'lag max ms',
              'datagram lag p95 ms')
    print('| ' + ' | '.join(header) + ' |')
    print('|' + '---|' * len(header))
    for r in rows:
        print('| %d | %s | %d (%d) | %s | %d | %.0f | %d/%d | %d | %.0f | %.0f | %s | %s | %s | %s | %s | %s | %s |' % (
            r['count'], r['region_m'], r['viewpoints'], r['unreachable'], r['result'], len(r['lost']), r['mission_s'],
            r['images'], r['images_expected'],
            r['processes'], r['cpu_percent'], r['rss_mb'], r['rtt_p50_ms'], r['rtt_p95_ms'], r['setpoint_hz_min'],
            r['setpoint_gap_max_s'], r['lag_p95_ms'], r['lag_max_ms'], r['datagram_lag_p95_ms']))
    print('\nper component (CPU % of one core, peak RSS MB, processes):')
    for r in rows:
        print('  %d drones: %s' % (r['count'], ', '.join('%s %.0f%% %.0f MB (%d)' % (
            name, c['cpu_percent'], c['rss_mb'], c['processes']) for name, c in r['components'].items())))
    ok = all(r['result'] == 'completed' and not r['lost'] and r['images'] == r['images_expected'] for r in rows)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
