"""The GCS image client against the drone's image server, directly and through an impaired loopback relay."""
import hashlib
import os
import socket
import threading
import time

import pytest

from pegasus_ros.images.client import ImageClient, RetransmissionTimer, TransferError
from pegasus_ros.images.store import ImageStore
from pegasus_testing.loopback_image_server import LoopbackImageServer
from pegasus_testing.udp_relay import Impairment, UdpRelay
from pegasus_uav_ros.images.server import ImageServer
from pegasus_uav_ros.protocol.messages import Codec, ImageCommand, ImageRequest, make_image_message

CODEC = Codec()
IMAGE = b'\xff\xd8' + os.urandom(30000) + b'\xff\xd9'  # 32 packets


class Captures(object):
    """A different image per capture, remembered, so that a transfer mixing two images shows."""

    def __init__(self, size=20000):
        self.size = size
        self.images = []

    def __call__(self, request_time):
        image = b'\xff\xd8' + os.urandom(self.size) + b'\xff\xd9'
        self.images.append(image)
        return image


@pytest.fixture
def client_socket():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(('127.0.0.1', 0))
    yield sock
    sock.close()


def make_client(sock, address, **kwargs):
    options = dict(window=16, timeout=0.3, max_retries=12, min_timeout=0.02)
    options.update(kwargs)
    return ImageClient(sock, address, **options)


class FakeServer(object):
    """A UDP peer on loopback answering each datagram with ``respond(datagram) -> [datagrams]``."""

    def __init__(self, respond):
        self.respond = respond
        self.received = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(('127.0.0.1', 0))
        self.sock.settimeout(0.05)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    @property
    def address(self):
        return self.sock.getsockname()

    def _run(self):
        while not self._stop.is_set():
            try:
                datagram, source = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            self.received += 1
            for reply in self.respond(datagram):
                self.sock.sendto(reply, source)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(2.0)
        self.sock.close()


IMPAIRED = Impairment(delay=0.001, jitter=0.001, loss=0.2, duplicate=0.1, reorder=0.2, reorder_delay=0.006)


@pytest.mark.parametrize('window', [1, 16])
def test_byte_identical_through_loss_duplication_and_reordering(client_socket, window):
    with LoopbackImageServer(lambda t: IMAGE) as server, UdpRelay(server.address, IMPAIRED, seed=window) as relay:
        result = make_client(client_socket, relay.address, window=window).fetch()
    assert result.data == IMAGE
    assert result.stats.digest_verified is True
    assert result.stats.total_pkts == 32 and result.stats.image_bytes == len(IMAGE)
    # the relay really impaired this transfer, and the client recovered from it
    assert relay.up.dropped + relay.down.dropped > 0 and relay.up.duplicated + relay.down.duplicated > 0
    assert result.stats.retries > 0


def test_duplicates_are_dropped_and_a_duplicated_request_captures_once(client_socket):
    captures = Captures()
    everything_twice = Impairment(duplicate=1.0)
    with LoopbackImageServer(captures) as server, UdpRelay(server.address, everything_twice, seed=1) as relay:
        client = make_client(client_socket, relay.address)
        results = [client.fetch() for _ in range(3)]
    assert len(captures.images) == 3  # each duplicated REQUEST was answered from the same buffer
    assert [r.data for r in results] == captures.images
    assert all(r.stats.duplicates > 0 and r.stats.digest_verified for r in results)


def test_repeated_requests_of_a_slow_capture_do_not_mix_images(client_socket):
    # The capture takes longer than the client's timeout: the REQUEST is sent again while the drone still
    # captures; the repeat must be answered with the same image.
    captures = Captures()

    def slow(request_time):
        time.sleep(0.25)
        return captures(request_time)

    with LoopbackImageServer(slow) as server:
        result = make_client(client_socket, server.address, timeout=0.1).fetch()
    assert result.stats.request_attempts >= 2
    assert captures.images == [result.data]


class LegacyServer(object):
    """The original drone: no token, no digest (it ignores the fields it does not know)."""

    def __init__(self, capture):
        self.server = ImageServer(capture)

    def __call__(self, datagram):
        request = CODEC.decode(datagram, ImageRequest)
        request.ClearField('token')
        replies = []
        for reply in self.server.handle(CODEC.encode(request), 0.0):
            message = CODEC.decode(reply, ImageRequest)
            message.ClearField('token')
            message.ClearField('digest')
            replies.append(CODEC.encode(message))
        return replies


@pytest.mark.parametrize('window', [1, 16])
def test_works_against_a_server_without_the_port_s_fields(client_socket, window):
    with FakeServer(LegacyServer(lambda t: IMAGE)) as server:
        result = make_client(client_socket, server.address, window=window).fetch()
    assert result.data == IMAGE and result.stats.digest_verified is None


def test_a_corrupted_chunk_fails_the_digest(client_socket):
    server = ImageServer(lambda t: IMAGE)

    def tamper(datagram):
        replies = server.handle(datagram, 0.0)
        message = CODEC.decode(replies[0], ImageRequest)
        if message.command == ImageCommand.PKT and message.pkt_no == 5:
            message.data = bytes([message.data[0] ^ 1]) + message.data[1:]
        return [CODEC.encode(message)]

    with FakeServer(tamper) as fake:
        with pytest.raises(TransferError, match='does not match the digest'):
            make_client(client_socket, fake.address).fetch()


def test_a_publisher_that_never_answers(client_socket):
    with FakeServer(lambda datagram: []) as silent:
        client = make_client(client_socket, silent.address, timeout=0.1, max_retries=2)
        started = time.monotonic()
        with pytest.raises(TransferError, match='no REPLY to REQUEST after 3 attempts') as failure:
            client.fetch()
        elapsed = time.monotonic() - started
    assert silent.received == 3 and failure.value.stats.request_attempts == 3
    assert elapsed < 3 * 0.1 + 1.0  # it gives up after its retries, it does not hang


def test_a_publisher_that_answers_err(client_socket):
    err = CODEC.encode(make_image_message(ImageCommand.ERR, data=b'no GPS fix within 1.00 s of the frame'))
    with FakeServer(lambda datagram: [err]) as erring:
        with pytest.raises(TransferError, match='ERR to REQUEST: no GPS fix'):
            make_client(client_socket, erring.address).fetch()


def test_err_during_the_packets(client_socket):
    def respond(datagram):
        request = CODEC.decode(datagram, ImageRequest)
        if request.command == ImageCommand.REQUEST:
            reply = make_image_message(ImageCommand.REPLY, total_pkts=4)
            reply.token = request.token
            return [CODEC.encode(reply)]
        err = make_image_message(ImageCommand.ERR, pkt_no=request.pkt_no, data=b'buffer gone')
        return [CODEC.encode(err)]

    with FakeServer(respond) as erring:
        with pytest.raises(TransferError, match='ERR to PKT [0-3]: buffer gone'):
            make_client(client_socket, erring.address, window=1).fetch()


@pytest.mark.parametrize('garbage', [b'', b'\x00' * 16, b'not a pegasus datagram at all', b'\xff' * 1024])
def test_a_publisher_that_sends_garbage(client_socket, garbage):
    with FakeServer(lambda datagram: [garbage] if garbage else [CODEC.framing.pack(b'\xff\xff\xff')]) as noisy:
        client = make_client(client_socket, noisy.address, timeout=0.1, max_retries=1)
        with pytest.raises(TransferError, match='no REPLY') as failure:
            client.fetch()
    assert failure.value.stats.invalid == 2


def test_late_replies_of_an_earlier_cycle_are_dropped(client_socket):
    with LoopbackImageServer(lambda t: IMAGE) as server:
        stale = make_image_message(ImageCommand.PKT, total_pkts=32, pkt_no=0, data=b'old')
        stale.token = b'earlier!'
        client = make_client(client_socket, server.address)
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for _ in range(3):
            sender.sendto(CODEC.encode(stale), client_socket.getsockname())
        sender.close()
        result = client.fetch()  # drained before the REQUEST, or dropped for their token if still in flight
    assert result.data == IMAGE and result.stats.stale >= 3


def test_foreign_packets_during_a_transfer_are_dropped(client_socket):
    server = ImageServer(lambda t: IMAGE)

    def respond(datagram):
        replies = server.handle(datagram, 0.0)
        request = CODEC.decode(datagram, ImageRequest)
        if request.command == ImageCommand.PKT:
            foreign = make_image_message(ImageCommand.PKT, total_pkts=32, pkt_no=request.pkt_no, data=b'X' * 944)
            foreign.token = b'someone else'
            replies.insert(0, CODEC.encode(foreign))
        return replies

    with FakeServer(respond) as fake:
        result = make_client(client_socket, fake.address).fetch()
    assert result.data == IMAGE and result.stats.stale == 32


def test_relay_drops_everything_at_full_loss(client_socket):
    with LoopbackImageServer(lambda t: IMAGE) as server, UdpRelay(server.address, Impairment(loss=1.0)) as relay:
        with pytest.raises(TransferError, match='no REPLY'):
            make_client(client_socket, relay.address, timeout=0.05, max_retries=1).fetch()
    assert relay.up.datagrams == 2 and relay.up.dropped == 2 and relay.up.delivered == 0


def test_relay_is_loopback_only_and_checks_its_parameters():
    with pytest.raises(ValueError, match='loopback'):
        UdpRelay(('8.8.8.8', 53))
    with pytest.raises(ValueError):
        Impairment(loss=1.5)
    with pytest.raises(ValueError):
        Impairment(delay=-0.1)


def test_impairment_schedule_is_seeded():
    import random
    impairment = Impairment(delay=0.01, jitter=0.005, loss=0.3, duplicate=0.2, reorder=0.3)
    first = [impairment.schedule(random.Random(7)) for _ in range(1)]
    rng_a, rng_b = random.Random(7), random.Random(7)
    runs_a = [impairment.schedule(rng_a) for _ in range(200)]
    runs_b = [impairment.schedule(rng_b) for _ in range(200)]
    assert runs_a == runs_b and runs_a[0] == first[0]
    lost = sum(1 for r in runs_a if not r)
    doubled = sum(1 for r in runs_a if len(r) == 2)
    assert 30 < lost < 90 and 10 < doubled < 60
    assert all(0.01 <= d <= 0.01 + 0.005 + 0.005 for r in runs_a for d in r)


def test_client_parameters_are_checked(client_socket):
    for bad in (dict(window=0), dict(timeout=0), dict(max_retries=-1)):
        with pytest.raises(ValueError):
            make_client(client_socket, ('127.0.0.1', 9), **bad)


def test_retransmission_timer_adapts_and_backs_off():
    timer = RetransmissionTimer(0.02, 1.0)
    assert timer.timeout() == 1.0  # no sample yet: the configured timeout
    for _ in range(20):
        timer.sample(0.01)
    assert timer.timeout() == pytest.approx(0.01 + 0.02, abs=0.003)  # SRTT + G: the variance has vanished
    assert timer.timeout(2) == timer.timeout() and timer.timeout(4) == pytest.approx(4 * timer.timeout())
    assert timer.timeout(20) == 1.0
    for rtt in (0.05, 0.15) * 10:
        timer.sample(rtt)
    assert timer.timeout() > 0.1 + 4 * 0.03  # a varying round trip widens the margin


def test_store_numbers_files_and_never_leaves_a_partial_file(tmp_path):
    directory = tmp_path / 'images' / 'new'
    store = ImageStore(str(directory), 'uav1')
    assert store.save(b'\xff\xd8one\xff\xd9') == (0, str(directory / 'uav1-0.jpeg'))
    assert store.save(b'\xff\xd8two\xff\xd9')[0] == 1
    (directory / 'uav1-7.jpeg').write_bytes(b'older run')
    (directory / 'uav10-9.jpeg').write_bytes(b'another drone')
    assert ImageStore(str(directory), 'uav1').next_index == 8
    with pytest.raises(TypeError):
        store.save(None)  # fails while writing: neither the final name nor the temporary file remains
    assert sorted(os.listdir(str(directory))) == ['uav1-0.jpeg', 'uav1-1.jpeg', 'uav1-7.jpeg', 'uav10-9.jpeg']
    assert (directory / 'uav1-1.jpeg').read_bytes() == b'\xff\xd8two\xff\xd9'
    with pytest.raises(ValueError):
        ImageStore(str(directory), 'a/b')


def test_digest_is_sha256_of_the_file():
    from pegasus_uav_ros.images.server import image_digest
    assert image_digest(IMAGE) == hashlib.sha256(IMAGE).digest()


def test_requests_to_a_drone_without_tokens_are_not_repeated_early(client_socket):
    # The original drone captures again on every REQUEST: repeating it early would mix two images.
    captures = Captures(size=3000)
    first = []

    def capture(request_time):
        if first:
            time.sleep(0.15)  # slow after the first: longer than the adaptive timeout, shorter than `timeout`
        first.append(True)
        return captures(request_time)

    with FakeServer(LegacyServer(capture)) as legacy:
        client = make_client(client_socket, legacy.address, timeout=0.5)
        results = [client.fetch() for _ in range(2)]
    assert not client.drone_echoes_tokens
    assert [r.stats.request_attempts for r in results] == [1, 1]
    assert [r.data for r in results] == captures.images


def test_requests_to_a_drone_with_tokens_are_repeated_on_the_adaptive_timeout(client_socket):
    captures = Captures(size=3000)
    first = []

    def capture(request_time):
        if first:
            time.sleep(0.15)
        first.append(True)
        return captures(request_time)

    with LoopbackImageServer(capture) as server:
        client = make_client(client_socket, server.address, timeout=0.5)
        results = [client.fetch() for _ in range(2)]
    assert client.drone_echoes_tokens
    assert results[1].stats.request_attempts > 1  # repeated while the drone captured ...
    assert [r.data for r in results] == captures.images  # ... and answered from the same image


def test_a_tokenless_err_of_an_earlier_cycle_does_not_fail_the_next_request(client_socket):
    server = ImageServer(lambda t: IMAGE)
    late_err = CODEC.encode(make_image_message(ImageCommand.ERR, pkt_no=3, data=b'no image buffer'))

    def respond(datagram):
        replies = server.handle(datagram, 0.0)
        if CODEC.decode(datagram, ImageRequest).command == ImageCommand.REQUEST:
            replies.insert(0, late_err)  # overtakes the REPLY
        return replies

    with FakeServer(respond) as fake:
        client = make_client(client_socket, fake.address)
        with pytest.raises(TransferError, match='no image buffer'):
            client.fetch()  # not known yet to echo tokens: taken as the original drone's ERR
        client.drone_echoes_tokens = True  # as after one transfer from this drone
        assert client.fetch().data == IMAGE


def test_the_image_clients_host_checks_every_drones_entry():
    """pegasus_image_clients' ~clients: what the fleet tool writes is taken; a bad entry is refused with its
    position and the reason, before any socket opens."""
    from pegasus_ros.nodes.image_clients_node import client_specs
    specs = client_specs([{'agent_name': 'uav0', 'agent_ip': '127.0.0.1', 'agent_remote_port': 7200,
                           'udp_port': 8200, 'index': 0, 'key_file': '/k'},
                          {'agent_name': 'uav1', 'udp_port': 8201}])
    assert [(s.agent_name, s.udp_port, s.agent_remote_port, s.index, s.key_file) for s in specs] == [
        ('uav0', 8200, 7200, 0, '/k'), ('uav1', 8201, 7400, 1, '')]
    for entries, reason in (([], 'a list of 1..254'), ([{'agent_name': 'uav0'}], 'udp_port is required'),
                            ([{'agent_name': 'uav0', 'udp_port': 1, 'colour': 'red'}], 'unknown keys colour'),
                            ([{'agent_name': 'a/b', 'udp_port': 1}], 'agent_name must be a drone name'),
                            ([{'agent_name': 'alpha', 'udp_port': 1, 'key_file': '/k'}], 'cannot tell the drone index'),
                            ([{'agent_name': 'uav0', 'udp_port': 70000}], 'ports must be 1..65535'),
                            ([{'agent_name': 'uav0', 'udp_port': 1}, {'agent_name': 'uav1', 'udp_port': 1}],
                             'the same udp_port')):
        with pytest.raises(ValueError, match=reason):
            client_specs(entries)



BIG_IMAGE = b'\xff\xd8' + os.urandom(120000) + b'\xff\xd9'  # 128 packets, the size of a simulated photo
# a 20 ms round trip, answers held up 150 ms every 0.4 s (the emulator's lag p95 at ten drones before the fix):
# each transfer (about 0.3 s) meets a stall
STALLING = Impairment(delay=0.01, stall=0.15, stall_period=0.4)


def _retries_through_stalls(client_socket, **options):
    """Retries and packets of three images through a link that stalls now and then."""
    retries = packets = 0
    with LoopbackImageServer(lambda t: BIG_IMAGE) as server, \
            UdpRelay(server.address, Impairment(delay=0.01), STALLING) as relay:
        client = ImageClient(client_socket, relay.address, **options)
        for _ in range(3):
            result = client.fetch()
            assert result.data == BIG_IMAGE
            retries += result.stats.retries
            packets += result.stats.total_pkts
    return retries, packets


def test_a_link_that_stalls_is_not_flooded_with_repeated_requests(client_socket):
    # With G = 20 ms every request in flight was repeated at each stall of the emulated mesh: the image traffic
    # doubled and so did the emulator's work (doc/image-transfer.md). The defaults wait the stall out.
    retries, packets = _retries_through_stalls(client_socket)
    # 20 ms repeats the window (16) at every stall, about 17 % here; the margin is for a busy machine's hiccups
    assert retries <= 0.08 * packets
