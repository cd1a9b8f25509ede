"""The ROS side of a UDP endpoint's signing: the key loaded in ``main()``, ``/diagnostics`` at 1 Hz and the
rate-limited log line of what was dropped (shared by the commander, the image publisher, the controller,
the image subscriber and the simulated fleet's host, which publishes the statuses of all the nodes it hosts)."""
import rospy
from diagnostic_msgs.msg import DiagnosticArray

from pegasus_uav_ros.diagnostics import drop_diagnostics, drop_status
from pegasus_uav_ros.protocol.endpoint import Endpoint
from pegasus_uav_ros.protocol.keys import KeyFileError

DIAGNOSTICS_TOPIC = '/diagnostics'
DIAGNOSTICS_PERIOD = 1.0


def open_endpoint(label, key_file):
    """The node's :class:`Endpoint` for ``key_file`` ('' for none); a key file that cannot be used ends the node
    with the reason (``logfatal``, exit status 1). The key is never logged, only its fingerprint."""
    try:
        return Endpoint(key_file)
    except KeyFileError as exc:
        rospy.logfatal('%s: refusing to start: %s', label, exc)
        raise SystemExit(1)


def log_start(label, endpoint):
    """Log the endpoint's framing once its links exist: the key's fingerprint, or the unauthenticated warning."""
    level, text = endpoint.start_message(label)
    (rospy.logwarn if level == 'warn' else rospy.loginfo)(text)


class LinkDiagnostics(object):
    """Publishes the node's drop counters on ``/diagnostics`` (one status named after the node) every second and
    logs what was dropped (``DropStats.log_message``: the first drop at once, then at most every 10 s)."""

    def __init__(self, label, endpoint, name=None, period=DIAGNOSTICS_PERIOD):
        self.label = label
        self.endpoint = endpoint
        self.name = name or rospy.get_name()
        self.publisher = rospy.Publisher(DIAGNOSTICS_TOPIC, DiagnosticArray, queue_size=10)
        self.timer = rospy.Timer(rospy.Duration(period), self.publish)

    def publish(self, _event=None):
        try:
            endpoint = self.endpoint
            self.publisher.publish(drop_diagnostics(self.name, endpoint.drops, endpoint.weakest_framing(),
                                                    rospy.Time.now()))
            message = endpoint.drops.log_message()
            if message:
                rospy.logwarn('%s: %s', self.label, message)
        except Exception as exc:  # diagnostics must never stop the node's timers
            rospy.logerr_throttle(10.0, '%s: diagnostics not published: %r' % (self.label, exc))

    def shutdown(self):
        self.timer.shutdown()


class FleetLinkDiagnostics(object):
    """The ``/diagnostics`` of several endpoints hosted by one process (pegasus_sim_fleet): every second one
    ``DiagnosticArray`` with one status per endpoint, named as the standalone node would be
    (``/uav1/pegasus_commander``), and each endpoint's log line of what it dropped, prefixed with its name."""

    def __init__(self, label, named_endpoints, period=DIAGNOSTICS_PERIOD):
        self.label = label
        self.named_endpoints = list(named_endpoints)
        self.publisher = rospy.Publisher(DIAGNOSTICS_TOPIC, DiagnosticArray, queue_size=10)
        self.timer = rospy.Timer(rospy.Duration(period), self.publish)

    def publish(self, _event=None):
        try:
            array = DiagnosticArray()
            array.header.stamp = rospy.Time.now()
            for name, endpoint in self.named_endpoints:
                array.status.append(drop_status(name, endpoint.drops, endpoint.weakest_framing()))
                message = endpoint.drops.log_message()
                if message:
                    rospy.logwarn('%s %s: %s', self.label, name, message)
            self.publisher.publish(array)
        except Exception as exc:  # diagnostics must never stop the node's timers
            rospy.logerr_throttle(10.0, '%s: diagnostics not published: %r' % (self.label, exc))

    def shutdown(self):
        self.timer.shutdown()
