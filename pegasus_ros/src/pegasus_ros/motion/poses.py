"""Planar poses (x, y, z, yaw) and their conversion to and from ROS messages (genpy messages, no rospy)."""
import collections
import math

from .transforms import wrap_angle


class PoseError(ValueError):
    """A pose that cannot be flown (not finite, zero quaternion)."""


Pose = collections.namedtuple('Pose', 'x y z yaw')
Pose.__doc__ = 'A position in metres and a yaw in radians (ENU: 0 = east/x, counter-clockwise).'


def yaw_from_quaternion(x, y, z, w):
    """The yaw (rotation about z) of a quaternion; ``PoseError`` for a zero or non-finite quaternion."""
    values = (x, y, z, w)
    if not all(math.isfinite(v) for v in values):
        raise PoseError('quaternion %r is not finite' % (values,))
    if sum(v * v for v in values) < 1e-12:
        raise PoseError('zero quaternion')
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw):
    """(x, y, z, w) of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def pose_from_msg(pose):
    """A :class:`Pose` from a ``geometry_msgs/Pose`` (``PoseError`` if it is not finite)."""
    p, q = pose.position, pose.orientation
    if not all(math.isfinite(v) for v in (p.x, p.y, p.z)):
        raise PoseError('position (%r, %r, %r) is not finite' % (p.x, p.y, p.z))
    return Pose(p.x, p.y, p.z, yaw_from_quaternion(q.x, q.y, q.z, q.w))


def pose_to_msg(pose, frame_id='', stamp=None):
    """A ``geometry_msgs/PoseStamped`` of a :class:`Pose`."""
    from geometry_msgs.msg import PoseStamped
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = pose.x, pose.y, pose.z
    (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
     msg.pose.orientation.w) = quaternion_from_yaw(pose.yaw)
    return msg


def yaw_difference(a, b):
    """|a - b| on the circle, radians."""
    return abs(wrap_angle(a - b))


def calibration_square(size, z):
    """The thesis' calibration path in the local frame: (0,0) -> (s,0) -> (s,s) -> (0,s) -> (0,0), yaw along
    each leg. The first pose is the start (the take-off point), the other four are flown."""
    corners = [(0.0, 0.0), (size, 0.0), (size, size), (0.0, size), (0.0, 0.0)]
    poses = [Pose(0.0, 0.0, z, 0.0)]
    for (x0, y0), (x1, y1) in zip(corners, corners[1:]):
        poses.append(Pose(x1, y1, z, math.atan2(y1 - y0, x1 - x0)))
    return poses
