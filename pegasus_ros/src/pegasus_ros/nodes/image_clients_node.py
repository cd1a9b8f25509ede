"""pegasus_image_clients: the GCS's image clients of several drones in one process (as nodelets share one), each
still its own pegasus_image_subscriber to everything else.

Per drone ``NAME`` of ``~clients`` it offers what a ``pegasus_image_subscriber`` in ``<group ns="NAME">``
offers: the service ``/NAME/grab_image``, the topics ``/NAME/image/compressed``, ``image_geotag``,
``image_markers`` and ``image_transfer``, its own UDP socket (``udp_port``) and signed framing
(``Role.gcs_image(index)``, its own drop counters), files ``NAME-i.jpeg`` in ``~save_directory``, and its status on
``/diagnostics`` under ``/NAME/pegasus_image_subscriber``. The transfers are the same code
(:class:`pegasus_ros.nodes.image_subscriber_node.ImageSubscriber`); every service call runs in its own thread, so
the drones' transfers overlap as separate nodes' would. One process, one map origin subscription, one geoid.

Why: one Python process per drone costs about 70 MB on the GCS (doc/fleet-simulation.md); ten drones' clients
cost ten. ``pegasus_fleet.py launch FLEET image_clients_host`` writes it for a fleet (``gcs.launch
image_host:=true``).

:ROS Parameters:
    ``~clients`` (list of dicts, required): one per drone, with the keys of pegasus_image_subscriber's
    parameters of the same names: ``agent_name`` (required: the drone's name, its namespace), ``agent_ip``
    (``127.0.0.1``), ``agent_remote_port`` (7400), ``udp_port`` (required, one per drone), ``index`` (the drone
    index, required with a key), ``key_file`` ('': the MD5 framing).
    Shared by every client, as pegasus_image_subscriber's: ``~bind_address``, ``~save_directory``, ``~window``,
    ``~timeout``, ``~min_timeout``, ``~max_retries``, ``~geoid_model``, ``~geoid_separation``, ``~map_frame``,
    ``~map_origin_topic`` (``/local_xy_origin``: the fleet's one origin).
:ROS Publishers / Subscribers / Services:
    per drone those of pegasus_image_subscriber under ``/NAME/``; ``/diagnostics`` (1 Hz, one status per drone);
    subscribes to ``~map_origin_topic``.
"""
import dataclasses
import os
import socket

import rospy
from geometry_msgs.msg import PoseStamped
from std_srvs.srv import Trigger

from pegasus_ros.images.client import ImageClient
from pegasus_ros.images.store import ImageStore
from pegasus_ros.nodes.image_subscriber_node import LOG_PERIOD, ImageSubscriber, ImageSubscriberOptions
from pegasus_uav_ros.geodesy import load_geoid
from pegasus_uav_ros.nodes.link_diagnostics import FleetLinkDiagnostics, log_start, open_endpoint
from pegasus_uav_ros.params import ParameterSet
from pegasus_uav_ros.protocol import Role
from pegasus_uav_ros.protocol.endpoint import EndpointError, drone_index

CLIENT_KEYS = {'agent_name', 'agent_ip', 'agent_remote_port', 'udp_port', 'index', 'key_file'}
MAX_CLIENTS = 254  # the drone indices of the signed framing
NODE_NAME = 'pegasus_image_subscriber'  # what each hosted client stands for


_CLIENT = ImageSubscriberOptions  # the shared parameters default as pegasus_image_subscriber's (one place)


@dataclasses.dataclass
class ImageClientsOptions:
    """The host's parameters (see the module docstring); the shared ones default as pegasus_image_subscriber's."""
    clients: list = dataclasses.field(default_factory=list)
    bind_address: str = _CLIENT.bind_address
    save_directory: str = _CLIENT.save_directory
    window: int = _CLIENT.window
    timeout: float = _CLIENT.timeout
    min_timeout: float = _CLIENT.min_timeout
    max_retries: int = _CLIENT.max_retries
    geoid_model: str = _CLIENT.geoid_model
    geoid_separation: float = _CLIENT.geoid_separation
    map_frame: str = _CLIENT.map_frame
    map_origin_topic: str = '/local_xy_origin'  # the host runs in the root namespace: the same topic, absolute


@dataclasses.dataclass
class ClientSpec:
    """One drone's client, checked."""
    agent_name: str
    udp_port: int
    agent_ip: str = '127.0.0.1'
    agent_remote_port: int = 7400
    index: int = 0
    key_file: str = ''


def client_specs(entries):
    """The checked :class:`ClientSpec` of ``~clients``; ``ValueError`` saying which entry and why."""
    if not isinstance(entries, list) or not 1 <= len(entries) <= MAX_CLIENTS:
        raise ValueError('~clients must be a list of 1..%d drones, got %r' % (MAX_CLIENTS, entries))
    specs = []
    for number, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise ValueError('~clients[%d] must be a dict, got %r' % (number, entry))
        unknown = set(entry) - CLIENT_KEYS
        if unknown:
            raise ValueError('~clients[%d]: unknown keys %s (known: %s)' % (number, ', '.join(sorted(unknown)),
                                                                           ', '.join(sorted(CLIENT_KEYS))))
        name = entry.get('agent_name')
        if not isinstance(name, str) or not name.strip('/') or '/' in name.strip('/'):
            raise ValueError('~clients[%d]: agent_name must be a drone name (uav0), got %r' % (number, name))
        key_file = str(entry.get('key_file') or '')
        try:
            index = drone_index(entry.get('index'), '/' + name.strip('/'), required=bool(key_file))
            port, remote = int(entry['udp_port']), int(entry.get('agent_remote_port', 7400))
        except KeyError:
            raise ValueError('~clients[%d] (%s): udp_port is required' % (number, name))
        except (EndpointError, TypeError, ValueError) as exc:
            raise ValueError('~clients[%d] (%s): %s' % (number, name, exc))
        if not (0 < port <= 65535 and 0 < remote <= 65535):
            raise ValueError('~clients[%d] (%s): ports must be 1..65535, got %r, %r' % (number, name, port, remote))
        specs.append(ClientSpec(name.strip('/'), port, str(entry.get('agent_ip', '127.0.0.1')), remote, index,
                                key_file))
    for field in ('agent_name', 'udp_port', 'index'):
        values = [getattr(s, field) for s in specs]
        if len(set(values)) != len(values):
            raise ValueError('~clients: two drones with the same %s (%s)' % (field, ', '.join(map(str, values))))
    return specs


PARAMETERS = (ParameterSet(ImageClientsOptions),)


def main():
    rospy.init_node('pegasus_image_clients')
    label = 'pegasus_image_clients'
    try:
        o = PARAMETERS[0].read(rospy)
        specs = client_specs(o.clients)
        ros_home = os.environ.get('ROS_HOME', os.path.join(os.path.expanduser('~'), '.ros'))
        save_directory = o.save_directory or os.path.join(ros_home, 'pegasus_images')
        window, timeout, min_timeout, max_retries = int(o.window), float(o.timeout), float(o.min_timeout), \
            int(o.max_retries)
        altitude, warning = load_geoid(o.geoid_model, float(o.geoid_separation))
    except (TypeError, ValueError) as exc:
        rospy.logfatal('%s: bad parameter: %s', label, exc)
        raise SystemExit(1)
    if warning:
        rospy.logwarn('%s: %s', label, warning)
    subscribers, sockets, endpoints = [], [], []
    for spec in specs:
        endpoint = open_endpoint('%s (%s)' % (label, spec.agent_name), spec.key_file)
        codec = endpoint.codec(Role.gcs_image(spec.index))
        try:
            remote = (socket.gethostbyname(spec.agent_ip), spec.agent_remote_port)
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.bind((o.bind_address, spec.udp_port))
            client = ImageClient(sock, remote, window, timeout, max_retries, min_timeout, codec,
                                 on_invalid=lambda reason, name=spec.agent_name: rospy.logwarn_throttle(
                                     LOG_PERIOD, '%s %s: %s' % (label, name, reason)))
            store = ImageStore(save_directory, spec.agent_name)
        except (ValueError, OSError) as exc:
            rospy.logfatal('%s (%s): %s', label, spec.agent_name, exc)
            raise SystemExit(1)
        sockets.append(sock)
        node = ImageSubscriber(client, store, spec.agent_name, altitude, window, o.map_frame,
                               namespace='/' + spec.agent_name)
        rospy.Service('/%s/grab_image' % spec.agent_name, Trigger, node.handle_grab)
        subscribers.append(node)
        endpoints.append(('/%s/%s' % (spec.agent_name, NODE_NAME), endpoint))
        log_start('%s (%s, drone index %d)' % (label, spec.agent_name, spec.index), endpoint)

    def on_origin(msg):
        for node in subscribers:
            node.on_origin(msg)
    rospy.Subscriber(o.map_origin_topic, PoseStamped, on_origin, queue_size=1)
    for sock in sockets:
        rospy.on_shutdown(sock.close)
    diagnostics = FleetLinkDiagnostics(label, endpoints)
    rospy.on_shutdown(diagnostics.shutdown)
    rospy.loginfo('%s: %d clients (%s), window %d, saving to %s', label, len(specs),
                  ', '.join('%s %s:%d <- UDP %d' % (s.agent_name, s.agent_ip, s.agent_remote_port, s.udp_port)
                            for s in specs), window, save_directory)
    rospy.spin()
