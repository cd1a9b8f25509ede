"""pegasus_image_subscriber: the GCS's image acquisition service for one drone (thesis section 3.3.4.2).

``grab_image`` asks the drone's pegasus_image_publisher for an image over UDP
(:class:`pegasus_ros.images.client.ImageClient`: up to ``window`` PKT requests in flight, ``window: 1`` is the
original's stop-and-wait), verifies it (the REPLY's digest when the drone sends one), saves it as
``<agent_name>-<i>.jpeg`` in ``save_directory`` (written to a temporary name and renamed when complete: no
partial file ever appears under a final name) and publishes it with its geotag. On a timeout, an ERR or a
broken transfer the service answers ``success: false`` with the reason and no file is written. One node per
drone, in the drone's namespace. With ``~key_file`` it speaks the signed framing only (doc/security.md),
without one the original MD5 framing, with a warning at start; dropped datagrams are counted by reason on
``/diagnostics`` and logged (throttled).

:ROS Parameters:
    ``~agent_name`` (str, the node's namespace, e.g. ``uav0``): the drone; file prefix and marker namespace.
    ``~agent_ip`` (str, ``127.0.0.1``): the drone's address.
    ``~agent_remote_port`` (int, 7400): the drone's image server port (7400 + i on one machine; 7200 + i
    through the network simulator).
    ``~udp_port`` (int, 8200): local UDP port the replies come to (8200 + i).
    ``~bind_address`` (str, ``0.0.0.0``): local address to bind.
    ``~save_directory`` (str, '': ``$ROS_HOME/pegasus_images``): where images are saved (created if missing).
    ``~window`` (int, 16): PKT requests in flight; 1 is stop-and-wait.
    ``~timeout`` (float, 1.0 s): longest wait for a reply before a request is sent again (the first wait, every
    REQUEST, and the cap of the adaptive retransmission timeout).
    ``~min_timeout`` (float, 0.2 s): G of the adaptive retransmission timeout (SRTT + max(G, 4 RTTVAR)).
    ``~max_retries`` (int, 10): resends of one request before the transfer fails.
    ``~interval`` (float, 0 s): when positive, also grab an image every ``interval`` seconds.
    ``~geoid_model`` (str, ``egm96``), ``~geoid_separation`` (float, 0 m): to turn the EXIF altitude (above
    mean sea level) back into the ellipsoid height of the published NavSatFix.
    ``~map_frame`` (str, ``pegasus_map``), ``~map_origin_topic`` (str, ``local_xy_origin``;
    image_subscriber.launch remaps it to the fleet's ``/local_xy_origin``): frame and origin
    of the image markers (no marker until an origin is known).
    ``~key_file`` (str, ''): the signing key file (mode 0600) of this drone's link; '' for the original MD5
    framing.
    ``~index`` (int, from the namespace ``uavN``): the drone index (the drone's sender id is 1 + index);
    required with a key when the namespace is not ``uavN``.
:ROS Publishers:
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, 1 Hz): accepted and dropped datagrams by reason.
    ``image/compressed`` (sensor_msgs/CompressedImage): each saved image (``format: jpeg``).
    ``image_geotag`` (sensor_msgs/NavSatFix, latched): where it was taken (ellipsoid height, as mavros).
    ``image_markers`` (visualization_msgs/Marker, latched): a sphere per image in ``map_frame``.
    ``image_transfer`` (std_msgs/String, latched): JSON transfer record of each grab: ``success``, ``reason``,
    ``path``, ``index``, ``image_bytes``, ``total_pkts``, ``datagrams_sent``, ``datagrams_received``,
    ``bytes_sent``, ``bytes_received``, ``retries``, ``duplicates``, ``stale``, ``invalid``, ``duration`` (s),
    ``throughput`` (image bytes/s), ``digest_verified``, ``window``.
:ROS Subscribers:
    ``<map_origin_topic>`` (geometry_msgs/PoseStamped: position.y latitude, position.x longitude, .z altitude).
:ROS Services:
    ``grab_image`` (std_srvs/Trigger): one image; ``message`` is the saved file's path, or the reason of a
    failure.
"""
import dataclasses
import json
import math
import os
import socket
import threading

import rospy
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CompressedImage, NavSatFix, NavSatStatus
from std_msgs.msg import String
from std_srvs.srv import Trigger, TriggerResponse
from visualization_msgs.msg import Marker

from pegasus_ros.images.client import MIN_TIMEOUT, ImageClient, TransferError
from pegasus_ros.images.store import ExifError, ImageStore, read_geotag
from pegasus_uav_ros.geodesy import PegasusMapFrame, load_geoid
from pegasus_uav_ros.nodes.link_diagnostics import LinkDiagnostics, log_start, open_endpoint
from pegasus_uav_ros.params import ParameterSet
from pegasus_uav_ros.protocol import Role
from pegasus_uav_ros.protocol.endpoint import EndpointError, drone_index

LOG_PERIOD = 5.0


def default_agent_name():
    name = rospy.get_namespace().strip('/').replace('/', '_')
    return name or 'uav'


def looks_like_jpeg(data):
    return data.startswith(b'\xff\xd8') and data.rstrip(b'\x00').endswith(b'\xff\xd9')


class ImageSubscriber(object):
    """One drone's image client: ``grab_image``'s transfer, the saved file, the image, geotag, marker and record
    topics (relative names, or under ``namespace``: a host of several clients gives each its drone's)."""

    def __init__(self, client, store, agent_name, altitude, window, map_frame='pegasus_map', namespace=''):
        self.client = client
        self.store = store
        self.agent_name = agent_name
        self.altitude = altitude
        self.window = window
        self.map_frame = map_frame
        self.projection = None
        self._lock = threading.Lock()
        prefix = namespace.rstrip('/') + '/' if namespace else ''
        self.image_pub = rospy.Publisher(prefix + 'image/compressed', CompressedImage, queue_size=2)
        self.geotag_pub = rospy.Publisher(prefix + 'image_geotag', NavSatFix, queue_size=10, latch=True)
        self.marker_pub = rospy.Publisher(prefix + 'image_markers', Marker, queue_size=100, latch=True)
        self.record_pub = rospy.Publisher(prefix + 'image_transfer', String, queue_size=10, latch=True)

    def on_origin(self, msg):
        lat, lon, alt = msg.pose.position.y, msg.pose.position.x, msg.pose.position.z
        if not (all(math.isfinite(v) for v in (lat, lon, alt)) and -90 <= lat <= 90 and -180 <= lon <= 180):
            rospy.logwarn_throttle(LOG_PERIOD, 'pegasus_image_subscriber: ignored a map origin (%r, %r, %r)'
                                   % (lat, lon, alt))
            return
        try:
            self.projection = PegasusMapFrame(lat, lon, alt)
        except Exception as exc:  # GeoError, or one of pyproj's errors
            rospy.logwarn('pegasus_image_subscriber: cannot project around the origin: %s', exc)

    def handle_grab(self, _request):
        with self._lock:
            ok, message = self.grab()
        return TriggerResponse(success=ok, message=message)

    def grab(self):
        record = {'agent': self.agent_name, 'window': self.window, 'success': False}
        try:
            result = self.client.fetch()
            stats = result.stats
            if not looks_like_jpeg(result.data):
                raise TransferError('the received file (%d bytes) is not a complete JPEG' % len(result.data), stats)
        except TransferError as exc:
            if exc.stats is not None:
                record.update(exc.stats.as_dict())
            return self._failed(record, 'image transfer from %s failed: %s' % (self.agent_name, exc))
        record.update(stats.as_dict())
        try:
            index, path = self.store.save(result.data)
        except OSError as exc:
            return self._failed(record, 'cannot save the image of %s: %s' % (self.agent_name, exc))
        record.update(success=True, reason='', index=index, path=path)
        stamp = rospy.Time.now()
        self._publish_image(result.data, stamp)
        self._publish_geotag(result.data, stamp, index, path)
        self.record_pub.publish(String(data=json.dumps(record, sort_keys=True)))
        rospy.loginfo('pegasus_image_subscriber: %s (%d bytes, %d packets, %d retries, %.3f s, %.0f kB/s)', path,
                      stats.image_bytes, stats.total_pkts, stats.retries, stats.duration, stats.throughput / 1000.0)
        return True, path

    def _failed(self, record, reason):
        record['reason'] = reason
        rospy.logwarn('pegasus_image_subscriber: %s', reason)
        self.record_pub.publish(String(data=json.dumps(record, sort_keys=True)))
        return False, reason

    def _publish_image(self, data, stamp):
        msg = CompressedImage()
        msg.header.stamp = stamp
        msg.header.frame_id = self.agent_name
        msg.format = 'jpeg'
        msg.data = data
        self.image_pub.publish(msg)

    def _publish_geotag(self, data, stamp, index, path):
        try:
            tag = read_geotag(data)
        except ExifError as exc:
            tag, reason = None, str(exc)
        else:
            reason = 'no GPS position in its EXIF'
        if tag is None:
            rospy.logwarn('pegasus_image_subscriber: %s has no usable geotag: %s', path, reason)
            return
        fix = NavSatFix()
        fix.header.stamp = rospy.Time.from_sec(tag.fix_time) if tag.fix_time else stamp
        fix.header.frame_id = self.agent_name
        fix.status.status = NavSatStatus.STATUS_FIX
        fix.status.service = NavSatStatus.SERVICE_GPS
        fix.latitude, fix.longitude = tag.latitude, tag.longitude
        if tag.altitude_msl is None:
            fix.altitude = float('nan')
        else:
            fix.altitude = self.altitude.ellipsoid_height(tag.latitude, tag.longitude, tag.altitude_msl)
        fix.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
        self.geotag_pub.publish(fix)
        if self.projection is None:
            rospy.logwarn_throttle(LOG_PERIOD, 'pegasus_image_subscriber: no map origin yet: no image marker')
            return
        x, y, z = self.projection.to_map_3d(tag.latitude, tag.longitude, tag.altitude_msl)
        marker = Marker()
        marker.header.stamp = stamp
        marker.header.frame_id = self.map_frame
        marker.ns = 'images/%s' % self.agent_name
        marker.id = index
        marker.type = Marker.SPHERE
        marker.action = Marker.ADD
        marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = x, y, z
        marker.pose.orientation.w = 1.0
        marker.scale.x = marker.scale.y = marker.scale.z = 1.0
        marker.color.r, marker.color.g, marker.color.b, marker.color.a = 1.0, 0.6, 0.0, 0.9
        marker.text = os.path.basename(path)
        self.marker_pub.publish(marker)


@dataclasses.dataclass
class ImageSubscriberOptions:
    """The node's parameters; ``agent_name`` '' is the node's namespace, ``save_directory`` ''
    ``$ROS_HOME/pegasus_images``."""
    agent_name: str = ''
    agent_ip: str = '127.0.0.1'
    agent_remote_port: int = 7400
    udp_port: int = 8200
    bind_address: str = '0.0.0.0'
    save_directory: str = ''
    window: int = 16
    timeout: float = 1.0
    min_timeout: float = MIN_TIMEOUT
    max_retries: int = 10
    interval: float = 0.0
    geoid_model: str = 'egm96'
    geoid_separation: float = 0.0
    map_frame: str = 'pegasus_map'
    map_origin_topic: str = 'local_xy_origin'
    key_file: str = ''
    index: object = None  # int; None: from the namespace uavN


PARAMETERS = (ParameterSet(ImageSubscriberOptions),)


def main():
    rospy.init_node('pegasus_image_subscriber')
    try:
        o = PARAMETERS[0].read(rospy)
        agent_name = o.agent_name or default_agent_name()
        agent_ip, remote_port, udp_port, bind_address = o.agent_ip, int(o.agent_remote_port), int(o.udp_port), \
            o.bind_address
        ros_home = os.environ.get('ROS_HOME', os.path.join(os.path.expanduser('~'), '.ros'))
        save_directory = o.save_directory or os.path.join(ros_home, 'pegasus_images')
        window, timeout, min_timeout = int(o.window), float(o.timeout), float(o.min_timeout)
        max_retries, interval = int(o.max_retries), float(o.interval)
        geoid_model, geoid_separation = o.geoid_model, float(o.geoid_separation)
        map_frame, map_origin_topic = o.map_frame, o.map_origin_topic
        key_file = str(o.key_file)
        index = drone_index(o.index, rospy.get_namespace(), required=bool(key_file))
    except (TypeError, ValueError, EndpointError) as exc:
        rospy.logfatal('pegasus_image_subscriber: bad parameter: %s', exc)
        raise SystemExit(1)
    endpoint = open_endpoint('pegasus_image_subscriber', key_file)
    codec = endpoint.codec(Role.gcs_image(index))

    try:
        remote = (socket.gethostbyname(agent_ip), remote_port)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((bind_address, udp_port))
        client = ImageClient(sock, remote, window, timeout, max_retries, min_timeout, codec,
                             on_invalid=lambda reason: rospy.logwarn_throttle(
                                 LOG_PERIOD, 'pegasus_image_subscriber: %s' % reason))
        store = ImageStore(save_directory, agent_name)
        altitude, warning = load_geoid(geoid_model, geoid_separation)
    except (ValueError, OSError) as exc:
        rospy.logfatal('pegasus_image_subscriber: %s', exc)
        raise SystemExit(1)
    if warning:
        rospy.logwarn('pegasus_image_subscriber: %s', warning)
    node = ImageSubscriber(client, store, agent_name, altitude, window, map_frame)
    rospy.Subscriber(map_origin_topic, PoseStamped, node.on_origin, queue_size=1)
    rospy.Service('grab_image', Trigger, node.handle_grab)
    if interval > 0:
        rospy.Timer(rospy.Duration(interval), lambda _event: node.handle_grab(None))
    rospy.on_shutdown(sock.close)
    log_start('pegasus_image_subscriber (%s, drone index %d)' % (agent_name, index), endpoint)
    diagnostics = LinkDiagnostics('pegasus_image_subscriber', endpoint)
    rospy.on_shutdown(diagnostics.shutdown)
    rospy.loginfo('pegasus_image_subscriber: %s at %s:%d, replies to UDP %d, window %d, saving to %s',
                  agent_name, remote[0], remote[1], udp_port, window, store.directory)
    rospy.spin()


if __name__ == '__main__':
    main()
