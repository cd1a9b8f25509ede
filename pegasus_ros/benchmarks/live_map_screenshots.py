#!/usr/bin/env python3
"""The README's pictures of the live map growing: rviz (pegasus.rviz, headless under Xvfb) while a simulated
survey's images reach pegasus_live_map as the image clients' records, three screenshots: after a sixth of the
images, after half of them, and the final map once ``~finish`` has answered.

The survey: three drones over the sample region (50 x 50 m, 6 x 5 viewpoints, the survey simulator's scene and
camera), one image every ``--period`` seconds, interleaved as the drones fly side by side; the transfer of one
image fails (a viewpoint without an image of its own: its ground is covered by its neighbours, yellow, not
registered). The viewpoints not flown yet are red. Starts its own roscore on a free port, the live map and
the station's display (region, viewpoints), Xvfb and rviz; writes ``live-map-1.png`` .. ``-3.png`` into ``--out``.

  unshare -n bash -c 'ip link set lo up && nice ./pegasus env python3 \
      pegasus_ros/benchmarks/live_map_screenshots.py --out doc/images'
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time

import yaml

from pegasus_testing.measure import free_port

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIM_CAMERA = os.path.join(ROOT, 'pegasus_uav_ros', 'calibration', 'sim_camera.yaml')
RVIZ_CONFIG = os.path.join(ROOT, 'pegasus_ros', 'rviz', 'pegasus.rviz')
THESIS_ORIGIN = (14.081104, 100.612743, 7.0)
REGION = [(0.0, 0.0), (50.0, 0.0), (50.0, 50.0), (0.0, 50.0)]
SURVEY = dict(drones=3, columns=6, rows=5, width=44.0, length=44.0, centre=(25.0, 25.0), seed=3)
LOST = 'uav1-4.jpeg'  # its transfer fails: the viewpoint has no image of its own
VIEW = {'X': 25.0, 'Y': 25.0, 'Scale': 7.0}


class Processes(object):
    """The processes the script started, stopped in reverse order."""

    def __init__(self, logs):
        self.logs, self.running = logs, []

    def start(self, name, argv, env=None, **kwargs):
        log = open(os.path.join(self.logs, name + '.log'), 'wb')
        proc = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT, **kwargs)
        self.running.append(proc)
        return proc

    def stop(self):
        for proc in reversed(self.running):
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()


def start_xvfb(processes):
    read_end, write_end = os.pipe()
    processes.running.append(subprocess.Popen(
        ['Xvfb', '-displayfd', str(write_end), '-screen', '0', '1280x800x24', '-nolisten', 'tcp'],
        pass_fds=(write_end,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    os.close(write_end)
    with os.fdopen(read_end) as stream:
        number = stream.readline().strip()
    if not number.isdigit():
        raise RuntimeError('Xvfb did not start')
    return ':' + number


def rviz_config(path):
    """pegasus.rviz looking at the survey (its top-down view moved and zoomed, nothing else changed)."""
    config = yaml.safe_load(open(RVIZ_CONFIG))
    config['Visualization Manager']['Views']['Current'].update(VIEW)
    with open(path, 'w') as stream:
        yaml.safe_dump(config, stream)
    return path


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', default=os.path.join(ROOT, 'doc', 'images'))
    parser.add_argument('--period', type=float, default=2.0, help='s between two images (a mission: about 2)')
    parser.add_argument('--keep', help='keep the work folder (images, map, logs) here')
    args = parser.parse_args()
    work = tempfile.mkdtemp(prefix='live_map_screens_')
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI='http://127.0.0.1:%d' % port, ROS_HOME=work)
    os.environ.update(ROS_MASTER_URI=env['ROS_MASTER_URI'], ROS_HOME=work)
    processes = Processes(work)
    try:
        return run(args, work, env, processes)
    finally:
        processes.stop()
        if args.keep:
            shutil.copytree(work, args.keep, dirs_exist_ok=True)
        shutil.rmtree(work, ignore_errors=True)


def run(args, work, env, processes):
    import cv2
    import rosgraph
    import rospy
    from geometry_msgs.msg import Point, Point32, PolygonStamped, PoseStamped
    from std_msgs.msg import String
    from std_srvs.srv import Trigger
    from visualization_msgs.msg import Marker, MarkerArray

    from pegasus_testing.survey_sim import lawnmower_grid, simulate_survey

    processes.start('roscore', ['roscore', '-p', str(env['ROS_MASTER_URI'].rsplit(':', 1)[1])], env=env)
    images = os.path.join(work, 'images')
    print('rendering the survey ...', flush=True)
    truth = simulate_survey(images, SIM_CAMERA, **SURVEY)
    deadline = time.time() + 30
    while not rosgraph.is_master_online():
        if time.time() > deadline:
            raise RuntimeError('roscore did not start')
        time.sleep(0.3)
    out_dir = os.path.join(work, 'map')
    processes.start('live_map', ['rosrun', 'pegasus_ros', 'pegasus_live_map.py', '__name:=pegasus_live_map',
                                 '_agents:=[uav0, uav1, uav2]', '_out_dir:=' + out_dir], env=env)
    processes.start('display', ['rosrun', 'pegasus_ros', 'pegasus_display.py', '__name:=pegasus_display',
                                '_agents:=[]'], env=env)
    display = start_xvfb(processes)
    processes.start('rviz', ['rviz', '-d', rviz_config(os.path.join(work, 'live_map.rviz')), '__name:=rviz'],
                    env=dict(env, DISPLAY=display))

    rospy.init_node('live_map_screenshots')
    status = {}
    lock = threading.Lock()

    def on_status(msg):
        with lock:
            status.clear()
            status.update(json.loads(msg.data))
    rospy.Subscriber('/pegasus_live_map/status', String, on_status, queue_size=5)
    origin_pub = rospy.Publisher('/local_xy_origin', PoseStamped, queue_size=1, latch=True)
    plan_pub = rospy.Publisher('/pegasus/grid_markers', MarkerArray, queue_size=1, latch=True)
    region_pub = rospy.Publisher('/pegasus/region', PolygonStamped, queue_size=1, latch=True)
    records = {ns: rospy.Publisher('/%s/image_transfer' % ns, String, queue_size=50) for ns in ('uav0', 'uav1', 'uav2')}
    rospy.wait_for_service('/pegasus_live_map/finish', timeout=60)

    origin = PoseStamped()
    origin.header.frame_id = 'pegasus_map'
    origin.pose.position.y, origin.pose.position.x, origin.pose.position.z = THESIS_ORIGIN
    origin.pose.orientation.w = 1.0
    origin_pub.publish(origin)
    viewpoints = lawnmower_grid(SURVEY['width'], SURVEY['length'], SURVEY['columns'], SURVEY['rows'],
                                SURVEY['centre'])
    marker = Marker(ns='viewpoints', type=Marker.POINTS, points=[Point(x=x, y=y) for x, y in viewpoints])
    marker.header.frame_id = 'pegasus_map'
    plan_pub.publish(MarkerArray(markers=[marker]))
    region = PolygonStamped()
    region.header.frame_id = 'pegasus_map'
    region.polygon.points = [Point32(x=x, y=y) for x, y in REGION]
    region_pub.publish(region)
    time.sleep(3.0)  # rviz up, the latched inputs delivered

    by_drone = {}
    for entry in truth:
        by_drone.setdefault(entry['ns'], []).append(entry['name'])
    order = [names[i] for i in range(max(len(n) for n in by_drone.values())) for names in by_drone.values()
             if i < len(names)]
    shots = [len(order) // 6, len(order) // 2]
    os.makedirs(args.out, exist_ok=True)

    def accepted():
        with lock:
            return (status.get('records') or {}).get('accepted', 0), status.get('mosaic_updates', 0)

    def screenshot(number):
        time.sleep(3.0)  # rviz draws the latest clouds (15 fps) after a display period
        raw = os.path.join(work, 'shot-%d.png' % number)
        subprocess.run(['import', '-display', display, '-window', 'root', raw], check=True, timeout=30)
        path = os.path.join(args.out, 'live-map-%d.png' % number)
        cv2.imwrite(path, cv2.imread(raw), [cv2.IMWRITE_PNG_COMPRESSION, 9])
        with lock:
            line = json.dumps({k: status.get(k) for k in ('state', 'records', 'mosaic_updates', 'refined_updates')})
        print('%s: %s' % (path, line), flush=True)

    for index, name in enumerate(order):
        records[name.split('-')[0]].publish(String(data=json.dumps(
            {'success': name != LOST, 'path': os.path.join(images, name), 'agent': name.split('-')[0]})))
        time.sleep(args.period)
        if index + 1 in shots:
            count = index + 1
            deadline = time.time() + 60
            before = accepted()[1]
            while not (accepted()[0] >= count - (LOST in order[:count]) and accepted()[1] > before) \
                    and time.time() < deadline:
                time.sleep(0.2)
            screenshot(shots.index(count) + 1)
    answer = rospy.ServiceProxy('/pegasus_live_map/finish', Trigger)()
    print('finish: %s %s' % (answer.success, answer.message), flush=True)
    screenshot(3)
    return 0 if answer.success else 1


if __name__ == '__main__':
    sys.exit(main())
