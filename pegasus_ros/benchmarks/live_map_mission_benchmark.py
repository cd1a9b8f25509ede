#!/usr/bin/env python3
"""Live map benchmark (issue 15) during a simulated mission: the same mission (mission_sim.launch: ``--count``
simulated drones over the sample region, the thesis' simulation) flown with the live map on and off, in real
time, and for each:

- mission time (the controller's first state after IDLE to its report) and result, images;
- live map (on): mosaic latency (image file saved -> the mosaic holding it published for rviz, the node's own
  figure; median / p95 / max), refined map refresh interval (orthophoto.tif redrawn during the flight, median /
  max), the share of the images received more than 30 s earlier that the refined map holds (lowest over the
  refreshes during the flight, from the engine's per-image timeline in map_report.json), the final map's
  time after the last image arrived and the finish's own duration, images registered, the node's peak memory
  (VmHWM) and CPU (percent of one core over the mission);
- off: the offline build after the flight (pegasus_map_builder, as ./pegasus mission runs it), its duration and
  its time after the last image;
- the flight's health: setpoint rate at the vehicles in RUN (lowest mean over the drones, seen on
  ``uavN/mavros/setpoint_position/local``) and the longest gap, the controller's heartbeat round trips (p50 / p95
  over the drones, from the mission report).

Each mission runs in a child process of this script with a master of its own on a free port; run it in a private
network namespace, niced:

  unshare -n bash -c 'ip link set lo up && nice ./pegasus env python3 \\
      pegasus_ros/benchmarks/live_map_mission_benchmark.py'

Prints one block per mode and a JSON line of every figure (``--json FILE`` writes it too).
"""
import argparse
import collections
import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time

from pegasus_testing.measure import free_port, percentile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIM_CAMERA = os.path.join(ROOT, 'pegasus_uav_ros', 'calibration', 'sim_camera.yaml')
THESIS_ORIGIN = '14.081104,100.612743,7.0'
CLK_TCK = os.sysconf('SC_CLK_TCK')
OLD_AFTER_S = 30.0


def refined_share(map_report, refresh_times, until):
    """The lowest share, over the refined map's refreshes before ``until``, of the images received more than
    OLD_AFTER_S earlier that the refreshed map holds (the engine's per-image timeline), or None."""
    timeline = map_report.get('timeline') or []
    shares = []
    for t in refresh_times:
        if until is not None and t >= until:
            continue
        old = [i for i in timeline if i.get('received') is not None and i['received'] < t - OLD_AFTER_S]
        if old:
            shares.append(sum(1 for i in old if i.get('refined') is not None and i['refined'] <= t) / float(len(old)))
    return min(shares) if shares else None


def proc_figures(pid):
    """(peak RSS MiB, CPU seconds) of a process, or (None, None) once it is gone."""
    try:
        with open('/proc/%d/status' % pid) as stream:
            hwm = [int(line.split()[1]) for line in stream if line.startswith('VmHWM:')][0] / 1024.0
        with open('/proc/%d/stat' % pid) as stream:
            fields = stream.read().rsplit(')', 1)[1].split()
        return hwm, (int(fields[11]) + int(fields[12])) / float(CLK_TCK)
    except (OSError, IndexError, ValueError):
        return None, None


class Monitor(object):
    """What the benchmark sees of the mission on its master."""

    def __init__(self, count):
        import rospy
        from geometry_msgs.msg import PoseStamped
        from std_msgs.msg import String
        self.rospy = rospy
        self.lock = threading.Lock()
        self.states = []              # (time, state)
        self.report = None
        self.setpoints = collections.defaultdict(list)
        self.arrivals = []            # wall times of the images saved (records)
        self.status = None
        self.in_run = False
        self.live_map_pid = None
        self.peak_mib, self.cpu_s = None, None
        self.subscribers = [rospy.Subscriber('/pegasus/mission/state', String, self.on_state, queue_size=20),
                            rospy.Subscriber('/pegasus_live_map/status', String, self.on_status, queue_size=5)]
        for i in range(count):
            name = 'uav%d' % i
            self.subscribers += [
                rospy.Subscriber('/%s/mavros/setpoint_position/local' % name, PoseStamped, self.on_setpoint,
                                 callback_args=name, queue_size=50),
                rospy.Subscriber('/%s/image_transfer' % name, String, self.on_record, queue_size=20)]

    def on_state(self, msg):
        state = json.loads(msg.data)
        with self.lock:
            name = state.get('state')
            if not self.states or self.states[-1][1] != name:
                self.states.append((time.time(), name))
            self.in_run = name == 'RUN'
            if name == 'IDLE' and isinstance(state.get('report'), dict) and len(self.states) > 1:
                self.report = state['report']

    def on_setpoint(self, _msg, name):
        with self.lock:
            if self.in_run:
                self.setpoints[name].append(time.monotonic())

    def on_record(self, msg):
        record = json.loads(msg.data)
        if record.get('success'):
            with self.lock:
                self.arrivals.append(time.time())

    def on_status(self, msg):
        status = json.loads(msg.data)
        with self.lock:
            self.status = status

    def poll_process(self):
        """The live map's pid (from the master) and its peak memory and CPU so far."""
        if self.live_map_pid is None:
            try:
                import xmlrpc.client

                import rosgraph
                uri = rosgraph.Master('/live_map_benchmark').lookupNode('/pegasus_live_map')
                self.live_map_pid = int(xmlrpc.client.ServerProxy(uri).getPid('/live_map_benchmark')[2])
            except Exception:  # not up yet
                return
        hwm, cpu = proc_figures(self.live_map_pid)
        if hwm is not None:
            self.peak_mib, self.cpu_s = hwm, cpu

    def setpoint_figures(self):
        rates, gaps = [], []
        for times in self.setpoints.values():
            if len(times) > 10:
                rates.append((len(times) - 1) / (times[-1] - times[0]))
                gaps.append(max(b - a for a, b in zip(times, times[1:])))
        return (min(rates) if rates else None), (max(gaps) if gaps else None)


def run_one(args):
    """One mission (child process): prints ``RESULT <json>``."""
    out = args.one_out
    port = free_port()
    os.environ['ROS_MASTER_URI'] = 'http://127.0.0.1:%d' % port
    os.makedirs(os.path.join(out, 'logs'), exist_ok=True)
    env = dict(os.environ, ROS_LOG_DIR=os.path.join(out, 'logs'))
    live = args.one == 'on'
    launch_log = open(os.path.join(out, 'logs', 'roslaunch.log'), 'wb')
    started = time.time()
    load_before = os.getloadavg()
    launch = subprocess.Popen(['roslaunch', '-p', str(port), 'pegasus_ros', 'mission_sim.launch',
                               'output_dir:=%s' % out, 'count:=%d' % args.count, 'network:=%s' % args.network,
                               'live_map:=%s' % ('true' if live else 'false')],
                              env=env, stdout=launch_log, stderr=subprocess.STDOUT)
    import rosgraph
    import rospy
    while not rosgraph.is_master_online():
        if launch.poll() is not None:
            raise SystemExit('roslaunch ended at start (see %s/logs)' % out)
        time.sleep(0.5)
    rospy.init_node('live_map_benchmark', disable_signals=True)
    monitor = Monitor(args.count)
    deadline = started + args.timeout
    while launch.poll() is None and time.time() < deadline:
        if live:
            monitor.poll_process()
        time.sleep(1.0)
    if launch.poll() is None:
        launch.terminate()
        launch.wait(30)
    ended = time.time()
    result = {'mode': args.one, 'count': args.count, 'network': args.network, 'wall_s': ended - started,
              'load_before': load_before, 'load_after': os.getloadavg()}
    with monitor.lock:
        states = list(monitor.states)
        arrivals = sorted(monitor.arrivals)
        status = monitor.status or {}
    first = next((t for t, s in states if s not in (None, 'IDLE')), None)
    last_idle = [t for t, s in states if s == 'IDLE' and first is not None and t > first]
    report_path = os.path.join(out, 'mission_report.json')
    report = json.load(open(report_path)) if os.path.exists(report_path) else {}
    result.update(result=report.get('result'), images=len(report.get('images') or []),
                  mission_s=(last_idle[0] - first) if first and last_idle else None,
                  last_image_to_mission_end_s=(last_idle[0] - arrivals[-1]) if arrivals and last_idle else None)
    rate, gap = monitor.setpoint_figures()
    rtts = [a['heartbeat_rtt_ms'] for a in (report.get('agents') or {}).values()
            if (a.get('heartbeat_rtt_ms') or {}).get('samples')]
    result.update(setpoint_hz_min=rate, setpoint_gap_max_s=gap,
                  heartbeat_rtt_p50_ms=percentile([r['p50_ms'] for r in rtts], 50),
                  heartbeat_rtt_p95_ms=max([r['p95_ms'] for r in rtts]) if rtts else None)
    if live:
        saved_path = os.path.join(out, 'map', 'live_map_status.json')
        saved = json.load(open(saved_path)) if os.path.exists(saved_path) else status
        final = saved.get('final') or {}
        map_report_path = os.path.join(out, 'map', 'map_report.json')
        map_report = json.load(open(map_report_path)) if os.path.exists(map_report_path) else {}
        refreshes = ((saved.get('engine') or {}).get('refined') or {}).get('refresh_times') or []
        result.update(mosaic_latency_s=saved.get('mosaic_latency_s'),
                      refined_interval_s=saved.get('refined_interval_s'), refined_updates=saved.get('refined_updates'),
                      refined_share_min=refined_share(map_report, refreshes, last_idle[0] if last_idle else None),
                      final_after_last_image_s=final.get('seconds_after_last_image'),
                      finish_s=final.get('seconds'), registered=final.get('images_registered'),
                      images_total=final.get('images_total'), refused=(saved.get('records') or {}).get('refused'),
                      live_map_peak_mib=monitor.peak_mib,
                      live_map_cpu_percent=None if monitor.cpu_s is None
                      else 100.0 * monitor.cpu_s / (ended - started),
                      mission_answer=report.get('live_map'))
    elif report.get('result') == 'completed':
        build_started = time.time()
        with open(os.path.join(out, 'logs', 'map_builder.log'), 'wb') as log:
            code = subprocess.call(['rosrun', 'pegasus_ros', 'pegasus_map_builder.py', os.path.join(out, 'images'),
                                    '--out', os.path.join(out, 'map'), '--camera-file', SIM_CAMERA,
                                    '--origin', THESIS_ORIGIN], stdout=log, stderr=subprocess.STDOUT)
        build_s = time.time() - build_started
        map_report_path = os.path.join(out, 'map', 'map_report.json')
        map_report = json.load(open(map_report_path)) if code == 0 and os.path.exists(map_report_path) else {}
        result.update(offline_build_s=build_s, offline_ok=code == 0,
                      registered=map_report.get('images_registered'), images_total=map_report.get('images_total'),
                      final_after_last_image_s=(ended - arrivals[-1] + build_s) if arrivals else None)
    print('RESULT ' + json.dumps(result), flush=True)
    rospy.signal_shutdown('done')
    return 0


def fmt(value, pattern='%.2f'):
    return '-' if value is None else pattern % value


def summary_line(figures):
    if not figures or not figures.get('count'):
        return '-'
    return 'median %s / p95 %s / max %s s (%d)' % (fmt(figures['median']), fmt(figures['p95']),
                                                  fmt(figures['max']), figures['count'])


def print_results(results):
    for r in results:
        print('\n== live map %s: %s, %d images, mission %s s (wall %s s), load %s -> %s' % (
            r['mode'], r.get('result'), r.get('images', 0), fmt(r.get('mission_s'), '%.0f'),
            fmt(r.get('wall_s'), '%.0f'), fmt(r['load_before'][0]), fmt(r['load_after'][0])))
        print('   setpoints in RUN: lowest mean %s Hz, longest gap %s s; heartbeat RTT p50 %s ms, p95 %s ms' % (
            fmt(r.get('setpoint_hz_min'), '%.1f'), fmt(r.get('setpoint_gap_max_s'), '%.3f'),
            fmt(r.get('heartbeat_rtt_p50_ms'), '%.1f'), fmt(r.get('heartbeat_rtt_p95_ms'), '%.1f')))
        if r['mode'] == 'on':
            print('   mosaic latency (saved -> shown): %s' % summary_line(r.get('mosaic_latency_s')))
            print('   refined map redrawn %s times, interval %s; refined share of images older than %d s: lowest '
                  '%s' % (r.get('refined_updates'), summary_line(r.get('refined_interval_s')), OLD_AFTER_S,
                          fmt(r.get('refined_share_min'))))
            print('   final map %s s after the last image (finish %s s), %s of %s registered; peak %s MiB, CPU %s %%'
                  % (fmt(r.get('final_after_last_image_s'), '%.1f'), fmt(r.get('finish_s'), '%.1f'),
                     r.get('registered'), r.get('images_total'), fmt(r.get('live_map_peak_mib'), '%.0f'),
                     fmt(r.get('live_map_cpu_percent'), '%.0f')))
            if r.get('refused'):
                print('   refused: %s' % r['refused'])
        else:
            print('   offline build after the flight: %s s (%s), final map %s s after the last image, %s of %s '
                  'registered' % (fmt(r.get('offline_build_s'), '%.1f'), 'ok' if r.get('offline_ok') else 'FAILED',
                                  fmt(r.get('final_after_last_image_s'), '%.1f'), r.get('registered'),
                                  r.get('images_total')))
    by_mode = {r['mode']: r for r in results}
    if by_mode.get('on', {}).get('mission_s') and by_mode.get('off', {}).get('mission_s'):
        print('\nmission time with the live map: %+.1f %% of the mission without it'
              % (100.0 * (by_mode['on']['mission_s'] / by_mode['off']['mission_s'] - 1.0)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--count', type=int, default=3, help='simulated drones')
    parser.add_argument('--network', default='direct', choices=('direct', 'ns3'))
    parser.add_argument('--modes', default='off,on', help='comma-separated, in order: off, on')
    parser.add_argument('--timeout', type=float, default=1200.0, help='s per mission')
    parser.add_argument('--work', help='keep the missions\' outputs here (default: a temporary folder, removed)')
    parser.add_argument('--json', help='write every figure to this file')
    parser.add_argument('--one', choices=('on', 'off'), help=argparse.SUPPRESS)
    parser.add_argument('--one-out', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        return run_one(args)
    work = args.work or tempfile.mkdtemp(prefix='live_map_bench_')
    print('live map mission benchmark, %s UTC, %s, %d cores, %s' % (
        time.strftime('%Y-%m-%d %H:%M', time.gmtime()), platform.node(), os.cpu_count(), platform.platform()),
        flush=True)
    results = []
    for mode in args.modes.split(','):
        out = os.path.join(work, mode)
        command = [sys.executable, os.path.abspath(__file__), '--one', mode, '--one-out', out,
                   '--count', str(args.count), '--network', args.network, '--timeout', str(args.timeout)]
        print('mission with the live map %s -> %s' % (mode, out), flush=True)
        proc = subprocess.run(command, stdout=subprocess.PIPE, universal_newlines=True)
        lines = [line[7:] for line in proc.stdout.splitlines() if line.startswith('RESULT ')]
        if not lines:
            print('the %s run gave no result (exit %d):\n%s' % (mode, proc.returncode, proc.stdout[-3000:]))
            continue
        results.append(json.loads(lines[-1]))
    print_results(results)
    text = json.dumps({'date': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()), 'machine': platform.node(),
                       'cores': os.cpu_count(), 'results': results})
    print(text)
    if args.json:
        with open(args.json, 'w') as stream:
            stream.write(text + '\n')
    if not args.work:
        import shutil
        shutil.rmtree(work, ignore_errors=True)
    return 0 if results and all(r.get('result') == 'completed' for r in results) else 1


if __name__ == '__main__':
    sys.exit(main())
