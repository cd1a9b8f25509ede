"""Image transfer benchmark: stop-and-wait (window 1, the original) against the windowed client.

The drone's image server and the GCS's image client talk through a loopback UDP relay that adds a one-way
delay of RTT/2 (plus jitter) and loses datagrams, in each direction. The same geotagged JPEGs are
transferred with each window at each RTT and loss rate; the table gives the time per image, the throughput
(image bytes per second of transfer, REQUEST included, no camera wait) and the protocol overhead: bytes the
two ends put on the wire (UDP payloads, both directions, lost ones included) over image bytes, and the same
with 28 bytes of IPv4 + UDP header per datagram. The thesis measured 21.8 MB on the wire for 18.6 MB of
images (17 %, 802.11 mesh capture).

    ./pegasus env python3 pegasus_ros/benchmarks/image_transfer_benchmark.py [--images 3] [--rtts 2 20 100]
"""
import argparse
import socket
import sys
import time

import cv2
import numpy as np

from pegasus_ros.images.client import MIN_TIMEOUT, ImageClient, TransferError
from pegasus_testing.loopback_image_server import LoopbackImageServer
from pegasus_testing.udp_relay import Impairment, UdpRelay
from pegasus_uav_ros.geodesy import load_geoid
from pegasus_uav_ros.images.capture import Fix, GeotagEncoder, Intrinsics
from pegasus_uav_ros.images.frames import Frame
from pegasus_uav_ros.images.history import StampedHistory

IP_UDP_HEADER = 28


def synthetic_frames(count, width, height, seed):
    """Aerial-looking texture: noise at several scales (JPEG sizes like a real ground image)."""
    rng = np.random.default_rng(seed)
    frames = []
    for i in range(count):
        image = np.zeros((height, width, 3), np.float32)
        for scale, weight in ((64, 90.0), (16, 50.0), (4, 30.0), (1, 12.0)):
            small = rng.normal(0.0, 1.0, (max(1, height // scale), max(1, width // scale), 3)).astype(np.float32)
            image += weight * cv2.resize(small, (width, height), interpolation=cv2.INTER_CUBIC)
        image = np.clip(image + 128.0, 0, 255).astype(np.uint8)
        frames.append(Frame(1700000000.0 + i, image))
    return frames


def geotagged_jpegs(frames, quality):
    fixes = StampedHistory()
    for frame in frames:
        fixes.add(frame.stamp, Fix(14.081104, 100.612743, 30.0))
    altitude, _ = load_geoid('egm96', 0.0)
    encoder = GeotagEncoder(fixes, StampedHistory(), altitude, quality, 1.0, 'Pegasus', 'benchmark', 4.8,
                            Intrinsics(500.0, 640, 480))
    return [encoder.encode(frame) for frame in frames]


def run(images, window, rtt, loss, args):
    one_way = rtt / 2.0
    impairment = Impairment(delay=one_way, jitter=args.jitter * one_way, loss=loss, duplicate=args.duplicate,
                            reorder=args.reorder, reorder_delay=max(0.002, one_way))
    queue = list(images)
    served = []

    def capture(request_time):
        served.append(queue[len(served) % len(queue)])
        return served[-1]

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(('127.0.0.1', 0))
    results = {'time': 0.0, 'image_bytes': 0, 'retries': 0, 'failures': 0, 'datagrams': 0}
    seed = '%d-%d-%g' % (window, int(rtt * 1000), loss)
    with LoopbackImageServer(capture) as server, UdpRelay(server.address, impairment, seed=seed) as relay:
        client = ImageClient(sock, relay.address, window=window, timeout=args.timeout,
                             max_retries=args.max_retries, min_timeout=args.min_timeout)
        for _ in images:
            try:
                result = client.fetch()
            except TransferError as exc:
                results['failures'] += 1
                print('  transfer failed (window %d, RTT %g ms, loss %g %%): %s' % (window, rtt * 1e3, loss * 100, exc),
                      file=sys.stderr)
                continue
            if result.data != served[-1]:
                raise SystemExit('corrupted transfer: the received image differs from the one served')
            results['time'] += result.stats.duration
            results['image_bytes'] += result.stats.image_bytes
            results['retries'] += result.stats.retries
        time.sleep(rtt)  # the last replies in flight reach the relay's counters
        results['wire_bytes'] = relay.up.bytes + relay.down.bytes
        results['datagrams'] = relay.up.datagrams + relay.down.datagrams
    sock.close()
    results['done'] = len(images) - results['failures']
    return results


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--images', type=int, default=3, help='images per configuration (default 3)')
    parser.add_argument('--windows', type=int, nargs='+', default=[1, 16])
    parser.add_argument('--rtts', type=float, nargs='+', default=[2, 20, 100], help='round trip times, ms')
    parser.add_argument('--losses', type=float, nargs='+', default=[0, 5, 20], help='loss per direction, %%')
    parser.add_argument('--jitter', type=float, default=0.1, help='jitter as a fraction of the one-way delay')
    parser.add_argument('--duplicate', type=float, default=0.0, help='duplication probability')
    parser.add_argument('--reorder', type=float, default=0.0, help='reordering probability')
    parser.add_argument('--width', type=int, default=640)
    parser.add_argument('--height', type=int, default=480)
    parser.add_argument('--quality', type=int, default=90)
    parser.add_argument('--timeout', type=float, default=1.0)
    parser.add_argument('--min-timeout', type=float, default=MIN_TIMEOUT)
    parser.add_argument('--max-retries', type=int, default=10)
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)

    images = geotagged_jpegs(synthetic_frames(args.images, args.width, args.height, args.seed), args.quality)
    sizes = [len(i) for i in images]
    print('%d geotagged JPEGs of %dx%d, %.1f kB on average (%d packets of 944 bytes)'
          % (len(images), args.width, args.height, np.mean(sizes) / 1e3, int(np.ceil(np.mean(sizes) / 944))))
    print('relay: delay RTT/2 per direction, jitter %.0f %% of it, duplication %g, reordering %g; client timeout '
          '%.2f s (adaptive from %.3f s), max_retries %d\n'
          % (args.jitter * 100, args.duplicate, args.reorder, args.timeout, args.min_timeout, args.max_retries))
    print('| RTT ms | loss % | window | images | time/image s | throughput kB/s | speed-up | overhead % '
          '| with IP/UDP % | retries/image |')
    print('|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|')
    for rtt in args.rtts:
        for loss in args.losses:
            baseline = None
            for window in args.windows:
                r = run(images, window, rtt / 1000.0, loss / 100.0, args)
                if not r['done']:
                    print('| %g | %g | %d | 0/%d | - | - | - | - | - | - |' % (rtt, loss, window, len(images)))
                    continue
                throughput = r['image_bytes'] / r['time']
                baseline = baseline or throughput
                served_bytes = r['image_bytes'] + (sum(sizes) - r['image_bytes'])  # failed ones still cost
                overhead = 100.0 * (r['wire_bytes'] / served_bytes - 1.0)
                with_headers = 100.0 * ((r['wire_bytes'] + IP_UDP_HEADER * r['datagrams']) / served_bytes - 1.0)
                print('| %g | %g | %d | %d/%d | %.3f | %.1f | %.1f× | %.1f | %.1f | %.1f |'
                      % (rtt, loss, window, r['done'], len(images), r['time'] / r['done'], throughput / 1e3,
                         throughput / baseline, overhead, with_headers, r['retries'] / r['done']))
                sys.stdout.flush()


if __name__ == '__main__':
    main()
