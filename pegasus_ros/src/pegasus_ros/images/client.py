"""The GCS's image client: REQUEST, then PKT requests with a window, over UDP (pure Python, no rospy).

Stop-and-wait (``window=1``) is the original's behaviour: one PKT request at a time, repeated until its
packet arrives. With a larger window up to ``window`` PKT requests are in flight; replies are accepted in
any order, duplicates and replies of other request cycles are dropped, and a request that is not answered
within its retransmission timeout is sent again, at most ``max_retries`` times. Every PKT request stands
alone, so this works unchanged against a server that answers one datagram at a time, like the original.

The retransmission timeout adapts to the measured round trip (RFC 6298: SRTT + max(G, 4 RTTVAR) with
G = ``min_timeout``, Karn's rule; the first retry of a packet waits one such timeout, each next one twice
as long as the one before, as losses on a radio link are mostly not congestion), capped by ``timeout``, which
is also the wait before the first round-trip sample. The estimate is kept from one image to the next. A REQUEST waits
``timeout`` (the drone waits for a camera frame before it answers) unless the drone has shown that it echoes
request tokens: then a repeated REQUEST is answered from the same image, and the REQUEST is retransmitted on
the adaptive timeout too. Against a drone without tokens (the original, which captures again on every
REQUEST) REQUESTs are never repeated before ``timeout``.

When the drone's REPLY carries a digest (a field the port added), the assembled file is verified against it.

What each received datagram does is :class:`Transfer`'s (pure: no socket, no clock read), so that it can be
fuzzed in-process: :meth:`Transfer.handle_datagram` frames, decodes and judges one datagram and raises only
:class:`TransferError` (an ERR, or an absurd REPLY, of this request cycle). A REPLY announcing more packets than
an image of ``messages.MAX_IMAGE_BYTES`` takes is refused before anything is allocated.
"""
import collections
import hashlib
import os
import select
import time

from pegasus_uav_ros.protocol.framing import FramingError
from pegasus_uav_ros.protocol.messages import (
    Codec,
    ImageCommand,
    ImageRequest,
    ProtocolError,
    make_image_message,
    max_image_pkts,
)

TOKEN_SIZE = 8
#: G of the retransmission timeout, as Linux's TCP_RTO_MIN (RFC 6298's G is the clock granularity): a round
#: trip that jumps (a mesh re-routing, a relay's queue, the emulator falling behind) does not time out every
#: request in flight. With 20 ms, ten simulated drones requested every chunk twice (doc/image-transfer.md).
MIN_TIMEOUT = 0.2


class TransferError(RuntimeError):
    """An image transfer that failed; ``str()`` is the reason, ``stats`` what happened until then."""

    def __init__(self, reason, stats=None):
        RuntimeError.__init__(self, reason)
        self.stats = stats


class TransferStats(object):
    """Counters of one transfer (UDP payload bytes, MD5 framing included)."""

    FIELDS = ('image_bytes', 'total_pkts', 'datagrams_sent', 'datagrams_received', 'bytes_sent', 'bytes_received',
              'request_attempts', 'retries', 'duplicates', 'stale', 'invalid', 'duration', 'digest_verified')

    def __init__(self):
        self.image_bytes = 0
        self.total_pkts = 0
        self.datagrams_sent = 0
        self.datagrams_received = 0
        self.bytes_sent = 0
        self.bytes_received = 0
        self.request_attempts = 0
        self.retries = 0
        self.duplicates = 0
        self.stale = 0
        self.invalid = 0
        self.duration = 0.0
        self.digest_verified = None  # True / False; None: the drone sent no digest

    @property
    def throughput(self):
        """Image bytes per second."""
        return self.image_bytes / self.duration if self.duration > 0 else 0.0

    def as_dict(self):
        record = {name: getattr(self, name) for name in self.FIELDS}
        record['throughput'] = self.throughput
        return record


TransferResult = collections.namedtuple('TransferResult', 'data stats')


class _Pending(object):
    __slots__ = ('sent_at', 'attempts')

    def __init__(self, sent_at):
        self.sent_at = sent_at
        self.attempts = 1


class RetransmissionTimer(object):
    """RFC 6298 retransmission timeout SRTT + max(G, 4 RTTVAR), G = ``min_timeout``, at most ``max_timeout``."""

    def __init__(self, min_timeout, max_timeout):
        self.min_timeout = float(min_timeout)
        self.max_timeout = float(max_timeout)
        self.srtt = None
        self.rttvar = None

    def sample(self, rtt):
        if self.srtt is None:
            self.srtt, self.rttvar = rtt, rtt / 2.0
        else:
            self.rttvar = 0.75 * self.rttvar + 0.25 * abs(self.srtt - rtt)
            self.srtt = 0.875 * self.srtt + 0.125 * rtt

    def timeout(self, attempt=1):
        """The wait after the ``attempt``-th send of a request: the RTO for the first two, then doubling."""
        base = self.max_timeout if self.srtt is None else self.srtt + max(self.min_timeout, 4.0 * self.rttvar)
        return min(self.max_timeout, base * (2 ** max(0, attempt - 2)))


#: What a received datagram did (:meth:`Transfer.handle_datagram`).
INVALID, STALE, REPLIED, CHUNK, DUPLICATE = 'invalid', 'stale', 'replied', 'chunk', 'duplicate'


def _error_text(message):
    return bytes(message.data).decode('utf-8', 'replace') or 'no reason given'


class Transfer(object):
    """One request cycle (``token``) of a fetch: the REQUEST phase until this cycle's REPLY, then the PKT
    phase until every chunk is in. No socket and no clock of its own: the client sends, receives and times.

    ``echoes_tokens``: the drone has shown that it echoes request tokens (a tokenless answer is then not
    this cycle's). Counters go into ``stats`` (a :class:`TransferStats`).
    """

    def __init__(self, codec, token, stats, echoes_tokens=False, on_invalid=None, timer=None):
        self.codec = codec
        self.token = bytes(token)
        self.stats = stats
        self.echoes_tokens = bool(echoes_tokens)
        self.on_invalid = on_invalid or (lambda reason: None)
        self.timer = timer
        self.max_pkts = max_image_pkts(codec.chunk_size)
        self.total = None      # after the REPLY
        self.digest = b''
        self.echoed = b''      # the token the drone echoes in this cycle's PKTs (b'': none)
        self.chunks = None
        self.missing = 0
        self.pending = {}      # pkt_no -> _Pending of the PKT requests in flight

    @property
    def replied(self):
        return self.total is not None

    def handle_datagram(self, datagram, now=0.0, source=None):
        """Frame, decode and judge one received datagram: returns what it did (``invalid``, ``stale``,
        ``replied``, ``chunk``, ``duplicate``); raises :class:`TransferError` only for an ERR or an absurd
        REPLY of this cycle. ``now``: the client's clock, for the round-trip sample of a chunk."""
        self.stats.datagrams_received += 1
        self.stats.bytes_received += len(datagram) if isinstance(datagram, (bytes, bytearray)) else 0
        try:
            message = self.codec.decode(datagram, ImageRequest, source)
        except (FramingError, ProtocolError) as exc:
            self.stats.invalid += 1
            self.on_invalid('dropped a datagram of %d bytes: %s' % (
                len(datagram) if isinstance(datagram, (bytes, bytearray)) else 0, exc))
            return INVALID
        return self.on_message(message, now)

    def on_message(self, message, now=0.0):
        if self.total is None:
            return self._on_request_answer(message)
        return self._on_packet_answer(message, now)

    def _on_request_answer(self, message):
        # Without a token: an original drone, or a tokenless ERR to a late PKT of an earlier cycle from a
        # drone known to echo tokens (then not ours).
        ours = bytes(message.token) == self.token or not (message.token or self.echoes_tokens)
        if not ours or message.command not in (ImageCommand.REPLY, ImageCommand.ERR):
            self.stats.stale += 1  # another cycle's, or a PKT of an earlier cycle
            return STALE
        if message.command == ImageCommand.ERR:
            raise TransferError('the drone answered ERR to REQUEST: %s' % _error_text(message))
        if message.total_pkts == 0:
            raise TransferError('the drone answered REPLY with 0 packets')
        if message.total_pkts > self.max_pkts:
            raise self._refused('the drone announced %d packets: more than the %d of the largest image '
                                'accepted (%d bytes)' % (message.total_pkts, self.max_pkts,
                                                         self.max_pkts * self.codec.chunk_size))
        self.echoes_tokens = bytes(message.token) == self.token
        self.total, self.digest, self.echoed = message.total_pkts, bytes(message.digest), bytes(message.token)
        self.chunks = [None] * self.total
        self.missing = self.total
        return REPLIED

    def _refused(self, reason):
        self.codec.refuse(reason)
        return TransferError(reason)

    def _on_packet_answer(self, message, now):
        if message.command == ImageCommand.ERR and message.pkt_no in self.pending and (
                not message.token or bytes(message.token) == self.echoed):
            # Without a token: the drone has no buffer any more (restarted, or another REQUEST came).
            raise TransferError('the drone answered ERR to PKT %d: %s' % (message.pkt_no, _error_text(message)))
        if bytes(message.token) != self.echoed or message.command != ImageCommand.PKT \
                or message.pkt_no >= self.total or (message.total_pkts and message.total_pkts != self.total):
            self.stats.stale += 1
            return STALE
        if self.chunks[message.pkt_no] is not None:
            self.stats.duplicates += 1
            self.pending.pop(message.pkt_no, None)  # (it came before it was asked for)
            return DUPLICATE
        if not message.data:
            raise TransferError('the drone sent packet %d without data' % message.pkt_no)
        if len(message.data) > self.codec.chunk_size:
            raise self._refused('the drone sent packet %d with %d bytes: more than a chunk (%d)'
                                % (message.pkt_no, len(message.data), self.codec.chunk_size))
        self.chunks[message.pkt_no] = bytes(message.data)
        self.missing -= 1
        entry = self.pending.pop(message.pkt_no, None)
        if entry is not None and entry.attempts == 1 and self.timer is not None:
            self.timer.sample(now - entry.sent_at)
        return CHUNK

    def data(self):
        return b''.join(self.chunks)


class ImageClient(object):
    """Fetches one image per :meth:`fetch` from the drone at ``remote_address`` through the bound ``sock``.

    ``on_invalid(reason)`` is told about each received datagram that is dropped as malformed or corrupt.
    """

    def __init__(self, sock, remote_address, window=16, timeout=1.0, max_retries=10, min_timeout=MIN_TIMEOUT,
                 codec=None, clock=time.monotonic, on_invalid=None):
        if int(window) < 1:
            raise ValueError('window must be at least 1, got %r' % window)
        if not float(timeout) > 0:
            raise ValueError('timeout must be positive, got %r' % timeout)
        if int(max_retries) < 0:
            raise ValueError('max_retries must be 0 or more, got %r' % max_retries)
        self.sock = sock
        self.remote_address = remote_address
        self.window = int(window)
        self.timeout = float(timeout)
        self.max_retries = int(max_retries)
        self.min_timeout = min(float(min_timeout), self.timeout)
        self.codec = codec if codec is not None else Codec()
        self.clock = clock
        self.on_invalid = on_invalid or (lambda reason: None)
        self.timer = RetransmissionTimer(self.min_timeout, self.timeout)
        self.drone_echoes_tokens = False
        self.sock.setblocking(False)

    # -- transport ---------------------------------------------------------------------------------------
    def _send(self, message, stats):
        datagram = self.codec.encode(message)
        try:
            self.sock.sendto(datagram, self.remote_address)
        except OSError as exc:  # e.g. ECONNREFUSED from an earlier ICMP: the request is lost, retries follow
            self.on_invalid('send to %s:%d failed: %s' % (self.remote_address[0], self.remote_address[1], exc))
        stats.datagrams_sent += 1
        stats.bytes_sent += len(datagram)

    def _receive(self, transfer, wait):
        """Hand the datagrams that arrive within ``wait`` seconds to ``transfer`` until one does something
        (not invalid nor stale): returns what it did, ``None`` when the wait is over."""
        deadline = self.clock() + max(0.0, wait)
        while True:
            remaining = deadline - self.clock()
            readable, _, _ = select.select([self.sock], [], [], max(0.0, remaining))
            if not readable:
                return None
            try:
                datagram, source = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                continue
            except OSError as exc:  # ICMP port unreachable surfaces here on Linux
                self.on_invalid('receive failed: %s' % exc)
                if self.clock() >= deadline:
                    return None
                continue
            effect = transfer.handle_datagram(datagram, self.clock(), source)
            if effect not in (INVALID, STALE):
                return effect
            if self.clock() >= deadline:
                return None

    def drain(self):
        """Drop whatever is queued on the socket (late replies of an earlier transfer); returns the count."""
        count = 0
        while True:
            try:
                self.sock.recvfrom(65535)
                count += 1
            except (BlockingIOError, InterruptedError):
                return count
            except OSError:
                continue

    # -- protocol ----------------------------------------------------------------------------------------
    def fetch(self):
        """One image: a :class:`TransferResult`; :class:`TransferError` with the reason if it fails."""
        stats = TransferStats()
        started = self.clock()
        stats.stale += self.drain()
        transfer = Transfer(self.codec, os.urandom(TOKEN_SIZE), stats, self.drone_echoes_tokens, self.on_invalid,
                            self.timer)
        try:
            self._request(transfer)
            self.drone_echoes_tokens = transfer.echoes_tokens
            stats.total_pkts = transfer.total
            self._packets(transfer)
        except TransferError as exc:
            stats.duration = self.clock() - started
            exc.stats = stats
            raise
        data = transfer.data()
        stats.duration = self.clock() - started
        stats.image_bytes = len(data)
        if transfer.digest:
            stats.digest_verified = hashlib.sha256(data).digest() == transfer.digest
            if not stats.digest_verified:
                raise TransferError('the assembled image (%d bytes, %d packets) does not match the digest of the '
                                    "drone's REPLY" % (len(data), transfer.total), stats)
        return TransferResult(data, stats)

    def _request(self, transfer):
        """Send REQUEST (again, on its timeout) until this cycle's REPLY."""
        stats = transfer.stats
        request = make_image_message(ImageCommand.REQUEST)
        request.token = transfer.token
        for attempt in range(1, self.max_retries + 2):
            stats.request_attempts += 1
            if attempt > 1:
                stats.retries += 1
            self._send(request, stats)
            wait = self.timer.timeout(attempt) if self.drone_echoes_tokens else self.timeout
            deadline = self.clock() + wait
            while True:
                effect = self._receive(transfer, deadline - self.clock())
                if effect is None:
                    break
                if transfer.replied:
                    return
        raise TransferError('no REPLY to REQUEST after %d attempts (timeout %.2f s)'
                            % (self.max_retries + 1, self.timeout))

    def _packets(self, transfer):
        stats, pending, timer = transfer.stats, transfer.pending, self.timer
        next_new = 0
        while transfer.missing:
            now = self.clock()
            # Deadlines follow the current estimate: requests sent before the first sample do not wait the
            # whole initial timeout once the round trip is known.
            for pkt_no, entry in pending.items():
                if entry.sent_at + timer.timeout(entry.attempts) <= now:
                    if entry.attempts > self.max_retries:
                        raise TransferError('packet %d of %d not received after %d requests'
                                            % (pkt_no, transfer.total, entry.attempts))
                    entry.attempts += 1
                    entry.sent_at = now
                    stats.retries += 1
                    self._send(make_image_message(ImageCommand.PKT, pkt_no=pkt_no), stats)
            while len(pending) < self.window and next_new < transfer.total:
                if transfer.chunks[next_new] is None:  # (a chunk can come before it is asked for)
                    self._send(make_image_message(ImageCommand.PKT, pkt_no=next_new), stats)
                    pending[next_new] = _Pending(now)
                next_new += 1
            if not pending:
                continue
            next_deadline = min(e.sent_at + timer.timeout(e.attempts) for e in pending.values())
            self._receive(transfer, next_deadline - self.clock())
