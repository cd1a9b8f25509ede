"""A short history of stamped values (GPS fixes, poses) and the nearest one to a time (pure Python)."""
import bisect
import threading


class StampedHistory(object):
    """The last ``size`` values with their stamps (seconds), kept in time order; thread-safe."""

    def __init__(self, size=50):
        if size < 1:
            raise ValueError('history size must be at least 1, got %r' % size)
        self.size = int(size)
        self._stamps = []
        self._values = []
        self._lock = threading.Lock()

    def __len__(self):
        with self._lock:
            return len(self._stamps)

    def add(self, stamp, value):
        """Insert in time order (a late message goes where it belongs); the oldest fall off."""
        stamp = float(stamp)
        with self._lock:
            index = bisect.bisect_right(self._stamps, stamp)
            self._stamps.insert(index, stamp)
            self._values.insert(index, value)
            if len(self._stamps) > self.size:
                del self._stamps[0]
                del self._values[0]

    def nearest(self, stamp, max_age=None):
        """(stamp, value) nearest in time to ``stamp``; ``None`` if empty or farther than ``max_age`` s."""
        stamp = float(stamp)
        with self._lock:
            if not self._stamps:
                return None
            index = bisect.bisect_left(self._stamps, stamp)
            candidates = [i for i in (index - 1, index) if 0 <= i < len(self._stamps)]
            best = min(candidates, key=lambda i: abs(self._stamps[i] - stamp))
            if max_age is not None and abs(self._stamps[best] - stamp) > max_age:
                return None
            return self._stamps[best], self._values[best]
