"""pegasus_mission: one survey mission without an operator at the keyboard.

Does what the operator does in rviz, in order: publishes the map origin (as swri_transform_util's
origin publisher would), publishes the survey polygon from a region file, waits for the planner to accept it,
calls the controller's ``start_mission``, follows ``pegasus/mission/state`` until that mission ends, writes
the controller's report (plus the images taken, and each UDP endpoint's framing and accepted and dropped
datagrams from ``/diagnostics``: ``links``) to ``mission_report.json`` in the output directory and exits:
status 0 when the mission completed, 1 when it was incomplete (viewpoints unvisited), aborted or failed. With
``required="true"`` in a launch file its exit ends the whole launch, which is how ``./pegasus mission`` runs
headless.

While the mission runs it records, for the report (``pegasus_report.py``), what was planned (``plan.json``:
region, origin, paths, viewpoints, the plan's figures) and flown (``tracks.json``: per drone the GPS track of
the heartbeat replies, battery, progress, status changes and link SNR; the mission's state changes), bounded
(:mod:`pegasus_ros.report.recorder`) and written atomically every ``~record_period`` and at the end.

:ROS Parameters:
    ``~region_file`` (str, required): the survey polygon: YAML/CSV of x, y metres in pegasus_map, or GeoJSON
    in lon/lat (see pegasus_plan.py).
    ``~origin_latitude``, ``~origin_longitude``, ``~origin_altitude`` (float, the thesis origin 14.081104,
    100.612743, 7): the global map origin, published latched on ``~origin_topic``.
    ``~origin_topic`` (str, ``local_xy_origin``); ``~publish_origin`` (bool, true: false when another node
    publishes the origin).
    ``~output_dir`` (str, '': ``$ROS_HOME/pegasus_mission``): where mission_report.json is written.
    ``~image_dir`` (str, ''): the image subscribers' save directory, listed in the report.
    ``~ready_topic`` (str, ''): a latched std_msgs/Bool to wait for (true) before anything else, e.g.
    ``/pegasus_net_sim/ready`` when the traffic goes through the network emulator; ``~ready_timeout`` (120 s).
    ``~start_service`` (str, ``start_mission``); ``~mission_timeout`` (float, 900 s): a mission still running
    then is aborted through ``abort_mission`` and counts as failed.
    ``~map_finish_service`` (str, ''): a std_srvs/Trigger service to call when the mission has ended and to wait
    for before the report is written (``/pegasus_live_map/finish``: the live map's final map, so that the launch
    ends after it); its answer goes into the report as ``live_map``; ``~map_finish_timeout`` (float, 300 s).
    ``~record_period`` (float, 10 s): how often plan.json and tracks.json are rewritten; ``~track_interval``
    (1 s), ``~snr_interval`` (1 s): samples closer than this are averaged; ``~max_points`` (int, 3600) per
    series; ``~snr_topic_prefix`` (``pegasus/network/snr``).
:ROS Publishers:
    ``<origin_topic>`` (geometry_msgs/PoseStamped, latched: position.y latitude, position.x longitude,
    position.z altitude), ``pegasus/region_selected`` (geometry_msgs/PolygonStamped, latched).
:ROS Subscribers:
    ``pegasus/region`` (the planner's echo of the accepted polygon), ``pegasus/mission/state``
    (std_msgs/String, JSON from pegasus_controller), ``pegasus/plan/stats`` (std_msgs/String),
    ``pegasus/grid_markers`` (visualization_msgs/MarkerArray: the viewpoints); per drone named in the mission
    state ``pegasus/<ns>/path`` (nav_msgs/Path), ``pegasus/<ns>/global_position/global``
    (sensor_msgs/NavSatFix), ``<snr_topic_prefix>/<ns>`` (std_msgs/Float64), and
    ``<snr_topic_prefix>/control_station``, ``/diagnostics`` (diagnostic_msgs/DiagnosticArray: the
    endpoints' drop counters, for the report).
All names are relative: in the root namespace (mission_sim.launch) they are ``/local_xy_origin``,
``/pegasus/...``, as the planner's and the controller's.
:Service clients:
    ``start_mission``, ``abort_mission`` (std_srvs/Trigger); ``~map_finish_service`` when set.
"""
import dataclasses
import json
import os
import sys
import threading

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point32, PolygonStamped, PoseStamped
from nav_msgs.msg import Path
from sensor_msgs.msg import NavSatFix
from std_msgs.msg import Bool, Float64, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from pegasus_ros.network.proxy_table import STATION
from pegasus_ros.planning.files import read_region
from pegasus_ros.planning.geometry import PlanningError
from pegasus_ros.report.recorder import MissionRecorder
from pegasus_uav_ros.atomic_file import atomic_write
from pegasus_uav_ros.diagnostics import endpoint_record
from pegasus_uav_ros.params import ParameterSet
from pegasus_uav_ros.pose_math import yaw_from_quaternion

THESIS_ORIGIN = (14.081104, 100.612743, 7.0)


@dataclasses.dataclass
class MissionRunnerOptions:
    """The node's parameters; ``region_file`` must be set, ``output_dir`` '' is ``$ROS_HOME/pegasus_mission``."""
    region_file: str = ''
    origin_latitude: float = THESIS_ORIGIN[0]
    origin_longitude: float = THESIS_ORIGIN[1]
    origin_altitude: float = THESIS_ORIGIN[2]
    origin_topic: str = 'local_xy_origin'
    publish_origin: bool = True
    output_dir: str = ''
    image_dir: str = ''
    ready_topic: str = ''
    ready_timeout: float = 120.0
    start_service: str = 'start_mission'
    mission_timeout: float = 900.0
    map_finish_service: str = ''
    map_finish_timeout: float = 300.0
    record_period: float = 10.0
    track_interval: float = 1.0
    snr_interval: float = 1.0
    max_points: int = 3600
    snr_topic_prefix: str = 'pegasus/network/snr'

    @property
    def origin(self):
        return (float(self.origin_latitude), float(self.origin_longitude), float(self.origin_altitude))


PARAMETERS = (ParameterSet(MissionRunnerOptions),)


class MissionRecording(object):
    """The ROS side of a :class:`MissionRecorder`: its subscriptions (a drone's once the mission state names it)
    and the periodic, atomic writes of plan.json and tracks.json into ``output_dir``."""

    def __init__(self, recorder, output_dir, options):
        self.recorder, self.output_dir = recorder, output_dir
        self.prefix = options.snr_topic_prefix.rstrip('/')
        self.lock = threading.Lock()
        self.subscribers = [
            rospy.Subscriber('pegasus/plan/stats', String, self.on_stats, queue_size=2),
            rospy.Subscriber('pegasus/grid_markers', MarkerArray, self.on_markers, queue_size=2),
            rospy.Subscriber('%s/%s' % (self.prefix, STATION), Float64, self.on_snr, callback_args=STATION,
                             queue_size=50)]
        self.known = set()
        self.timer = rospy.Timer(rospy.Duration(max(0.5, float(options.record_period))), lambda event: self.write())

    def on_state(self, state):
        with self.lock:
            self.recorder.on_state(rospy.get_time(), state)
        for entry in state.get('agents') or []:
            name = entry.get('name')
            if name and name not in self.known:
                self.known.add(name)
                self.subscribers += [
                    rospy.Subscriber('pegasus/%s/path' % name, Path, self.on_path, callback_args=name, queue_size=2),
                    rospy.Subscriber('pegasus/%s/global_position/global' % name, NavSatFix, self.on_fix,
                                     callback_args=name, queue_size=20),
                    rospy.Subscriber('%s/%s' % (self.prefix, name), Float64, self.on_snr, callback_args=name,
                                     queue_size=50)]

    def on_stats(self, msg):
        try:
            stats = json.loads(msg.data)
        except ValueError:
            rospy.logwarn_throttle(10, 'pegasus_mission: plan figures are not JSON: %.80s', msg.data)
            return
        with self.lock:
            self.recorder.on_stats(stats)

    def on_markers(self, msg):
        points = {m.ns: [(p.x, p.y) for p in m.points] for m in msg.markers if m.ns in ('viewpoints', 'uncovered')}
        if 'viewpoints' in points:
            with self.lock:
                self.recorder.on_viewpoints(points['viewpoints'], points.get('uncovered', []))

    def on_path(self, msg, name):
        if msg.header.frame_id.lstrip('/') != 'pegasus_map':
            return
        poses = []
        for stamped in msg.poses:
            p, q = stamped.pose.position, stamped.pose.orientation
            poses.append((p.x, p.y, p.z, yaw_from_quaternion(q.x, q.y, q.z, q.w)))
        with self.lock:
            self.recorder.on_path(name, poses)

    def on_fix(self, msg, name):
        if msg.status.status < 0:
            return
        stamp = msg.header.stamp.to_sec() or rospy.get_time()
        with self.lock:
            self.recorder.on_fix(name, stamp, msg.latitude, msg.longitude, msg.altitude)

    def on_snr(self, msg, name):
        with self.lock:
            self.recorder.on_snr(name, rospy.get_time(), msg.data, station_name=STATION)

    def write(self):
        """plan.json and tracks.json, each written whole under a temporary name and renamed."""
        with self.lock:
            plan, tracks = self.recorder.plan(), self.recorder.tracks()
        try:
            atomic_write(os.path.join(self.output_dir, 'plan.json'), json.dumps(plan) + '\n')
            atomic_write(os.path.join(self.output_dir, 'tracks.json'), json.dumps(tracks) + '\n')
        except (OSError, ValueError) as exc:
            rospy.logerr_throttle(30, 'pegasus_mission: cannot write the mission record: %s', exc)

    def close(self):
        self.timer.shutdown()
        self.write()


class MissionRunner(object):
    def __init__(self, polygon, options, recording=None):
        self.polygon = polygon
        self.recording = recording
        self.origin = options.origin
        self.output_dir = options.output_dir
        self.image_dir = options.image_dir
        self.start_service = options.start_service
        self.mission_timeout = float(options.mission_timeout)
        ready_topic = self.ready_topic = options.ready_topic
        self.ready_timeout = float(options.ready_timeout)
        origin_topic, publish_origin = options.origin_topic, bool(options.publish_origin)
        self._ready = not ready_topic
        self._condition = threading.Condition()
        self._state = None
        self._region_accepted = False
        self.origin_pub = rospy.Publisher(origin_topic, PoseStamped, queue_size=1, latch=True) \
            if publish_origin else None
        self.region_pub = rospy.Publisher('pegasus/region_selected', PolygonStamped, queue_size=1, latch=True)
        rospy.Subscriber('pegasus/region', PolygonStamped, self.on_region_echo, queue_size=1)
        rospy.Subscriber('pegasus/mission/state', String, self.on_state, queue_size=20)
        self._links = {}
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=50)
        if ready_topic:
            rospy.Subscriber(ready_topic, Bool, self.on_ready, queue_size=1)

    def on_ready(self, msg):
        with self._condition:
            self._ready = bool(msg.data)
            self._condition.notify_all()

    def on_region_echo(self, msg):
        points = [(round(p.x, 3), round(p.y, 3)) for p in msg.polygon.points]
        with self._condition:
            if points == [(round(x, 3), round(y, 3)) for x, y in self.polygon]:
                self._region_accepted = True
                self._condition.notify_all()

    def on_state(self, msg):
        try:
            state = json.loads(msg.data)
        except ValueError:
            rospy.logwarn_throttle(10, 'pegasus_mission: mission state is not JSON: %.80s', msg.data)
            return
        if self.recording is not None:
            self.recording.on_state(state)
        with self._condition:
            self._state = state
            self._condition.notify_all()

    def on_diagnostics(self, msg):
        for status in msg.status:
            record = endpoint_record(status)
            if record is not None:
                with self._condition:
                    self._links[status.name] = record

    def links(self):
        """{endpoint node: its framing, accepted and dropped datagrams} as last published."""
        with self._condition:
            return {name: dict(record) for name, record in sorted(self._links.items())}

    def wait_for(self, predicate, timeout):
        deadline = rospy.get_time() + timeout
        with self._condition:
            while not rospy.is_shutdown() and not predicate():
                remaining = deadline - rospy.get_time()
                if remaining <= 0:
                    return False
                self._condition.wait(min(remaining, 0.5))
        return predicate()

    def run(self):
        """Fly one mission; returns (success, report dict)."""
        if self.ready_topic:
            rospy.loginfo('pegasus_mission: waiting for %s', self.ready_topic)
            if not self.wait_for(lambda: self._ready, self.ready_timeout):
                return False, {'result': 'failed', 'reason': '%s not ready within %.0f s'
                               % (self.ready_topic, self.ready_timeout)}
        stamp = rospy.Time.now()
        if self.origin_pub is not None:
            origin = PoseStamped()
            origin.header.stamp, origin.header.frame_id = stamp, 'pegasus_map'
            origin.pose.position.y, origin.pose.position.x, origin.pose.position.z = self.origin
            origin.pose.orientation.w = 1.0
            self.origin_pub.publish(origin)
            rospy.loginfo('pegasus_mission: map origin lat %.6f lon %.6f alt %.1f', *self.origin)
        region = PolygonStamped()
        region.header.stamp, region.header.frame_id = stamp, 'pegasus_map'
        region.polygon.points = [Point32(x=x, y=y, z=0.0) for x, y in self.polygon]
        self.region_pub.publish(region)
        if not self.wait_for(lambda: self._region_accepted, 120.0):
            return False, {'result': 'failed', 'reason': 'the planner did not accept the survey polygon'}
        rospy.loginfo('pegasus_mission: the planner has the %d-vertex survey polygon', len(self.polygon))

        rospy.wait_for_service(self.start_service, timeout=120.0)
        start = rospy.ServiceProxy(self.start_service, Trigger)
        # the controller refuses while it lacks the origin or a drone link: retry until it accepts
        deadline = rospy.get_time() + 120.0
        while True:
            response = start()
            if response.success:
                break
            if rospy.get_time() > deadline or rospy.is_shutdown():
                return False, {'result': 'failed', 'reason': 'start_mission refused: %s' % response.message}
            rospy.logwarn_throttle(10, 'pegasus_mission: start_mission refused (%s); retrying', response.message)
            rospy.sleep(1.0)
        rospy.loginfo('pegasus_mission: mission started: %s', response.message)

        def started():
            return self._state is not None and self._state.get('state') not in (None, 'IDLE')
        self.wait_for(started, 30.0)
        number = (self._state or {}).get('mission')
        last = [None]

        def ended():
            state = self._state or {}
            if state.get('state') != last[0]:
                last[0] = state.get('state')
                rospy.loginfo('pegasus_mission: %s', last[0])
            report = state.get('report') or {}
            return state.get('state') == 'IDLE' and report.get('mission') == number

        if not self.wait_for(ended, self.mission_timeout):
            if rospy.is_shutdown():
                report = dict((self._state or {}).get('report') or {})
                report.update(result='failed', reason='interrupted: ROS shut down during %s'
                              % (self._state or {}).get('state'))
                return False, report
            rospy.logerr('pegasus_mission: mission still running after %.0f s: aborting', self.mission_timeout)
            try:
                rospy.ServiceProxy('abort_mission', Trigger)()
            except rospy.ServiceException as exc:
                rospy.logerr('pegasus_mission: abort_mission failed: %s', exc)
            self.wait_for(ended, 120.0)
            report = dict((self._state or {}).get('report') or {})
            report['result'] = 'failed'
            report['reason'] = 'mission timeout (%.0f s)' % self.mission_timeout
            return False, report
        report = dict(self._state['report'])
        return report.get('result') == 'completed', report

    def finish_map(self, service, timeout):
        """{success, message, seconds} of the map's finish service (waited for up to ``timeout`` s)."""
        started = rospy.get_time()
        try:
            rospy.wait_for_service(service, timeout=timeout)
            proxy = rospy.ServiceProxy(service, Trigger)
            answer = [None]
            thread = threading.Thread(target=lambda: answer.__setitem__(0, proxy()), daemon=True)
            thread.start()
            thread.join(max(1.0, timeout - (rospy.get_time() - started)))
            if answer[0] is None:
                raise rospy.ROSException('no answer within %.0f s' % timeout)
            success, message = bool(answer[0].success), answer[0].message
        except (rospy.ROSException, rospy.ServiceException) as exc:
            success, message = False, '%s: %s' % (service, exc)
        (rospy.loginfo if success else rospy.logerr)('pegasus_mission: map: %s', message)
        return {'success': success, 'message': message, 'seconds': rospy.get_time() - started}

    def images(self):
        if not self.image_dir or not os.path.isdir(self.image_dir):
            return []
        return sorted(n for n in os.listdir(self.image_dir) if n.endswith('.jpeg'))


def main():
    rospy.init_node('pegasus_mission')
    try:
        options = PARAMETERS[0].read(rospy)
        origin = options.origin
    except (TypeError, ValueError) as exc:
        rospy.logfatal('pegasus_mission: bad parameter: %s', exc)
        sys.exit(1)
    options.output_dir = options.output_dir or os.path.join(
        os.environ.get('ROS_HOME', os.path.expanduser('~/.ros')), 'pegasus_mission')
    try:
        region = read_region(options.region_file, origin)
    except PlanningError as exc:
        rospy.logfatal('pegasus_mission: %s', exc)
        sys.exit(1)
    os.makedirs(options.output_dir, exist_ok=True)
    output_dir = options.output_dir
    try:
        recorder = MissionRecorder(origin, region.polygon, options.track_interval, options.snr_interval,
                                   options.max_points)
    except ValueError as exc:
        rospy.logfatal('pegasus_mission: bad parameter: %s', exc)
        sys.exit(1)
    recording = MissionRecording(recorder, output_dir, options)
    runner = MissionRunner(region.polygon, options, recording)
    try:
        success, report = runner.run()
    except (rospy.ROSException, rospy.ServiceException) as exc:
        success, report = False, {'result': 'failed', 'reason': str(exc)}
    if options.map_finish_service and not rospy.is_shutdown():
        rospy.loginfo('pegasus_mission: waiting for the map (%s)', options.map_finish_service)
        report['live_map'] = runner.finish_map(options.map_finish_service, float(options.map_finish_timeout))
    recording.close()
    report['images'] = runner.images()
    report['image_dir'] = runner.image_dir
    report['links'] = runner.links()
    path = os.path.join(output_dir, 'mission_report.json')
    atomic_write(path, json.dumps(report, indent=2, sort_keys=False) + '\n')
    (rospy.loginfo if success else rospy.logerr)('pegasus_mission: %s: %s (report %s, %d images)',
                                                 report.get('result'), report.get('reason'), path,
                                                 len(report['images']))
    sys.exit(0 if success else 1)
