"""Camera frames and the latch that hands the first frame newer than a request to the image server."""
import collections
import threading

#: One camera frame: ``stamp`` in seconds (the image header's time), ``image`` a numpy array (BGR or mono).
Frame = collections.namedtuple('Frame', 'stamp image')


class FrameLatch(object):
    """Keeps the latest frame; :meth:`wait_newer_than` blocks until one newer than a time arrives."""

    def __init__(self):
        self._frame = None
        self._condition = threading.Condition()

    def put(self, frame):
        with self._condition:
            if self._frame is not None and frame.stamp < self._frame.stamp:
                return  # out of order: keep the newest
            self._frame = frame
            self._condition.notify_all()

    def latest(self):
        with self._condition:
            return self._frame

    def wait_newer_than(self, stamp, timeout):
        """The latest frame if its stamp is later than ``stamp``, waiting up to ``timeout`` s; else ``None``."""
        with self._condition:
            self._condition.wait_for(lambda: self._frame is not None and self._frame.stamp > stamp, timeout)
            if self._frame is not None and self._frame.stamp > stamp:
                return self._frame
            return None
