"""pegasus_live_map: the map while the drones fly (issue 15), as a ROS node on the GCS or a command on a folder.

As a command (no roscore), with ``--watch`` among the arguments::

    rosrun pegasus_ros pegasus_live_map.py --watch DIR --out DIR --camera-file FILE [--origin LAT,LON,ALT]

(:mod:`pegasus_ros.live_map.cli`). Otherwise the node: every image a drone's image client saves (its
``image_transfer`` record) goes, through a bounded queue and one thread, into the live map engine
(:class:`pegasus_ros.live_map.engine.LiveMap`: the live mosaic at once; its re-adjustment and the refined map by
structure from motion in one background thread, niced); the mosaic and the refined orthophoto are drawn on the
ground in ``pegasus_map`` (PointCloud2, :mod:`pegasus_ros.station.orthophoto`), the planned viewpoints coloured by
coverage. When the mission
ends (the controller's mission state: ``COMPLETE``, or ``IDLE`` with the report of the mission it saw running), or
when ``~finish`` is called, it finishes the final map from the state already built (the outputs of
pegasus_map_builder into ``~out_dir``). One map per node: images after the finish are refused. The engine is made
at the first image, once the map origin is known, with the viewpoints and the region known then.

:ROS Parameters:
    ``~out_dir`` (str, '': ``$ROS_HOME/pegasus_live_map``): mosaic.tif, orthophoto.tif, the final map.
    ``~camera_file`` (str, the simulated camera ``pegasus_uav_ros/calibration/sim_camera.yaml``): the drones'
    camera_calibration YAML.
    ``~agents`` (list of str, []): the image clients' namespaces; the drones named in the mission state are
    followed too (up to ``~max_agents``, 32). ``~record_topic`` (str, ``{ns}/image_transfer``): an image client's
    records; ``~record_topics`` (list of str, []): more record topics, e.g. a test's.
    ``~origin_topic`` (str, ``/local_xy_origin``; '' takes the origin from the first image's geotag),
    ``~plan_topic`` (str, ``pegasus/grid_markers``: the planner's viewpoints), ``~region_topic`` (str,
    ``pegasus/region``), ``~mission_state_topic`` (str, ``pegasus/mission/state``),
    ``~finish_on_mission_end`` (bool, true); ``~finish_wait`` (float, 20 s: at the finish, how long to wait for
    the records of images the mission state counts but the node has not heard of yet).
    ``~frame_id`` (str, ``pegasus_map``); ``~queue_size`` (int, 512 records waiting for the engine; a record
    that finds it full is refused and counted);
    ``~refine_idle`` (float, 0.5 s: the refine thread's pause when there is nothing to do);
    ``~display_period`` (float, 0.25 s: how often the map files are looked at, and at once after each image; the
    coverage at most every second);
    ``~display_resolution`` (float, 0.25 m per point), ``~display_max_points`` (int, 250000);
    ``~marker_scale`` (float, 2 m: the coverage spheres); ``~status_period`` (float, 2 s).
    The engine's settings, every field of :class:`pegasus_ros.live_map.config.LiveMapConfig` under its own name
    (``~mosaic_gsd_m``, ``~mosaic_period_s``, ``~max_images``, ``~refine``, ``~threads``, ``~worker_nice``: the
    refine thread's niceness ...), default the engine's; not ``watch_poll_s``, which only ``--watch`` uses.
:ROS Subscribers:
    the record topics (std_msgs/String, JSON records of pegasus_image_subscriber: ``success``, ``path``), the
    origin (geometry_msgs/PoseStamped: position.y latitude, .x longitude, .z altitude), the plan
    (visualization_msgs/MarkerArray, namespace ``viewpoints``), the region (geometry_msgs/PolygonStamped), the
    mission state (std_msgs/String, JSON).
:ROS Publishers:
    ``~status`` (std_msgs/String, latched): JSON ``state`` (waiting, running, finishing, finished, failed),
    ``message``, ``engine`` (the engine's status), ``records`` (received, queued, refused by reason),
    ``mosaic_latency_s`` (image file saved to the mosaic holding it published) and ``refined_interval_s`` (between
    two refined orthophotos drawn during the flight): count, median, p95, max, ``final`` (the final map's
    summary and ``seconds_after_last_image``).
    ``pegasus/live_map/mosaic`` and ``pegasus/live_map/orthophoto`` (sensor_msgs/PointCloud2, latched: x, y, z,
    rgb), ``pegasus/live_map/coverage`` (visualization_msgs/MarkerArray, latched: the viewpoints, green
    registered, yellow imaged, red uncovered).
:ROS Services:
    ``~finish`` (std_srvs/Trigger): finish the final map (waits for it; the last status is written beside it as
    ``live_map_status.json``); ``message`` says where it is and how
    many images are registered, or why there is none; calling it again answers the same. Before the first image
    it answers ``success: false`` and the node goes on waiting for images.
"""
import collections
import dataclasses
import json
import os
import queue
import sys
import threading
import time

from pegasus_ros.live_map.config import LiveMapConfig
from pegasus_ros.station.config import DisplayConfig
from pegasus_uav_ros.params import ParameterSet

COVERAGE_COLOURS = {'registered': (0.1, 0.85, 0.2), 'imaged': (1.0, 0.85, 0.0), 'uncovered': (0.95, 0.1, 0.1)}
STATES = ('waiting', 'running', 'finishing', 'finished', 'failed')
LOG_PERIOD = 10.0
MAX_SAMPLES = 2000
MAX_PATHS = 20000  #: images remembered (a latched record heard again counts once); beyond, records are refused
STATUS_FILE = 'live_map_status.json'  #: the last status, written into ``out_dir`` by the finish


def default_camera_file():
    """The simulated drones' camera (pegasus_uav_ros/calibration/sim_camera.yaml)."""
    import rospkg
    return os.path.join(rospkg.RosPack().get_path('pegasus_uav_ros'), 'calibration', 'sim_camera.yaml')


@dataclasses.dataclass
class LiveMapNodeOptions:
    """The node's parameters; ``out_dir`` '' is ``$ROS_HOME/pegasus_live_map``, ``camera_file`` '' the simulated
    camera."""
    out_dir: str = ''
    camera_file: str = ''
    agents: list = dataclasses.field(default_factory=list)
    max_agents: int = 32
    record_topic: str = '{ns}/image_transfer'
    record_topics: list = dataclasses.field(default_factory=list)
    origin_topic: str = '/local_xy_origin'
    plan_topic: str = 'pegasus/grid_markers'
    region_topic: str = 'pegasus/region'
    mission_state_topic: str = 'pegasus/mission/state'
    finish_on_mission_end: bool = True
    finish_wait: float = 20.0
    frame_id: str = 'pegasus_map'
    queue_size: int = 512
    refine_idle: float = 0.5
    display_period: float = 0.25
    display_resolution: float = DisplayConfig.orthophoto_resolution  # the station's map display, one default
    display_max_points: int = DisplayConfig.orthophoto_max_points
    marker_scale: float = 2.0
    status_period: float = 2.0


#: the node's own parameters, and the engine's (:class:`LiveMapConfig`: ``~mosaic_gsd_m``, ``~refine`` ...)
PARAMETERS = (ParameterSet(LiveMapNodeOptions), ParameterSet(LiveMapConfig, exclude=('watch_poll_s',)))


def summary_of(samples):
    """{count, median, p95, max} of a list of seconds (None values for none)."""
    values = sorted(samples)
    if not values:
        return {'count': 0, 'median': None, 'p95': None, 'max': None}

    def quantile(q):
        return values[min(len(values) - 1, int(round(q * (len(values) - 1))))]
    return {'count': len(values), 'median': quantile(0.5), 'p95': quantile(0.95), 'max': values[-1]}


def parse_record(text):
    """(path, None) of an image client's record of a saved image, or (None, reason) for one that is not."""
    try:
        record = json.loads(text)
    except ValueError:
        return None, 'not JSON'
    if not isinstance(record, dict):
        return None, 'not a JSON object'
    if not record.get('success'):
        return None, 'transfer failed'
    path = record.get('path')
    if not isinstance(path, str) or not path:
        return None, 'no path'
    return path, None


def mission_ended(state, running):
    """(ended, running mission): whether this mission state ends the mission seen running."""
    name, mission = state.get('state'), state.get('mission')
    if name not in (None, 'IDLE', 'COMPLETE'):
        return False, mission
    report = state.get('report') if isinstance(state.get('report'), dict) else {}
    if name == 'COMPLETE' or (running is not None and name == 'IDLE' and report.get('mission') == running):
        return True, None
    return False, running


class MapFile(object):
    """One of the engine's GeoTIFFs (mosaic.tif, orthophoto.tif): the change of its file since last seen."""

    def __init__(self, path):
        self.path = path
        self.seen = None
        self.updates = []  # wall times at which a new version was drawn

    def changed(self):
        try:
            stat = os.stat(self.path)
        except OSError:
            return None
        key = (stat.st_mtime, stat.st_size, stat.st_ino)
        if key == self.seen:
            return None
        self.seen = key
        return stat.st_mtime


class LiveMapNode(object):
    """The ROS side of a :class:`LiveMap`: records in, engine threads, rviz out, the finish."""

    def __init__(self, options, engine_factory, niceness):
        import rospy
        from sensor_msgs.msg import PointCloud2
        from std_msgs.msg import String
        from std_srvs.srv import Trigger
        from visualization_msgs.msg import MarkerArray
        self.rospy, self.String = rospy, String
        self.options = options
        self.make_engine = engine_factory
        self.niceness = niceness  # the refine thread's, added to the node's: the flight's nodes come first
        self.engine = None
        self.lock = threading.Lock()
        self.state, self.message = 'waiting', 'waiting for images'
        self.origin = None if options.origin_topic else 'from the first image'
        self.viewpoints, self.region = None, None
        self.records = queue.Queue(maxsize=max(1, int(options.queue_size)))
        self.seen_paths = set()
        self.counts = collections.Counter()
        self.refused = collections.Counter()
        self.pending = collections.deque(maxlen=MAX_SAMPLES)   # (saved time, added time) not drawn yet
        self.latencies = collections.deque(maxlen=MAX_SAMPLES)
        self.last_image_time = None
        self.final, self.finish_answer = None, None
        self.finished = threading.Event()
        self.finish_started = False
        self.closed = False           # the engine's finish has begun: records are refused from now on
        self.expected_images = 0      # the images the mission state counts (its drones' ``images``)
        self.coverage_checked = (0.0, None)
        self.in_flight = 0  # records queued or being added
        self.all_added = threading.Condition(self.lock)
        self.draw_lock = threading.Lock()
        self.stop = threading.Event()
        self.wake = threading.Event()  # an image went in: look at the map files now
        self.running_mission = None
        self.files = {'mosaic': MapFile(os.path.join(options.out_dir, 'mosaic.tif')),
                      'orthophoto': MapFile(os.path.join(options.out_dir, 'orthophoto.tif'))}
        self.cloud_pubs = {name: rospy.Publisher('pegasus/live_map/%s' % name, PointCloud2, queue_size=1, latch=True)
                           for name in self.files}
        self.coverage_pub = rospy.Publisher('pegasus/live_map/coverage', MarkerArray, queue_size=1, latch=True)
        self.coverage_seen = None
        self.status_pub = rospy.Publisher('~status', String, queue_size=2, latch=True)
        self.subscribers, self.followed = [], set()
        for topic in options.record_topics:
            self.subscribe_records(topic)
        for name in options.agents:
            self.follow(name)
        self.subscribe_inputs()
        rospy.Service('~finish', Trigger, self.handle_finish)
        self.threads = [threading.Thread(target=self.add_loop, name='live_map_add', daemon=True),
                        threading.Thread(target=self.display_loop, name='live_map_display', daemon=True),
                        threading.Thread(target=self.refine_loop, name='live_map_refine', daemon=True)]
        for thread in self.threads:
            thread.start()
        self.status_timer = rospy.Timer(rospy.Duration(max(0.2, options.status_period)), self.publish_status)
        self.publish_status()

    # -- inputs ---------------------------------------------------------------------------------------------
    def subscribe_inputs(self):
        from geometry_msgs.msg import PolygonStamped, PoseStamped
        from visualization_msgs.msg import MarkerArray
        rospy, o = self.rospy, self.options
        if o.origin_topic:
            self.subscribers.append(rospy.Subscriber(o.origin_topic, PoseStamped, self.on_origin, queue_size=1))
        if o.plan_topic:
            self.subscribers.append(rospy.Subscriber(o.plan_topic, MarkerArray, self.on_plan, queue_size=1))
        if o.region_topic:
            self.subscribers.append(rospy.Subscriber(o.region_topic, PolygonStamped, self.on_region, queue_size=1))
        if o.mission_state_topic:
            self.subscribers.append(rospy.Subscriber(o.mission_state_topic, self.String, self.on_mission_state,
                                                     queue_size=5))

    def follow(self, name):
        if name in self.followed or not name:
            return
        if len(self.followed) >= self.options.max_agents:
            self.rospy.logwarn_throttle(LOG_PERIOD, 'pegasus_live_map: more than %d drones: %s not followed'
                                        % (self.options.max_agents, name))
            return
        self.followed.add(name)
        self.subscribe_records(self.options.record_topic.format(ns=name))

    def subscribe_records(self, topic):
        self.subscribers.append(self.rospy.Subscriber(topic, self.String, self.on_record, callback_args=topic,
                                                      queue_size=50))
        self.rospy.loginfo('pegasus_live_map: images from %s', self.rospy.resolve_name(topic))

    def on_origin(self, msg):
        p = msg.pose.position
        if not (-90.0 <= p.y <= 90.0 and -180.0 <= p.x <= 180.0 and abs(p.z) < 1e5):
            self.rospy.logwarn_throttle(LOG_PERIOD, 'pegasus_live_map: map origin ignored: (%r, %r, %r)'
                                        % (p.y, p.x, p.z))
            return
        with self.lock:
            if self.engine is not None and self.origin != (p.y, p.x, p.z):
                self.rospy.logwarn_throttle(LOG_PERIOD, 'pegasus_live_map: the map origin changed after the first '
                                            'image: the live map keeps its own')
                return
            self.origin = (p.y, p.x, p.z)

    def on_plan(self, msg):
        for marker in msg.markers:
            if marker.ns == 'viewpoints' and marker.header.frame_id.lstrip('/') in ('', self.options.frame_id):
                with self.lock:
                    self.viewpoints = [(p.x, p.y) for p in marker.points]

    def on_region(self, msg):
        if msg.header.frame_id.lstrip('/') in ('', self.options.frame_id) and len(msg.polygon.points) >= 3:
            with self.lock:
                self.region = [(p.x, p.y) for p in msg.polygon.points]

    def on_mission_state(self, msg):
        try:
            state = json.loads(msg.data)
            if not isinstance(state, dict):
                raise ValueError('not a JSON object')
        except ValueError as exc:
            self.rospy.logwarn_throttle(LOG_PERIOD, 'pegasus_live_map: mission state ignored (%s): %.80s'
                                        % (exc, msg.data))
            return
        taken = 0
        for entry in state.get('agents') or []:
            if isinstance(entry, dict) and isinstance(entry.get('name'), str):
                self.follow(entry['name'])
            if isinstance(entry, dict) and isinstance(entry.get('images'), int):
                taken += entry['images']
        with self.lock:
            self.expected_images = max(self.expected_images, taken)
        ended, self.running_mission = mission_ended(state, self.running_mission)
        if ended and self.options.finish_on_mission_end:
            with self.lock:
                start = self.engine is not None and not self.finish_started
            if start:
                self.rospy.loginfo('pegasus_live_map: the mission has ended: finishing the map')
                threading.Thread(target=self.finish, name='live_map_finish', daemon=True).start()

    def on_record(self, msg, topic):
        path, reason = parse_record(msg.data)
        with self.lock:
            self.counts['records'] += 1
            if path is None:
                if reason != 'transfer failed':
                    self.refuse('bad record (%s)' % reason, '%s: %.80s' % (topic, msg.data))
                return
            if path in self.seen_paths:
                return  # a latched record heard again
            if self.closed:
                self.refuse('after the finish', path)
                return
            if len(self.seen_paths) >= MAX_PATHS:
                self.refuse('too many records', path)
                return
            self.seen_paths.add(path)
            self.in_flight += 1
            self.all_added.notify_all()
            self.last_image_time = time.time()
        try:
            saved = os.path.getmtime(path)
        except OSError:
            saved = time.time()
        try:
            self.records.put((path, saved), timeout=0.5)
        except queue.Full:
            self.added()
            with self.lock:
                self.refuse('queue full', path)

    def added(self):
        """One record less in flight."""
        with self.lock:
            self.in_flight -= 1
            self.all_added.notify_all()

    def refuse(self, reason, what):
        """Count and log a refused record (called with the lock)."""
        self.refused[reason] += 1
        self.rospy.logwarn('pegasus_live_map: %s refused: %s', what, reason)

    # -- the engine's threads -------------------------------------------------------------------------------
    def engine_ready(self):
        """The engine, made now if the origin is known (None until then)."""
        with self.lock:
            if self.engine is not None or self.state == 'failed':
                return self.engine
            if self.origin is None:
                return None
            origin = None if isinstance(self.origin, str) else self.origin
            viewpoints, region = self.viewpoints, self.region
        try:
            engine = self.make_engine(origin, viewpoints, region)
        except Exception as exc:  # a bad camera file, an unwritable folder: say it, keep answering
            with self.lock:
                self.state, self.message = 'failed', 'the live map cannot start: %s' % exc
            self.rospy.logerr('pegasus_live_map: %s', self.message)
            return None
        with self.lock:
            self.engine = engine
            self.state, self.message = 'running', 'building the live map in %s' % self.options.out_dir
        self.rospy.loginfo('pegasus_live_map: %s (origin %s, %d viewpoints, region %s)', self.message,
                           origin or 'from the first image', len(viewpoints or []),
                           'of %d vertices' % len(region) if region else 'none')
        return engine

    def add_loop(self):
        while not self.stop.is_set():
            try:
                path, saved = self.records.get(timeout=0.2)
            except queue.Empty:
                continue
            try:
                self.add(path, saved)
            finally:
                self.added()

    def add(self, path, saved):
        """Put one image into the engine (made now if need be), counting what it says."""
        engine = self.engine_ready()
        while engine is None and not self.stop.is_set() and self.state != 'failed':
            self.rospy.logwarn_throttle(LOG_PERIOD, 'pegasus_live_map: waiting for the map origin')
            time.sleep(0.2)
            engine = self.engine_ready()
        if engine is None:
            with self.lock:
                self.refuse('no live map (%s)' % self.message, path)
            return
        try:
            outcome = engine.add_image(path)
        except Exception as exc:  # an engine bug must not stop the live map
            with self.lock:
                self.refuse('engine error %s' % type(exc).__name__, '%s (%s)' % (path, exc))
            return
        added = time.time()
        with self.lock:
            if outcome.accepted:
                self.counts['accepted'] += 1
                self.pending.append((saved, added))
                self.wake.set()
            else:
                # counted by the engine's reason (``no_geotag: uav0-3.jpeg has ...``), logged whole
                self.refuse((outcome.reason or 'skipped').split(':')[0], '%s (%s)' % (path, outcome.reason))

    def refine_loop(self):
        from pegasus_ros.live_map.cli import lower_priority
        problem = lower_priority(self.niceness)
        if problem:
            self.rospy.logwarn('pegasus_live_map: the refine thread is not niced: %s', problem)
        while not self.stop.is_set():
            engine = self.engine
            if engine is None or self.finish_started:
                time.sleep(self.options.refine_idle)
                continue
            try:
                worked = engine.refine_step()
            except Exception as exc:  # the refined map may fail; the mosaic goes on
                self.rospy.logerr_throttle(LOG_PERIOD, 'pegasus_live_map: refine step failed: %s: %s'
                                           % (type(exc).__name__, exc))
                worked = False
            if not worked:
                time.sleep(self.options.refine_idle)

    # -- output ---------------------------------------------------------------------------------------------
    def display_loop(self):
        while not self.stop.is_set():
            self.wake.wait(self.options.display_period)
            self.wake.clear()
            try:
                self.draw()
            except Exception as exc:  # a drawing bug must not stop the map
                self.rospy.logerr_throttle(LOG_PERIOD, 'pegasus_live_map: not drawn: %r' % (exc,))

    def projection(self):
        from pegasus_uav_ros.geodesy import PegasusMapFrame
        origin = self.origin
        if isinstance(origin, tuple):
            return PegasusMapFrame(*origin)
        status = self.engine.status() if self.engine is not None else {}
        origin = status.get('origin')
        return PegasusMapFrame(*origin) if origin else None

    def draw(self):
        if self.engine is None:
            return
        write_pending = getattr(self.engine, 'write_mosaic', None)
        if write_pending is not None and not self.finish_started:
            write_pending(force=False)  # a mosaic held back by its period, not left to the niced thread
        with self.draw_lock:
            self.draw_files()
            self.draw_coverage()

    def draw_files(self):
        for name, map_file in self.files.items():
            mtime = map_file.changed()
            if mtime is not None:
                self.draw_map(name, map_file, mtime)

    def draw_map(self, name, map_file, mtime):
        from pegasus_ros.station.orthophoto import OrthophotoError, cloud_message, load_ground_cloud
        from pegasus_uav_ros.geodesy import GeoError
        projection = self.projection()
        if projection is None:
            map_file.seen = None
            return
        try:
            cloud = load_ground_cloud(map_file.path, projection.to_map, self.options.display_resolution,
                                      self.options.display_max_points, z=-0.05 if name == 'mosaic' else -0.03)
        except (OrthophotoError, GeoError) as exc:
            self.rospy.logwarn_throttle(LOG_PERIOD, 'pegasus_live_map: %s not drawn: %s' % (name, exc))
            map_file.seen = None  # perhaps half replaced: look again
            return
        self.cloud_pubs[name].publish(cloud_message(cloud, self.options.frame_id, self.rospy.Time.now()))
        shown = time.time()
        with self.lock:
            if self.state == 'running':  # the refresh during the flight (not the final map's)
                map_file.updates.append(shown)
                del map_file.updates[:-MAX_SAMPLES]
            if name == 'mosaic':
                while self.pending and self.pending[0][1] <= mtime + 0.01:
                    saved, _ = self.pending.popleft()
                    self.latencies.append(shown - saved)

    def draw_coverage(self):
        from visualization_msgs.msg import Marker, MarkerArray
        checked, seen = self.coverage_checked
        changed = (self.counts['accepted'], len(self.files['orthophoto'].updates), self.state)
        if changed == seen or time.time() - checked < 1.0:
            return
        self.coverage_checked = (time.time(), changed)
        coverage = self.engine.coverage()
        key = json.dumps(coverage, sort_keys=True)
        if key == self.coverage_seen:
            return
        self.coverage_seen = key
        array = MarkerArray()
        clear = Marker()
        clear.action = Marker.DELETEALL
        array.markers.append(clear)
        for index, (status, rgb) in enumerate(sorted(COVERAGE_COLOURS.items())):
            marker = Marker()
            marker.header.frame_id, marker.header.stamp = self.options.frame_id, self.rospy.Time.now()
            marker.ns, marker.id = 'live_map/%s' % status, index
            marker.type, marker.action = Marker.SPHERE_LIST, Marker.ADD
            marker.pose.orientation.w = 1.0
            marker.scale.x = marker.scale.y = marker.scale.z = self.options.marker_scale
            marker.color.r, marker.color.g, marker.color.b = rgb
            marker.color.a = 0.9
            for entry in coverage:
                if entry.get('status') == status:
                    point = type(marker.pose.position)()
                    point.x, point.y, point.z = float(entry['x']), float(entry['y']), 0.5
                    marker.points.append(point)
            if marker.points:
                array.markers.append(marker)
        self.coverage_pub.publish(array)

    def status(self):
        engine_status = {}
        if self.engine is not None:
            try:
                engine_status = self.engine.status()
            except Exception as exc:  # report it, keep publishing
                engine_status = {'error': '%s: %s' % (type(exc).__name__, exc)}
        with self.lock:
            refined = self.files['orthophoto'].updates
            return {'state': self.state, 'message': self.message, 'engine': engine_status,
                    'records': {'received': self.counts['records'], 'accepted': self.counts['accepted'],
                                'queued': self.records.qsize(), 'refused': dict(self.refused)},
                    'agents': sorted(self.followed),
                    'mosaic_latency_s': summary_of(self.latencies),
                    'mosaic_updates': len(self.files['mosaic'].updates),
                    'refined_updates': len(refined),
                    'refined_interval_s': summary_of([b - a for a, b in zip(refined, refined[1:])]),
                    'final': self.final}

    def publish_status(self, _event=None):
        try:
            text = json.dumps(self.status(), sort_keys=True, default=str)
        except (TypeError, ValueError) as exc:
            text = json.dumps({'state': self.state, 'message': 'status not JSON: %s' % exc})
        self.status_pub.publish(self.String(data=text))

    # -- the final map --------------------------------------------------------------------------------------
    def handle_finish(self, _request):
        from std_srvs.srv import TriggerResponse
        ok, message = self.finish()
        return TriggerResponse(success=ok, message=message)

    def finish(self):
        """Finish the final map once (the queued images first); (success, message), the same to every caller."""
        engine = self.engine or (self.engine_ready() if not self.records.empty() else None)
        if engine is None:  # nothing to finish: say so, and keep waiting for images
            with self.lock:
                reason = self.message if self.state == 'failed' else 'no image received yet'
            self.rospy.logwarn('pegasus_live_map: ~finish refused: no map to finish: %s', reason)
            return False, 'no map to finish: %s' % reason
        with self.lock:
            first = not self.finish_started
            self.finish_started = True
        if not first:
            self.finished.wait()
            return self.finish_answer
        with self.lock:
            self.state, self.message = 'finishing', 'finishing the final map'
        self.publish_status()
        deadline = time.time() + max(0.0, float(self.options.finish_wait))
        with self.lock:  # the images the mission took go in first: their records may still be on the way
            while len(self.seen_paths) < self.expected_images and time.time() < deadline and not self.stop.is_set():
                self.all_added.wait(0.2)
            missing = self.expected_images - len(self.seen_paths)
            while self.in_flight > 0 and not self.stop.is_set():
                self.all_added.wait(1.0)
            self.closed = True
            while self.in_flight > 0 and not self.stop.is_set():
                self.all_added.wait(1.0)
        if missing > 0:
            self.rospy.logwarn('pegasus_live_map: %d image(s) the mission counts never reached the live map (%.0f s '
                               'waited)', missing, self.options.finish_wait)
        started = time.time()
        try:
            report = engine.finish()
        except Exception as exc:  # the engine says why: answer it, keep the node
            with self.lock:
                self.state, self.message = 'failed', 'the final map failed: %s: %s' % (type(exc).__name__, exc)
            self.rospy.logerr('pegasus_live_map: %s', self.message)
            return self.finished_with((False, self.message))
        done = time.time()
        report = report if isinstance(report, dict) else {}
        summary = {key: report.get(key) for key in ('images_total', 'images_registered', 'points',
                                                     'mean_reprojection_error_px', 'ground_sampling_distance_m')}
        summary.update(seconds=done - started, out_dir=self.options.out_dir,
                       seconds_after_last_image=None if self.last_image_time is None
                       else done - self.last_image_time)
        message = 'final map in %s: %s of %s images registered (%.1f s)' % (
            self.options.out_dir, summary['images_registered'], summary['images_total'], summary['seconds'])
        with self.lock:
            self.final = summary
            self.state, self.message = 'finished', message
        self.rospy.loginfo('pegasus_live_map: %s', message)
        with self.draw_lock:
            for map_file in self.files.values():
                map_file.seen = None  # draw the final orthophoto
            self.coverage_checked = (0.0, None)
        try:
            self.draw()
        except Exception as exc:  # the map is on disk; the drawing is a bonus
            self.rospy.logwarn('pegasus_live_map: final map not drawn: %r', exc)
        return self.finished_with((True, message))

    def finished_with(self, answer):
        self.finish_answer = answer
        self.finished.set()
        self.publish_status()
        from pegasus_uav_ros.atomic_file import atomic_write
        try:  # the node's figures beside the map, for the mission's record and the benchmark
            atomic_write(os.path.join(self.options.out_dir, STATUS_FILE),
                         json.dumps(self.status(), indent=1, sort_keys=True, default=str) + '\n')
        except (OSError, TypeError, ValueError) as exc:
            self.rospy.logwarn('pegasus_live_map: %s not written: %s', STATUS_FILE, exc)
        return answer

    def shutdown(self):
        self.stop.set()
        self.status_timer.shutdown()


def node_main():
    import rospy
    rospy.init_node('pegasus_live_map')
    try:
        options, config = PARAMETERS[0].read(rospy), PARAMETERS[1].read(rospy)
        options.out_dir = os.path.abspath(options.out_dir or os.path.join(
            os.environ.get('ROS_HOME', os.path.expanduser('~/.ros')), 'pegasus_live_map'))
        options.camera_file = options.camera_file or default_camera_file()
        options.agents = [str(a).strip('/').split('/')[0] for a in options.agents]
        options.record_topics = [str(t) for t in options.record_topics]
        for name in ('display_period', 'refine_idle', 'status_period'):
            if not float(getattr(options, name)) > 0:
                raise ValueError('~%s must be positive' % name)
        if '{ns}' not in options.record_topic:
            raise ValueError('~record_topic must contain {ns}')
    except (TypeError, ValueError) as exc:
        rospy.logfatal('pegasus_live_map: bad parameter: %s', exc)
        sys.exit(1)
    from pegasus_ros.live_map.engine import LiveMap
    os.makedirs(options.out_dir, exist_ok=True)

    def engine_factory(origin, viewpoints, region):
        return LiveMap(options.out_dir, options.camera_file, config=config, origin=origin, viewpoints=viewpoints,
                       region=region)
    node = LiveMapNode(options, engine_factory, config.worker_nice)
    rospy.on_shutdown(node.shutdown)
    rospy.loginfo('pegasus_live_map: camera %s, output %s', options.camera_file, options.out_dir)
    rospy.spin()


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if '--watch' in argv:
        from pegasus_ros.live_map.cli import main as watch_main
        sys.exit(watch_main([a for a in argv if ':=' not in a]))
    node_main()
