"""pegasus_sim_fleet: several simulated drones in one process, each still its own mavros, camera, commander and
image server to everything else (as nodelets share a process).

Per drone ``uavN`` the process offers what pegasus_sim_uav, pegasus_sim_camera, pegasus_commander and
pegasus_image_publisher offer in ``<group ns="uavN">``: the same topics and services (``uavN/mavros/...``,
``uavN/ground_truth/pose``, ``uavN/camera/image_raw`` and ``camera_info``) and the same UDP servers (the
commander on ``commander_port + N``, the image server on ``image_port + N``, same wire protocol). Between a
drone's own pieces the host takes shortcuts: the commander reads the vehicle's state, pose, GPS and battery
and sends it setpoints, modes and arming directly (setpoints are still published on
``mavros/setpoint_position/local`` when someone else listens), and the image server renders its frame on
request from the drone's true pose instead of keeping a camera stream running: the camera topics carry frames
at ``~camera_rate`` only while they have a subscriber. A topic nobody subscribes to is not even built.

Why: every drone cost four Python processes (about 60 % of a core for ten drones' cameras alone on this
machine; measurements in doc/fleet-simulation.md); one process, one 50 Hz physics loop for all vehicles, one
20 Hz commander loop and one socket selector cut that to a fraction.

Drone N's defaults are those of the fleet launch files: home 4 m east per index and 2 m north of the origin,
heading error [2.5, -3, 4, -1.5, 3.5][N % 5] degrees, RTL_RETURN_ALT 35 + 5 N m, RTL_DESCEND_ALT 20 m, seed N.

:ROS Parameters:
    ``~count`` (int, 3): drones uav0 … uav{count-1}; ``~first`` (int, 0): index of the first one.
    ``~commander_port`` (int, 8444; 4444 behind the network emulator) and ``~image_port`` (int, 7400): UDP
    ports of drone 0 (drone N adds N); ``~bind_address`` (str, ``0.0.0.0``).
    ``~origin_lat``, ``~origin_lon``, ``~origin_alt`` (the thesis origin): the simulation origin.
    ``~heartbeat_timeout`` (float, s, 15): the commanders' watchdog; ``~physics_rate`` (Hz, 50),
    ``~setpoint_rate`` (Hz, 20), ``~camera_rate`` (Hz, 2, while the camera topic has subscribers).
    ``~camera_file`` (str, '': the package's ``calibration/sim_camera.yaml``); the scene is the cameras'
    default scene (one for the whole fleet).
    ``~rtl_return_alt`` (float, m, 35) and ``~rtl_return_alt_step`` (float, m, 5): drone N returns home at
    ``rtl_return_alt + N * rtl_return_alt_step`` (RTL_RETURN_ALT).
    ``~key_file`` (str, ''): the fleet's signing key file (as the commander's and image publisher's
    ``~key_file``): every hosted commander and image server speaks the signed framing only, drone N with the
    sender id of index N (``Role.drone_control(N)``, ``Role.drone_image(N)``); '' for the original MD5 framing,
    with the warning of an unauthenticated channel. Read once at start; the key is never logged.
    Per drone it also sets ``/uavN/pegasus_sim_uav/{origin_*, home_*, heading_error_deg, rtl_*, seed}`` as a
    pegasus_sim_uav of that drone would have them.
:ROS Publishers / Subscribers / Services:
    per drone those of pegasus_sim_uav (``uavN/mavros/...``, ``uavN/ground_truth/pose``) and pegasus_sim_camera
    (``uavN/camera/image_raw``, ``uavN/camera/camera_info``); ``/diagnostics`` (1 Hz): per drone the statuses
    ``/uavN/pegasus_commander`` and ``/uavN/pegasus_image_publisher`` that those nodes publish (accepted and
    dropped datagrams by reason, the framing); ``~statistics`` (std_msgs/String, JSON every
    5 s): per drone the setpoint rate while streaming (Hz, null when not streaming) and the longest gap between
    two setpoints (s), setpoints so far, images served; loop overruns (physics or setpoint loop > 5 periods late).
"""
import dataclasses
import json
import selectors
import socket
import sys
import threading
import time

import numpy as np
import rospy
from cv_bridge import CvBridge
from geometry_msgs.msg import PoseStamped
from mavros_msgs.srv import CommandBoolRequest, SetModeRequest
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import String

from pegasus_uav_ros.camera import CalibrationError, load_calibration
from pegasus_uav_ros.commander import Commander, CommanderConfig
from pegasus_uav_ros.geodesy import load_geoid, offset_geodetic
from pegasus_uav_ros.images.capture import CaptureError, Fix, GeotagEncoder, Intrinsics, heading_from_enu_yaw
from pegasus_uav_ros.images.frames import Frame
from pegasus_uav_ros.images.history import StampedHistory
from pegasus_uav_ros.images.server import ImageServer, UdpImageServer
from pegasus_uav_ros.nodes.link_diagnostics import FleetLinkDiagnostics, log_start, open_endpoint
from pegasus_uav_ros.nodes.sim_camera_node import default_camera_file
from pegasus_uav_ros.nodes.sim_uav_node import SimUavNode
from pegasus_uav_ros.params import ParameterSet
from pegasus_uav_ros.pose_math import yaw_from_quaternion
from pegasus_uav_ros.protocol import Role
from pegasus_uav_ros.protocol.endpoint import Endpoint
from pegasus_uav_ros.sim.frames import THESIS_ORIGIN, DroneFrame, GpsModel, simulation_geoid, world_frame
from pegasus_uav_ros.sim.ground_truth import PoseRejected, camera_pose_from_msg
from pegasus_uav_ros.sim.render import Renderer
from pegasus_uav_ros.sim.scene import SCENE_DEFAULTS, scene_from_config
from pegasus_uav_ros.sim.vehicle import VehicleConfig

HEADING_ERRORS_DEG = (2.5, -3.0, 4.0, -1.5, 3.5)
HOME_EAST_STEP, HOME_NORTH = 4.0, 2.0  # drone N's home: 4 m east per index, 2 m north of the origin
RECEIVE_BUFFER = 65535
LOG_PERIOD = 5.0
STATISTICS_PERIOD = 5.0
MAX_DRONES = 100  # one process; more than this is refused up front (memory: ~15 MB per drone)
MAX_INDEX = 254   # the signed framing's sender id is 1 + index, a uint8
COMMANDER_NODE, IMAGE_PUBLISHER_NODE = 'pegasus_commander', 'pegasus_image_publisher'  # what each drone stands for


@dataclasses.dataclass
class SimFleetOptions:
    """The host's parameters (see the module docstring)."""
    count: int = 3
    first: int = 0
    commander_port: int = 8444
    image_port: int = 7400
    bind_address: str = '0.0.0.0'
    origin_lat: float = THESIS_ORIGIN[0]
    origin_lon: float = THESIS_ORIGIN[1]
    origin_alt: float = THESIS_ORIGIN[2]
    heartbeat_timeout: float = 15.0
    physics_rate: float = 50.0
    setpoint_rate: float = 20.0
    camera_rate: float = 2.0
    camera_file: str = ''
    rtl_return_alt: float = 35.0
    rtl_return_alt_step: float = 5.0
    key_file: str = ''

    def validate(self):
        if not 1 <= int(self.count) <= MAX_DRONES or int(self.first) < 0:
            raise ValueError('~count must be 1..%d and ~first 0 or more, got %r, %r'
                             % (MAX_DRONES, self.count, self.first))
        if int(self.first) + int(self.count) - 1 > MAX_INDEX:
            raise ValueError('drone indices go up to %d (the signed framing\'s sender ids), got uav%d'
                             % (MAX_INDEX, int(self.first) + int(self.count) - 1))
        for name in ('rtl_return_alt', 'rtl_return_alt_step'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1000:
                raise ValueError('~%s must be 0..1000 m, got %r' % (name, value))
        for name in ('physics_rate', 'setpoint_rate', 'camera_rate', 'heartbeat_timeout'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ValueError('~%s must be a positive number, got %r' % (name, value))
        for name in ('commander_port', 'image_port'):
            port = getattr(self, name)
            if not (1 <= int(port) and int(port) + int(self.first) + int(self.count) - 1 <= 65535):
                raise ValueError('~%s %r leaves no room for %d drones' % (name, port, self.count))


class DirectMavros(object):
    """A commander's mavros port wired straight to its vehicle in the same process."""

    def __init__(self, vehicle, setpoint_pub, frame_id='map'):
        self.vehicle, self.setpoint_pub, self.frame_id = vehicle, setpoint_pub, frame_id
        self.setpoints = 0
        self.window = []  # monotonic times of the setpoints since the last statistics

    def take_window(self):
        """(rate in Hz while streaming, longest gap in s) of the setpoints since the last call (None, None when
        fewer than two)."""
        window, self.window = self.window, []
        if len(window) < 2:
            return None, None
        gaps = [b - a for a, b in zip(window, window[1:])]
        return (len(window) - 1) / (window[-1] - window[0]), max(gaps)

    def publish_setpoint(self, pose):
        msg = PoseStamped()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = self.frame_id
        msg.pose = pose
        self.vehicle.on_setpoint(msg)
        self.setpoints += 1
        self.window.append(time.monotonic())
        if self.setpoint_pub.get_num_connections() > 1:  # someone besides the vehicle's own subscriber
            self.setpoint_pub.publish(msg)

    def request_mode(self, mode):
        self.vehicle.on_set_mode(SetModeRequest(base_mode=0, custom_mode=mode))

    def request_arming(self, value):
        self.vehicle.on_arming(CommandBoolRequest(value=bool(value)))


class HostedDrone(object):
    """One drone of the fleet: vehicle, commander (UDP), image server (UDP), camera topics."""

    def __init__(self, name, index, vehicle, options, renderer, render_lock, calibration, altitude):
        self.name, self.index, self.vehicle = name, index, vehicle
        # one endpoint (key, drop counters) per hosted node, as the standalone nodes have
        self.command_endpoint = Endpoint(options.key_file)
        self.image_endpoint = Endpoint(options.key_file)
        self.renderer, self.render_lock = renderer, render_lock
        self.lock = threading.Lock()
        self.setpoint_pub = rospy.Publisher(name + '/mavros/setpoint_position/local', PoseStamped, queue_size=10)
        self.mavros = DirectMavros(vehicle, self.setpoint_pub)
        config = CommanderConfig(setpoint_rate_hz=options.setpoint_rate, heartbeat_timeout_s=options.heartbeat_timeout)
        self.commander = Commander(self.mavros, config, log=self._log,
                                   codec=self.command_endpoint.codec(Role.drone_control(index)))
        vehicle.listeners.append(self._on_vehicle)
        self.command_socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.command_socket.bind((options.bind_address, int(options.commander_port) + index))
        self.command_socket.setblocking(False)
        # images: rendered on request from the true pose
        self.bridge = CvBridge()
        self.info = calibration.to_camera_info(name + '/camera')
        self.info.D = [0.0] * len(self.info.D)
        self.image_pub = rospy.Publisher(name + '/camera/image_raw', Image, queue_size=2)
        self.info_pub = rospy.Publisher(name + '/camera/camera_info', CameraInfo, queue_size=2)
        self.encoder = GeotagEncoder(StampedHistory(50), StampedHistory(50), altitude, 90, 1.0, 'Pegasus',
                                     calibration.camera_name or 'camera', 0.0,
                                     Intrinsics(calibration.fx, calibration.width, calibration.height))
        server = ImageServer(self.capture, self.image_endpoint.codec(Role.drone_image(index)))
        self.image_socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.image_socket.bind((options.bind_address, int(options.image_port) + index))
        self.images = UdpImageServer(server, self.image_socket, rospy.get_time, None, on_error=self._bad_image_datagram)
        self.images_served = 0
        self.stop = threading.Event()
        self.image_thread = threading.Thread(target=self._serve_images, name='%s-images' % name, daemon=True)

    def _log(self, level, message):
        {'debug': rospy.logdebug, 'info': rospy.loginfo, 'warn': rospy.logwarn,
         'error': rospy.logerr}.get(level, rospy.loginfo)('%s: %s' % (self.name, message))

    def _bad_image_datagram(self, address, exc):
        rospy.logwarn_throttle(LOG_PERIOD, '%s image server: ignored a datagram from %s: %s' % (self.name, address,
                                                                                            exc))

    # --- vehicle -> commander and image geotags, in-process ------------------------------------------------------
    def _on_vehicle(self, built):
        now = rospy.get_time()
        with self.lock:
            if 'state' in built:
                self.commander.on_state(built['state'], now)
            if 'pose' in built:
                self.commander.on_local_pose(built['pose'], now)
            if 'global' in built:
                self.commander.on_gps(built['global'], now)
            if 'battery' in built:
                self.commander.on_battery(built['battery'], now)
        if 'global' in built:
            fix = built['global']
            self.encoder.fixes.add(fix.header.stamp.to_sec(), Fix(fix.latitude, fix.longitude, fix.altitude))
        if 'pose' in built:
            q = built['pose'].pose.orientation
            try:
                self.encoder.headings.add(built['pose'].header.stamp.to_sec(),
                                          heading_from_enu_yaw(yaw_from_quaternion(q.x, q.y, q.z, q.w)))
            except ValueError:
                pass

    # --- commander ------------------------------------------------------------------------------------------------
    def tick_commander(self, now):
        with self.lock:
            self.commander.tick(now)

    def on_command_datagram(self):
        while True:
            try:
                datagram, source = self.command_socket.recvfrom(RECEIVE_BUFFER)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:
                rospy.logwarn_throttle(LOG_PERIOD, '%s commander: UDP receive failed: %s' % (self.name, exc))
                return
            try:
                with self.lock:
                    reply = self.commander.handle_datagram(datagram, rospy.get_time(), source)
            except Exception as exc:  # keep serving heartbeats whatever one datagram does
                rospy.logerr_throttle(LOG_PERIOD, '%s commander: datagram not handled: %r' % (self.name, exc))
                continue
            if reply is not None:
                try:
                    self.command_socket.sendto(reply, source)
                except OSError as exc:
                    rospy.logwarn_throttle(LOG_PERIOD, '%s: heartbeat reply failed: %s' % (self.name, exc))

    # --- camera ---------------------------------------------------------------------------------------------------
    def render(self):
        """(stamp, BGR image) of the drone's current true pose; CaptureError if there is none yet."""
        latest = self.vehicle.latest
        if latest is None:
            raise CaptureError('the vehicle has not started yet')
        snapshot, stamp = latest
        try:
            pose = camera_pose_from_msg(self.vehicle.truth_msg(snapshot, stamp), 'world')
        except PoseRejected as exc:
            raise CaptureError('no usable true pose: %s' % exc)
        with self.render_lock:
            image = self.renderer.render(pose)
        return stamp, image

    def publish_frame(self, stamp, image):
        if not self.image_pub.get_num_connections() and not self.info_pub.get_num_connections():
            return
        msg = self.bridge.cv2_to_imgmsg(image, 'bgr8')
        msg.header.stamp, msg.header.frame_id = stamp, self.info.header.frame_id
        self.info.header.stamp = stamp
        self.image_pub.publish(msg)
        self.info_pub.publish(self.info)

    def camera_tick(self):
        if self.image_pub.get_num_connections() or self.info_pub.get_num_connections():
            try:
                self.publish_frame(*self.render())
            except CaptureError:
                pass

    def capture(self, request_time):
        """The image server's capture: a frame rendered now (newer than the request), geotagged."""
        stamp, image = self.render()
        self.publish_frame(stamp, image)
        self.images_served += 1
        return self.encoder.encode(Frame(stamp.to_sec(), image))

    def _serve_images(self):
        try:
            self.images.serve(self.stop)
        except Exception as exc:  # the server thread must not die silently
            rospy.logerr('%s image server stopped: %s' % (self.name, exc))

    def endpoints(self):
        """[(status name, endpoint)]: the names the standalone commander and image publisher publish under."""
        return [('/%s/%s' % (self.name, COMMANDER_NODE), self.command_endpoint),
                ('/%s/%s' % (self.name, IMAGE_PUBLISHER_NODE), self.image_endpoint)]

    def start(self):
        self.image_thread.start()

    def shutdown(self):
        self.stop.set()
        self.image_thread.join(2.0)
        self.image_socket.close()
        self.command_socket.close()


def make_vehicle(index, name, options, world):
    home_lat, home_lon = offset_geodetic(options.origin_lat, options.origin_lon, HOME_EAST_STEP * index, HOME_NORTH)
    frame = DroneFrame(world, home_lat, home_lon, options.origin_alt,
                       heading_error_deg=HEADING_ERRORS_DEG[index % len(HEADING_ERRORS_DEG)])
    config = VehicleConfig(rtl_return_alt=options.rtl_return_alt + options.rtl_return_alt_step * index,
                           rtl_descend_alt=20.0)
    seeds = np.random.SeedSequence(index).spawn(2)
    gps = GpsModel(world, np.random.default_rng(seeds[0]), 0.1, 0.2, [0.0, 0.0, 0.0])
    rates = {'physics': options.physics_rate, 'global': 10.0, 'state': 1.0, 'battery': 1.0, 'seed': seeds[1]}
    # what a pegasus_sim_uav of this drone would have as parameters, for tools and tests that read them
    prefix = '/%s/pegasus_sim_uav/' % name
    for key, value in dict(origin_lat=options.origin_lat, origin_lon=options.origin_lon, origin_alt=options.origin_alt,
                           home_lat=home_lat, home_lon=home_lon, home_alt=options.origin_alt,
                           heading_error_deg=HEADING_ERRORS_DEG[index % len(HEADING_ERRORS_DEG)],
                           rtl_return_alt=config.rtl_return_alt, rtl_descend_alt=config.rtl_descend_alt,
                           seed=index).items():
        rospy.set_param(prefix + key, value)
    return SimUavNode(config, frame, gps, ['', 'map', name + '_map'], rates, (0.1, 0.2), namespace=name,
                      own_setpoints_from=rospy.get_name())


class SimFleet(object):
    """The drones and the loops that drive them: physics, commanders, camera topics, command sockets."""

    def __init__(self, drones, options):
        self.drones, self.options = drones, options
        self.selector = selectors.DefaultSelector()
        for drone in drones:
            self.selector.register(drone.command_socket, selectors.EVENT_READ, drone)
        self.statistics_pub = rospy.Publisher('~statistics', String, queue_size=1)
        self.overruns = 0
        self.stop = threading.Event()

    def _serve_commands(self):
        while not self.stop.is_set() and not rospy.is_shutdown():
            for key, _ in self.selector.select(0.2):
                key.data.on_command_datagram()

    def _camera_loop(self):
        period = 1.0 / self.options.camera_rate
        while not self.stop.is_set() and not rospy.is_shutdown():
            for drone in self.drones:
                drone.camera_tick()
            time.sleep(period)

    def spin(self):
        for target, name in ((self._serve_commands, 'commands'), (self._camera_loop, 'cameras')):
            threading.Thread(target=target, name=name, daemon=True).start()
        for drone in self.drones:
            drone.start()
        physics_period = 1.0 / self.options.physics_rate
        setpoint_period = 1.0 / self.options.setpoint_rate
        next_physics = next_setpoint = time.monotonic()
        next_statistics = next_physics + STATISTICS_PERIOD
        while not rospy.is_shutdown():
            now = time.monotonic()
            if now >= next_physics:
                for drone in self.drones:
                    drone.vehicle.tick()
                next_physics += physics_period
                if now - next_physics > 5 * physics_period:
                    self.overruns += 1
                    next_physics = now + physics_period
            if now >= next_setpoint:
                ros_now = rospy.get_time()
                for drone in self.drones:
                    drone.tick_commander(ros_now)
                next_setpoint += setpoint_period
                if now - next_setpoint > 5 * setpoint_period:
                    self.overruns += 1
                    next_setpoint = now + setpoint_period
            if now >= next_statistics:
                windows = {d.name: d.mavros.take_window() for d in self.drones}
                self.statistics_pub.publish(String(data=json.dumps(dict(
                    setpoint_rate_hz={n: w[0] and round(w[0], 2) for n, w in windows.items()},
                    setpoint_gap_max_s={n: w[1] and round(w[1], 3) for n, w in windows.items()},
                    setpoints={d.name: d.mavros.setpoints for d in self.drones}, loop_overruns=self.overruns,
                    images_served={d.name: d.images_served for d in self.drones}))))
                next_statistics += STATISTICS_PERIOD
            time.sleep(max(0.0, min(next_physics, next_setpoint) - time.monotonic()))
        self.shutdown()

    def shutdown(self):
        self.stop.set()
        for drone in self.drones:
            drone.shutdown()


PARAMETERS = (ParameterSet(SimFleetOptions),)


def main():
    rospy.init_node('pegasus_sim_fleet')
    while rospy.get_time() == 0.0 and not rospy.is_shutdown():  # use_sim_time before the first /clock
        rospy.rostime.wallsleep(0.05)
    try:
        options = PARAMETERS[0].read(rospy)
        options.validate()
        calibration = load_calibration(options.camera_file or default_camera_file())
        renderer = Renderer(scene_from_config(dict(SCENE_DEFAULTS)), calibration, False)
        altitude, warning = load_geoid('egm96', 0.0)
        world = world_frame(options.origin_lat, options.origin_lon, options.origin_alt,
                            geoid=simulation_geoid(None))
    except (ValueError, TypeError, CalibrationError) as exc:
        rospy.logfatal('pegasus_sim_fleet: bad parameter: %s', exc)
        sys.exit(1)
    fleet_endpoint = open_endpoint('pegasus_sim_fleet', str(options.key_file))  # refuses a bad key file at start
    if warning:
        rospy.logwarn('pegasus_sim_fleet: %s', warning)
    render_lock = threading.Lock()
    drones = []
    try:
        for index in range(int(options.first), int(options.first) + int(options.count)):
            name = 'uav%d' % index
            vehicle = make_vehicle(index, name, options, world)
            drones.append(HostedDrone(name, index, vehicle, options, renderer, render_lock, calibration, altitude))
    except OSError as exc:
        rospy.logfatal('pegasus_sim_fleet: cannot open a UDP server: %s', exc)
        sys.exit(1)
    rospy.loginfo('pegasus_sim_fleet: %d drones %s, commanders on UDP %d.., image servers on UDP %d.., '
                  'physics %.0f Hz, setpoints %.0f Hz', len(drones), ', '.join(d.name for d in drones),
                  int(options.commander_port) + int(options.first), int(options.image_port) + int(options.first),
                  options.physics_rate, options.setpoint_rate)
    fleet_endpoint.framing(Role.drone_control(int(options.first)))  # for the start message only
    log_start('pegasus_sim_fleet (%d drones: every commander and image server)' % len(drones), fleet_endpoint)
    diagnostics = FleetLinkDiagnostics('pegasus_sim_fleet', [e for d in drones for e in d.endpoints()])
    rospy.on_shutdown(diagnostics.shutdown)
    SimFleet(drones, options).spin()
