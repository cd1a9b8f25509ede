"""A UDP relay on loopback that impairs traffic: delay, jitter, loss, duplication, reordering, stalls.

It sits between the image client and the image server in the tests and in the transfer benchmark:
the client sends to :attr:`UdpRelay.address`, the relay forwards to ``target`` from its own socket and sends
the answers back to the client's address. Each direction draws from its own seeded random generator, so a
run is reproducible for a given traffic pattern. Loopback only; it stops after ``max_datagrams``.
"""
import heapq
import ipaddress
import itertools
import random
import select
import socket
import threading
import time


class Impairment(object):
    """What happens to each datagram in one direction.

    ``delay``: one-way delay (s); ``jitter``: extra delay uniform in [0, jitter] (s); ``loss``,
    ``duplicate``, ``reorder``: probabilities; a reordered datagram is held back by an extra delay uniform in
    [``reorder_delay`` / 2, ``reorder_delay``], so later ones overtake it. ``stall``: for the first ``stall``
    seconds of every ``stall_period`` (from the relay's start) nothing is delivered; what falls due then is
    delivered when the stall ends, as by a mesh re-routing or an emulator that fell behind.
    """

    def __init__(self, delay=0.0, jitter=0.0, loss=0.0, duplicate=0.0, reorder=0.0, reorder_delay=0.005,
                 stall=0.0, stall_period=1.0):
        for name, value in (('loss', loss), ('duplicate', duplicate), ('reorder', reorder)):
            if not 0.0 <= float(value) <= 1.0:
                raise ValueError('%s must be a probability, got %r' % (name, value))
        for name, value in (('delay', delay), ('jitter', jitter), ('reorder_delay', reorder_delay),
                            ('stall', stall)):
            if not float(value) >= 0.0:
                raise ValueError('%s must be 0 or more seconds, got %r' % (name, value))
        if not float(stall_period) > float(stall):
            raise ValueError('stall_period must be longer than the stall, got %r' % (stall_period,))
        self.stall, self.stall_period = float(stall), float(stall_period)
        self.delay, self.jitter = float(delay), float(jitter)
        self.loss, self.duplicate, self.reorder = float(loss), float(duplicate), float(reorder)
        self.reorder_delay = float(reorder_delay)

    def schedule(self, rng):
        """The delays (s) of the copies of one datagram: [] when lost, two when duplicated."""
        if rng.random() < self.loss:
            return []
        copies = 2 if rng.random() < self.duplicate else 1
        delays = []
        for _ in range(copies):
            extra = rng.uniform(0.0, self.jitter) if self.jitter else 0.0
            if self.reorder and rng.random() < self.reorder:
                extra += rng.uniform(self.reorder_delay / 2.0, self.reorder_delay)
            delays.append(self.delay + extra)
        return delays

    def delivery_time(self, due, start):
        """When a datagram due at ``due`` is delivered, stalls counted from ``start``."""
        if not self.stall:
            return due
        phase = (due - start) % self.stall_period
        return due + (self.stall - phase) if phase < self.stall else due


class DirectionStats(object):
    def __init__(self):
        self.datagrams = 0   # arrived at the relay (what the sender put on the wire)
        self.bytes = 0
        self.dropped = 0
        self.duplicated = 0
        self.delivered = 0

    def as_dict(self):
        return dict(self.__dict__)


def _require_loopback(host):
    if not ipaddress.ip_address(socket.gethostbyname(host)).is_loopback:
        raise ValueError('the relay works on loopback only, not %s' % host)


class UdpRelay(object):
    """Forwards client -> ``target`` with ``upstream`` impairment and back with ``downstream``."""

    def __init__(self, target, upstream=None, downstream=None, seed=0, listen_port=0, host='127.0.0.1',
                 max_datagrams=1000000):
        _require_loopback(host)
        _require_loopback(target[0])
        self.target = (target[0], int(target[1]))
        self.upstream = upstream or Impairment()
        self.downstream = downstream or self.upstream
        self._rng_up = random.Random('%s-up' % seed)
        self._rng_down = random.Random('%s-down' % seed)
        self.max_datagrams = int(max_datagrams)
        self.up = DirectionStats()
        self.down = DirectionStats()
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front.bind((host, int(listen_port)))
        self._back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._back.bind((host, 0))
        for sock in (self._front, self._back):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
            sock.setblocking(False)
        self._client = None
        self._queue = []
        self._started = time.monotonic()
        self._sequence = itertools.count()
        self._stop = threading.Event()
        self._thread = None

    @property
    def address(self):
        """Where the client sends to."""
        return self._front.getsockname()

    def start(self):
        self._thread = threading.Thread(target=self._run, name='udp-relay', daemon=True)
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        self._front.close()
        self._back.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def reset_stats(self):
        self.up, self.down = DirectionStats(), DirectionStats()

    def _accept(self, datagram, sock, destination, impairment, rng, stats):
        stats.datagrams += 1
        stats.bytes += len(datagram)
        delays = impairment.schedule(rng)
        if not delays:
            stats.dropped += 1
        elif len(delays) > 1:
            stats.duplicated += 1
        now = time.monotonic()
        for delay in delays:
            due = impairment.delivery_time(now + delay, self._started)
            heapq.heappush(self._queue, (due, next(self._sequence), sock, destination, datagram, stats))

    def _deliver_due(self):
        now = time.monotonic()
        while self._queue and self._queue[0][0] <= now:
            _, _, sock, destination, datagram, stats = heapq.heappop(self._queue)
            try:
                sock.sendto(datagram, destination)
                stats.delivered += 1
            except OSError:
                stats.dropped += 1

    def _run(self):
        handled = 0
        while not self._stop.is_set() and handled < self.max_datagrams:
            wait = 0.05
            if self._queue:
                wait = min(wait, max(0.0, self._queue[0][0] - time.monotonic()))
            try:
                readable, _, _ = select.select([self._front, self._back], [], [], wait)
            except (OSError, ValueError):
                break
            for sock in readable:
                try:
                    datagram, source = sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    continue  # ICMP errors of an earlier send
                handled += 1
                if sock is self._front:
                    self._client = source
                    self._accept(datagram, self._back, self.target, self.upstream, self._rng_up, self.up)
                elif self._client is not None:
                    self._accept(datagram, self._front, self._client, self.downstream, self._rng_down, self.down)
            self._deliver_due()
