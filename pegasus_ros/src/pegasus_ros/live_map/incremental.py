"""The refined map: structure from motion grown while the images arrive (pycolmap), with the builder's stages.

Each :meth:`IncrementalSfm.step` is one bounded piece of work: a refresh (3.) when one is due, else
1. SIFT features of the next accepted images (up to :data:`BATCH`), extracted ONCE into a database kept for the
   flight (the builder's :func:`sfm.extract_features`, the camera of the calibration written first);
2. matching of the next images (up to :data:`BATCH`) with the earlier images near them by GPS (at most
   ``sfm_neighbours`` within ``neighbour_radius_m``; the builder's :func:`sfm.match_pairs`, with geometric
   verification);
3. every ``refine_period_s`` (or twice the last refresh's duration, so that refreshing takes at most half of the
   worker's time) when images were matched since: COLMAP's incremental mapper continued from the
   previous reconstruction (``input_path``: the model is extended, not rebuilt), then the builder's alignment to
   GPS and its outputs (orthophoto.tif, dsm.tif, point cloud, cameras) refreshed in the output folder; the
   orthophoto at ``refined_gsd_m`` during the flight, at the images' own resolution at the end.

:meth:`IncrementalSfm.finish` does what is left (features and matches of the last images, the mapper once more
from the last model) and returns the builder's report: nothing extracted or matched twice.
"""
import collections
import os
import shutil
import threading
import time

import numpy as np

from pegasus_ros.mapping import sfm
from pegasus_ros.mapping.progress import Progress

#: Images taken at once by a step's feature extraction or matching (COLMAP's set-up per call is a good part of
#: the cost; a step stays bounded).
BATCH = 4


class IncrementalSfm(object):
    """Incremental structure from motion for a :class:`pegasus_ros.live_map.engine.LiveMap`."""

    def __init__(self, live):
        self.live = live
        self.config = live.config
        self.work = os.path.join(live.out_dir, '.live-sfm')
        shutil.rmtree(self.work, ignore_errors=True)
        self.image_dir = os.path.join(self.work, 'images')
        os.makedirs(self.image_dir)
        self.database = os.path.join(self.work, 'database.db')
        self.model_dir = os.path.join(self.work, 'model')
        self._lock = threading.Lock()
        self._queue_lock = threading.Lock()
        self.queue = []               # accepted records waiting for features
        self.extracted = []           # records with features, in order
        self.positions = []           # their GPS positions (ENU)
        self.matched = 0              # extracted[:matched] are matched with their GPS neighbours
        self.mapped = 0               # images matched at the last mapping
        self.camera_ids = {}
        self.extractions = collections.Counter()
        self.pairs = []
        self.refresh_times = []
        self.last_attempt = None
        self.last_duration = 0.0
        self.error = None
        self.times = collections.Counter()
        self._pycolmap = None

    def pycolmap(self):
        if self._pycolmap is None:
            self._pycolmap = sfm._pycolmap()
            self._pycolmap.logging.minloglevel = 2
            self._pycolmap.set_random_seed(0)
        return self._pycolmap

    def enqueue(self, record):
        """An accepted image (called by the engine)."""
        with self._queue_lock:
            self.queue.append(record)

    # --- the pieces -----------------------------------------------------------------------------------------

    def step(self):
        """One bounded piece of work; True if it did any."""
        with self._lock:
            # a refresh at most every refine_period_s, and never more than half of the worker's time
            due = self.last_attempt is None or time.time() - self.last_attempt >= max(
                self.config.refine_period_s, 2.0 * self.last_duration)
            if due and self.matched >= 3 and self.matched > self.mapped:
                self._safe_map()
                return True
            if self._extract_next(batch=BATCH):
                return True
            if self.matched < len(self.extracted):
                self._match_next(BATCH)
                return True
            return False

    def _extract_next(self, batch):
        with self._queue_lock:
            records, self.queue = self.queue[:batch], self.queue[batch:]
        if not records:
            return False
        started = time.monotonic()
        pycolmap = self.pycolmap()
        by_camera = collections.OrderedDict()
        for record in records:
            link = os.path.join(self.image_dir, record.name)
            if not os.path.lexists(link):
                os.symlink(os.path.abspath(record.path), link)
            by_camera.setdefault(record.intrinsics, []).append(record)
        for key, group in by_camera.items():
            if key not in self.camera_ids:
                self.camera_ids.update(sfm.write_cameras(pycolmap, self.database, [key]))
            sfm.extract_features(pycolmap, self.database, self.image_dir, [r.name for r in group],
                                 self.camera_ids[key], self.live.sfm_options(), self.config.threads)
        frame = self.live.frame
        for record in records:
            self.extractions[record.name] += 1
            self.extracted.append(record)
            self.positions.append(frame.enu_from_geodetic(record.latitude, record.longitude, record.altitude))
        self.times['features'] += time.monotonic() - started
        return True

    def _match_next(self, batch):
        """Match the next ``batch`` images with the earlier images near them by GPS (one matcher call)."""
        started = time.monotonic()
        xy = np.array(self.positions)[:, :2]
        pairs = []
        end = min(len(self.extracted), self.matched + int(batch))
        for k in range(self.matched, end):
            distance = np.linalg.norm(xy[:k] - xy[k], axis=1)
            order = [int(j) for j in np.argsort(distance, kind='stable')[:self.config.sfm_neighbours]
                     if distance[j] <= self.config.neighbour_radius_m]
            pairs += [(self.extracted[j].name, self.extracted[k].name) for j in order]
        sfm.match_pairs(self.pycolmap(), self.database, self.work, pairs, self.config.threads)
        self.pairs.extend(pairs)
        self.matched = end
        self.times['matching'] += time.monotonic() - started

    def _map(self, final):
        """The mapper from the last model, then the builder's alignment and outputs; returns the report."""
        started = time.monotonic()
        self.last_attempt = time.time()
        pycolmap = self.pycolmap()
        records = self.extracted[:self.matched]
        gps = np.array(self.positions[:self.matched])
        threads = (os.cpu_count() or 1) if final else self.config.threads
        options = self.live.sfm_options(threads, gsd=None if final else self.config.refined_gsd_m)
        output = os.path.join(self.work, 'mapper')
        shutil.rmtree(output, ignore_errors=True)
        os.makedirs(output)
        input_path = self.model_dir if os.path.isdir(self.model_dir) else ''
        models = pycolmap.incremental_mapping(self.database, self.image_dir, output,
                                              options=sfm.incremental_options(pycolmap, options, threads),
                                              input_path=input_path)
        self.mapped = self.matched
        self.times['mapping'] += time.monotonic() - started
        if not models:
            raise sfm.SfmError('structure from motion registered none of the %d images yet' % len(records))
        model = max(models.values(), key=lambda m: m.num_reg_images())
        fresh = self.model_dir + '.new'
        shutil.rmtree(fresh, ignore_errors=True)
        os.makedirs(fresh)
        model.write(fresh)          # the model before alignment: the next mapping continues from it
        shutil.rmtree(self.model_dir, ignore_errors=True)
        os.replace(fresh, self.model_dir)
        started = time.monotonic()
        engine = sfm.SfmEngine(self.image_dir, self.live.out_dir, self.live.camera_files, options, Progress())
        report = engine.map_from_models(pycolmap, {0: model}, records, self.live.frame, gps, len(self.pairs))
        self.times['outputs'] += time.monotonic() - started
        unregistered = set(report['images_unregistered'])
        registered = set(r.name for r in records) - unregistered
        self.refresh_times.append(time.time())
        self.live.refined(registered, self.refresh_times[-1])
        return report

    def _safe_map(self):
        """A refresh during the flight: a failure (too few matches yet, a degenerate alignment) is kept as
        ``error`` and the next refresh tries again with more images."""
        started = time.monotonic()
        try:
            self._map(final=False)
            self.error = None
        except (sfm.SfmError, ValueError, RuntimeError) as exc:
            self.error = '%s: %s' % (type(exc).__name__, exc)
        self.last_duration = time.monotonic() - started

    def finish(self, accepted):
        """The final map from the state built: the remaining features and matches, the mapper once more from
        the last model, the builder's outputs. Returns the report."""
        started = time.monotonic()
        with self._lock:
            while self._extract_next(batch=4 * BATCH):
                pass
            while self.matched < len(self.extracted):
                self._match_next(4 * BATCH)
            report = self._map(final=True)
        report['images_dir'] = os.path.dirname(os.path.abspath(accepted[0].path)) if accepted else ''
        report['time_s'] = dict(self.times, total_after_flight=time.monotonic() - started)
        report['live_sfm'] = self.status()
        shutil.rmtree(self.work, ignore_errors=True)
        return report

    def status(self):
        return {'images_with_features': len(self.extractions),
                'feature_extractions': int(sum(self.extractions.values())),
                'images_matched': self.matched, 'image_pairs_matched': len(self.pairs),
                'images_mapped': self.mapped, 'refreshes': len(self.refresh_times),
                'refresh_times': list(self.refresh_times), 'error': self.error,
                'seconds': {k: float(v) for k, v in self.times.items()}}
