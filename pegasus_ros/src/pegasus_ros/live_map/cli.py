"""The live map on a folder that images are dropped into (no roscore needed):

    rosrun pegasus_ros pegasus_live_map.py --watch DIR --out DIR --camera-file FILE [--origin LAT,LON,ALT]
        [--viewpoints FILE] [--region FILE]

New ``*.jpg``/``*.jpeg`` files (not hidden ones: atomic writers' temporary names are hidden) are taken once
their size and time have stayed the same for one poll; ``mosaic.tif`` follows each image, the refined map is
built in a worker thread, and the final map is finished when a file named ``DONE`` appears in the folder or on
SIGINT/SIGTERM. Exit status 0 when the final map is built, 1 when it could not be, 2 for bad arguments.
"""
import argparse
import json
import os
import signal
import sys
import threading

from pegasus_ros.mapping import images, sfm

from .config import LiveMapConfig
from .engine import LiveMap

DONE_NAME = 'DONE'


def parser():
    p = argparse.ArgumentParser(
        prog='pegasus_live_map.py --watch',
        description='Build the live mosaic, the refined map and the final map while images are dropped into a '
                    'folder; finish when a file named DONE appears (or on SIGINT).')
    p.add_argument('--watch', required=True, metavar='DIR', help='folder the geotagged JPEG images arrive in')
    p.add_argument('--out', required=True, metavar='DIR', help='output folder (not inside the watched folder)')
    p.add_argument('--camera-file', default=None, metavar='YAML',
                   help='camera_calibration YAML of the images (default: the EXIF focal length)')
    p.add_argument('--origin', default=None, metavar='LAT,LON,ALT',
                   help='origin of pegasus_map, the ground altitude above mean sea level (default: the first '
                        'image\'s position, %.0f m below it)' % LiveMapConfig.assumed_height_m)
    p.add_argument('--viewpoints', default=None, metavar='FILE',
                   help='JSON list of planned viewpoints [[x, y], ...] in pegasus_map, for coverage feedback')
    p.add_argument('--region', default=None, metavar='FILE',
                   help='JSON polygon [[x, y], ...] in pegasus_map: images far outside it are skipped')
    p.add_argument('--no-refine', action='store_true', help='no incremental structure from motion during the '
                                                            'flight (the final map is built at the end)')
    p.add_argument('--quiet', action='store_true', help='no line per image')
    return p


def read_points(path, what):
    """[(x, y), ...] from a JSON file: a list of pairs, or an object with that list under ``what``."""
    if path is None:
        return None
    try:
        with open(path) as stream:
            data = json.load(stream)
    except (OSError, ValueError) as exc:
        raise images.MapInputError('cannot read --%s %s: %s' % (what, path, exc))
    if isinstance(data, dict):
        data = data.get(what)
    try:
        return [(float(p[0]), float(p[1])) for p in data]
    except (TypeError, ValueError, IndexError):
        raise images.MapInputError('--%s %s must hold a JSON list of [x, y] pairs' % (what, path))


class FolderWatcher(object):
    """New, complete JPEG files of a folder, oldest first; ``done()`` when the DONE file is there."""

    def __init__(self, folder):
        self.folder = folder
        self.seen = set()
        self.pending = {}     # name -> (size, mtime) at the last poll

    def done(self):
        return os.path.exists(os.path.join(self.folder, DONE_NAME))

    def poll(self, final=False):
        """Paths of the files that are ready (unchanged since the last poll; every new one when ``final``)."""
        ready = []
        try:
            names = os.listdir(self.folder)
        except OSError:
            return ready
        for name in names:
            if name in self.seen or name.startswith('.') or not name.endswith(images.JPEG_SUFFIXES):
                continue
            path = os.path.join(self.folder, name)
            try:
                stat = os.stat(path)
            except OSError:
                continue
            key = (stat.st_size, stat.st_mtime)
            if final or self.pending.get(name) == key:
                ready.append((stat.st_mtime, name, path))
                self.seen.add(name)
                self.pending.pop(name, None)
            else:
                self.pending[name] = key
        return [path for _, _, path in sorted(ready)]


def lower_priority(niceness):
    """Make the calling thread (and the threads it starts, e.g. pycolmap's) ``niceness`` nicer than the process
    (Linux: per thread); None, or why it could not."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(),
                       os.getpriority(os.PRIO_PROCESS, 0) + int(niceness))
    except (AttributeError, OSError, ValueError) as exc:
        return str(exc)
    return None


def _worker(live, stop, poll_s):
    lower_priority(live.config.worker_nice)
    while not stop.is_set():
        if not live.refine_step():
            stop.wait(poll_s)


def run(args, config=None, log=None, stop=None):
    """Watch, build and finish; returns the final report. ``stop``: a threading.Event that also finishes."""
    log = log or (lambda text: sys.stderr.write(text + '\n'))
    config = config or LiveMapConfig()
    if args.no_refine:
        config.refine = False
    if not os.path.isdir(args.watch):
        raise images.MapInputError('the watched folder %s does not exist' % args.watch)
    sfm.check_output_folder(args.watch, args.out)
    live = LiveMap(args.out, args.camera_file, config, origin=images.parse_origin(args.origin),
                   viewpoints=read_points(args.viewpoints, 'viewpoints'), region=read_points(args.region, 'region'))
    stop = stop or threading.Event()
    worker_stop = threading.Event()
    worker = threading.Thread(target=_worker, args=(live, worker_stop, config.watch_poll_s), daemon=True)
    worker.start()
    watcher = FolderWatcher(args.watch)
    try:
        while not stop.is_set():
            final = watcher.done()
            for path in watcher.poll(final=final):
                outcome = live.add_image(path)
                if not args.quiet:
                    log('%s %s' % (outcome.name, 'in the mosaic' if outcome.accepted else 'skipped: ' + outcome.reason))
            if final:
                break
            stop.wait(config.watch_poll_s)
        for path in watcher.poll(final=True):        # whatever arrived before the end
            live.add_image(path)
    finally:
        worker_stop.set()
        worker.join()
    log('finishing the final map of %d images' % live.status()['images_accepted'])
    return live.finish()


def main(argv=None):
    args = parser().parse_args(argv)
    stop = threading.Event()

    def on_signal(signum, frame):
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        report = run(args, stop=stop)
    except images.MapInputError as exc:
        sys.stderr.write('pegasus_live_map: bad input: %s\n' % exc)
        return 2
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    skipped = report['live_map']['images_skipped']
    sys.stdout.write('%d images accepted, %d skipped (%s)\n' % (
        report['live_map']['images_accepted'], sum(skipped.values()),
        ', '.join('%s %d' % kv for kv in sorted(skipped.items())) or 'none'))
    if report.get('error'):
        sys.stdout.write('no final map: %s\n' % report['error'])
        return 1
    sys.stdout.write('final map: %d of %d images registered in %.1f s after the last image; outputs in %s\n'
                     % (report['images_registered'], report['images_total'], report['final_map_time_s'], args.out))
    return 0
