"""Small helpers of the tests and benchmark scripts: a free loopback port, a nearest-rank percentile."""
import math
import socket


def free_port():
    """A TCP port on 127.0.0.1 that is free now (for a ROS master of a test's or a benchmark's own)."""
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def percentile(values, q, empty=None):
    """The nearest-rank ``q`` percentile (0..100) of ``values``, one of the values; ``empty`` when there are
    none."""
    if not values:
        return empty
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, int(math.ceil(q / 100.0 * len(ordered))) - 1))]
