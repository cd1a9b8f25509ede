"""ROS 1 serialization (genpy) of ROS messages carried in the protocol's ``bytes`` fields."""
import io

import genpy


def ros_to_bytes(msg):
    """Serialize a genpy message (e.g. ``geometry_msgs/PoseStamped``) to bytes; ``None`` gives ``b''``."""
    if msg is None:
        return b''
    if not isinstance(msg, genpy.Message):
        raise TypeError('expected a ROS message, got %s' % type(msg).__name__)
    buff = io.BytesIO()
    msg.serialize(buff)
    return buff.getvalue()


def ros_from_bytes(msg_class, data):
    """Deserialize ``data`` into a new ``msg_class``; empty data ("not available yet") gives ``None``.

    Raises ``genpy.DeserializationError`` for bytes that are not a ``msg_class``.
    """
    if not data:
        return None
    msg = msg_class()
    try:
        msg.deserialize(bytes(data))
    except genpy.DeserializationError:
        raise
    except Exception as exc:  # struct.error, UnicodeDecodeError, ... on garbage
        raise genpy.DeserializationError('cannot deserialize %d bytes as %s: %s'
                                         % (len(data), msg_class._type, exc))
    return msg
