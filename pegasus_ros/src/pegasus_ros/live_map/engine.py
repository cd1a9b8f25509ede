"""The live map engine (no ROS): images in as they arrive, three levels of the map out.

1. **Live mosaic** (:meth:`LiveMap.add_image`, quick): the image is checked (the builder's own reading of
   geotag and camera, :func:`pegasus_ros.mapping.images.read_image_record`), projected onto the ground plane
   from its geotag, heading and camera (:mod:`.mosaic`), aligned to its overlapping neighbours (:mod:`.align`)
   and blended into the tiled mosaic; ``mosaic.tif`` is replaced atomically at most every
   ``mosaic_period_s``.
2. **Refined map** (:meth:`LiveMap.refine_step`, one bounded piece of background work per call): the periodic
   re-adjustment of the whole mosaic and the incremental structure from motion (:mod:`.incremental`) with its
   orthophoto and surface model.
3. **Final map** (:meth:`LiveMap.finish`): the outputs of ``pegasus_map_builder.py`` from the state already
   built, with the skipped images and the coverage of the planned viewpoints in ``map_report.json``.

Frames: the ENU frame about the map origin (altitudes above mean sea level as heights, as the builder) holds
the cameras and the ground plane ``z = 0`` (the origin's altitude: the ground at the take-off point); the mosaic
is written on the UTM grid of the origin's zone, and viewpoints, regions and bounds are in ``pegasus_map``
(UTM minus the origin's UTM, :class:`pegasus_uav_ros.geodesy.PegasusMapFrame`).
"""
import collections
import math
import os
import resource
import shutil
import threading
import time

import cv2
import numpy as np

from pegasus_ros.mapping import images, orthophoto, outputs, sfm
from pegasus_uav_ros.atomic_file import atomic_write
from pegasus_uav_ros.geodesy import EnuFrame, GeoError, PegasusMapFrame

from . import align, mosaic
from .config import LiveMapConfig

#: Every reason an image is skipped for (the builder's :data:`images.REJECT_REASONS` and the live map's own).
SKIP_REASONS = images.REJECT_REASONS + ('duplicate', 'too_many_images', 'too_large', 'no_heading',
                                        'outside_region', 'not_above_ground', 'mosaic_full', 'finished')

Outcome = collections.namedtuple('Outcome', 'name accepted reason')
Outcome.__doc__ = """What :meth:`LiveMap.add_image` did: ``reason`` is '' when accepted, else the skip reason
and its explanation (``'no_geotag: uav0-3.jpeg has no GPS position ...'``)."""


class ImageState(object):
    """One accepted image: its record, GPS camera centre (ENU), GPS ground homography ``H0`` (pixel -> ENU
    ground), alignment features, correction parameters and times."""

    def __init__(self, index, record, centre, H0, received, saved):
        self.index = index
        self.record = record
        self.centre = centre
        self.H0 = H0
        self.ground_centre = mosaic.apply_homography(H0, [(record.intrinsics.cx, record.intrinsics.cy)])[0]
        corners = mosaic.apply_homography(H0, mosaic.image_corners(record.width, record.height))
        self.box = np.r_[corners.min(axis=0), corners.max(axis=0)]
        self.params = align.IDENTITY.copy()
        self.features = None
        self.pending_ties = []        # ties found before the image has its index
        self.aligned_to = 0
        self.received = received      # time.time() add_image started
        self.saved = saved            # the file's modification time
        self.drawn = None             # time it was blended into the mosaic
        self.shown = None             # time the first mosaic.tif holding it was in place
        self.refined = None           # time the first refined map holding it was in place

    @property
    def name(self):
        return self.record.name

    def homography(self):
        """Pixel -> ENU ground with the current correction."""
        return align.similarity_matrix(self.params, self.ground_centre) @ self.H0


def _overlap(a, b):
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return max(0.0, w) * max(0.0, h)


def _load_image(record):
    """BGR pixels of an accepted image (undistorted when its camera has distortion), or ``None``."""
    image = cv2.imread(record.path, cv2.IMREAD_COLOR)
    if image is None:
        return None
    return _undistorted(image, record.intrinsics)


def _undistorted(image, intrinsics):
    if not intrinsics.distortion:
        return image
    return cv2.undistort(image, mosaic.camera_matrix(intrinsics), np.asarray(intrinsics.distortion, float))


def _jpeg_complete(data):
    """A whole JPEG ends with the EOI marker (allowing trailing padding)."""
    return data.rstrip(b'\x00\r\n ').endswith(b'\xff\xd9')


class LiveMap(object):
    """The live map of one flight; see the module docstring. Thread-safe: :meth:`add_image` and
    :meth:`refine_step` may run in two threads at once."""

    def __init__(self, out_dir, camera_file, config=None, origin=None, viewpoints=None, region=None):
        self.out_dir = out_dir
        self.config = config or LiveMapConfig()
        os.makedirs(out_dir, exist_ok=True)
        self.camera_files = images.parse_camera_files([camera_file] if camera_file else [])
        self.origin = None
        self.frame = self.map_frame = self.canvas = None
        self.viewpoints = [tuple(float(v) for v in p[:2]) for p in (viewpoints or [])]
        self.region = None if not region else np.asarray(region, np.float32).reshape(-1, 2)
        self._lock = threading.RLock()
        self._write_lock = threading.Lock()
        self.images = []
        self.names = set()
        self.ties = []                # (i, j, g_i, g_j): GPS-projected ground points of the same features
        self.received = 0
        self.skipped = collections.Counter()
        self.skipped_images = []      # {'name', 'reason', 'message'}
        self.mosaic_dirty = False
        self.mosaic_updated = None
        self.mosaic_writes = 0
        self.adjusted = None
        self.adjust_ties = 0
        self.refined_updated = None
        self.registered = set()
        self.finished = None
        self.final_report = None
        self.incremental = None
        self._weights = {}
        if origin is not None:
            self._set_origin(tuple(float(v) for v in origin))

    # --- set-up -------------------------------------------------------------------------------------------

    def _set_origin(self, origin):
        self.origin = origin
        self.frame = EnuFrame(*origin)
        self.map_frame = PegasusMapFrame(*origin)
        d = self.config.max_distance_m + self.config.region_margin_m
        utm_from_enu, _ = self.frame.enu_to_utm_affine(-d, -d, d, d)
        gsd = self.config.mosaic_gsd_m
        e0 = math.floor(self.map_frame.origin_easting / gsd) * gsd
        n0 = math.ceil(self.map_frame.origin_northing / gsd) * gsd
        self.canvas = mosaic.TiledCanvas(utm_from_enu, e0, n0, gsd, self.config.tile_px,
                                         self.config.max_mosaic_tiles, self.config.max_mosaic_pixels)
        if self.config.refine:
            from .incremental import IncrementalSfm
            self.incremental = IncrementalSfm(self)

    def _weights_of(self, intrinsics):
        key = (intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy, intrinsics.width, intrinsics.height)
        if key not in self._weights:
            self._weights[key] = mosaic.blend_weights(intrinsics)
        return self._weights[key]

    @property
    def mosaic_path(self):
        return os.path.join(self.out_dir, 'mosaic.tif')

    # --- 1. live mosaic -----------------------------------------------------------------------------------

    def _skip(self, name, reason, message):
        with self._lock:
            self.skipped[reason] += 1
            self.skipped_images.append({'name': name, 'reason': reason, 'message': message})
        return Outcome(name, False, '%s: %s' % (reason, message))

    def add_image(self, path):
        """Validate one image and put it into the live mosaic; returns an :class:`Outcome` (never raises for
        bad images)."""
        received = time.time()
        name = os.path.basename(path)
        config = self.config
        with self._lock:
            self.received += 1
            if self.finished is not None:
                return self._skip(name, 'finished', 'the map is already finished')
            if name in self.names:
                return self._skip(name, 'duplicate', 'an image named %s is already in the map' % name)
            if len(self.images) >= config.max_images:
                return self._skip(name, 'too_many_images', 'the live map takes at most max_images %d images'
                                  % config.max_images)
        try:
            with open(path, 'rb') as stream:
                data = stream.read()
            saved = os.path.getmtime(path)
        except OSError as exc:
            return self._skip(name, 'unreadable', 'cannot read %s: %s' % (path, exc))
        try:
            record = images.read_image_record(path, self.camera_files, config.rectified, data)
        except images.ImageRejected as exc:
            return self._skip(name, exc.reason, str(exc))
        if record.width * record.height > config.max_image_pixels:
            return self._skip(name, 'too_large', '%d x %d pixels, more than max_image_pixels %d'
                              % (record.width, record.height, config.max_image_pixels))
        pixels = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR) if _jpeg_complete(data) else None
        if pixels is None or pixels.shape[:2] != (record.height, record.width):
            return self._skip(name, 'corrupt_jpeg', '%s: the JPEG data is truncated or cannot be decoded' % path)
        if record.heading is None:
            return self._skip(name, 'no_heading', '%s has no heading (GPSImgDirection) in its EXIF' % path)
        with self._lock:
            if self.frame is None:
                self._set_origin((record.latitude, record.longitude, record.altitude - config.assumed_height_m))
        try:
            centre = self.frame.enu_from_geodetic(record.latitude, record.longitude, record.altitude)
            outside = self._outside_region(record)
        except GeoError as exc:
            return self._skip(name, 'outside_region', '%s: %s' % (name, exc))
        if outside:
            return self._skip(name, 'outside_region', outside)
        H0 = mosaic.ground_homography(record.intrinsics, centre, mosaic.nadir_rotation(record.heading))
        if H0 is None:
            return self._skip(name, 'not_above_ground', '%s: the camera (%.1f m) is not above the ground plane'
                              % (name, centre[2]))
        pixels = _undistorted(pixels, record.intrinsics)
        state = ImageState(0, record, centre, H0, received, saved)
        if config.align:
            state.features = align.extract_features(pixels, config.align_width_px, config.align_features)
            self._align_new(state)
        with self._lock:
            if name in self.names:
                return self._skip(name, 'duplicate', 'an image named %s is already in the map' % name)
            try:
                self.canvas.draw(pixels, self._weights_of(record.intrinsics), state.homography())
            except mosaic.MosaicFull as exc:
                return self._skip(name, 'mosaic_full', '%s: %s' % (name, exc))
            state.index = len(self.images)
            state.drawn = time.time()
            self.images.append(state)
            self.names.add(name)
            self.ties.extend((state.index,) + tie[1:] for tie in state.pending_ties)
            state.pending_ties = []
            self.mosaic_dirty = True
            if self.incremental is not None:
                self.incremental.enqueue(record)
        self.write_mosaic(force=False)
        return Outcome(name, True, '')

    def _outside_region(self, record):
        """'' or why the image lies far outside the region (or too far from the origin without one)."""
        x, y = self.map_frame.to_map(record.latitude, record.longitude)
        if self.region is not None and len(self.region) >= 3:
            distance = -cv2.pointPolygonTest(self.region, (float(x), float(y)), True)
            if distance > self.config.region_margin_m:
                return '%s lies %.0f m outside the region (region_margin_m %.0f)' % (
                    record.name, distance, self.config.region_margin_m)
        elif math.hypot(x, y) > self.config.max_distance_m:
            return '%s lies %.0f m from the map origin (max_distance_m %.0f)' % (
                record.name, math.hypot(x, y), self.config.max_distance_m)
        return ''

    def _neighbours(self, state, snapshot):
        """The accepted images overlapping ``state``'s GPS footprint, nearest first."""
        area = max(1e-6, (state.box[2] - state.box[0]) * (state.box[3] - state.box[1]))
        near = [s for s in snapshot if _overlap(s.box, state.box) > 0.15 * area]
        near.sort(key=lambda s: float(np.linalg.norm(s.ground_centre - state.ground_centre)))
        return near[:self.config.align_neighbours]

    def _align_new(self, state):
        """Match the new image to its neighbours and solve its correction with theirs fixed."""
        config = self.config
        state.pending_ties = []
        with self._lock:
            snapshot = list(self.images)
            params = {s.index: s.params.copy() for s in snapshot}
        scale = min(1.0, float(config.align_width_px) / state.record.width)
        targets = []
        for other in self._neighbours(state, snapshot):
            if other.features is None:
                continue
            matched = align.match_pair(state.features, other.features, config.align_ransac_px, scale,
                                       config.align_min_inliers)
            if matched is None:
                continue
            g_own = mosaic.apply_homography(state.H0, matched[0])
            g_other = mosaic.apply_homography(other.H0, matched[1])
            state.pending_ties.append((None, other.index, g_own, g_other))
            corrected = mosaic.apply_homography(align.similarity_matrix(params[other.index], other.ground_centre),
                                                g_other)
            targets.append((g_own, corrected))
        state.aligned_to = len(targets)
        if targets:
            solution = align.solve_one(state.ground_centre, targets, config.gps_sigma_m, config.shape_sigma,
                                       config.tie_sigma_m, config.tie_outlier_m)
            if self._plausible(solution):
                state.params = solution

    def _plausible(self, params):
        """A correction within what GPS, heading and height errors can explain (else the matches were wrong)."""
        a, b, tx, ty = params
        return (math.hypot(tx, ty) < 5.0 * self.config.gps_sigma_m and abs(math.hypot(a, b) - 1.0) < 0.25
                and abs(math.degrees(math.atan2(b, a))) < 20.0)

    def write_mosaic(self, force=True):
        """Replace mosaic.tif if it changed (and, unless ``force``, ``mosaic_period_s`` has passed since the
        last write); returns True if written."""
        with self._write_lock:
            with self._lock:
                now = time.time()
                if not self.mosaic_dirty or self.canvas is None:
                    return False
                if not force and self.mosaic_updated is not None \
                        and now - self.mosaic_updated < self.config.mosaic_period_s:
                    return False
                composed = self.canvas.compose()
                included = [s for s in self.images if s.drawn is not None and s.shown is None]
                self.mosaic_dirty = False
            if composed is None:
                return False
            grid, bgr, covered = composed
            orthophoto.write_geotiff(self.mosaic_path, grid, self.frame.epsg, bgr=bgr, coverage=covered)
            shown = time.time()
            with self._lock:
                for s in included:
                    s.shown = shown
                self.mosaic_updated = shown
                self.mosaic_writes += 1
                self._mosaic_grid = grid
            return True

    def mosaic_snapshot(self):
        """The current mosaic for display: {'bgr', 'alpha', 'bounds_map' (x_min, y_min, x_max, y_max in
        pegasus_map), 'gsd_m', 'epsg'}, or ``None`` before the first image."""
        with self._lock:
            if self.canvas is None:
                return None
            composed = self.canvas.compose()
        if composed is None:
            return None
        grid, bgr, covered = composed
        return {'bgr': bgr, 'alpha': covered.astype(np.uint8) * 255, 'bounds_map': self._bounds_map(grid),
                'gsd_m': grid.gsd, 'epsg': self.frame.epsg}

    def _bounds_map(self, grid):
        x0, y0, x1, y1 = grid.bounds
        e, n = self.map_frame.origin_easting, self.map_frame.origin_northing
        return [x0 - e, y0 - n, x1 - e, y1 - n]

    def image_homography(self, name):
        """The current pixel -> ENU ground homography of an accepted image (for evaluation), or ``None``."""
        with self._lock:
            for s in self.images:
                if s.name == name:
                    return s.homography()
        return None

    # --- 2. refinement ------------------------------------------------------------------------------------

    def refine_step(self):
        """One bounded piece of background work: write a pending mosaic, re-adjust the whole mosaic, or a
        step of the incremental structure from motion. True if it did work."""
        did = self.write_mosaic(force=False)
        if self._adjust_due():
            self.adjust_mosaic()
            return True
        if self.incremental is not None and self.finished is None and self.incremental.step():
            return True
        return did

    def _adjust_due(self, now=False):
        """New tie points since the last adjustment, and ``adjust_period_s`` passed (or ``now``)."""
        with self._lock:
            if not self.config.align or len(self.ties) == self.adjust_ties or len(self.images) < 3:
                return False
            return now or self.adjusted is None or time.time() - self.adjusted >= self.config.adjust_period_s

    def adjust_mosaic(self):
        """Solve every image's correction at once from all tie points and redraw the mosaic."""
        config = self.config
        with self._lock:
            snapshot = list(self.images)
            ties = list(self.ties)
            canvas = self.canvas.copy_empty()
        centres = np.array([s.ground_centre for s in snapshot])
        solved = align.solve_all(centres, ties, config.gps_sigma_m, config.shape_sigma, config.tie_sigma_m,
                                 config.tie_outlier_m, initial=np.array([s.params for s in snapshot]))
        params = [p if self._plausible(p) else s.params for p, s in zip(solved, snapshot)]
        for s, p in zip(snapshot, params):
            pixels = _load_image(s.record)
            if pixels is None:
                continue
            H = align.similarity_matrix(p, s.ground_centre) @ s.H0
            try:
                canvas.draw(pixels, self._weights_of(s.record.intrinsics), H)
            except mosaic.MosaicFull:
                pass
        with self._lock:
            for s, p in zip(snapshot, params):
                s.params = np.asarray(p, float)
            for s in self.images[len(snapshot):]:      # arrived while redrawing
                pixels = _load_image(s.record)
                if pixels is not None:
                    try:
                        canvas.draw(pixels, self._weights_of(s.record.intrinsics), s.homography())
                    except mosaic.MosaicFull:
                        pass
            self.canvas = canvas
            self.adjusted = time.time()
            self.adjust_ties = len(ties)
            self.mosaic_dirty = True
        self.write_mosaic(force=True)

    def refined(self, registered, when):
        """Called by the incremental structure from motion when the refined map on disk was refreshed."""
        with self._lock:
            self.registered = set(registered)
            self.refined_updated = when
            for s in self.images:
                if s.refined is None and s.name in self.registered:
                    s.refined = when

    # --- feedback -----------------------------------------------------------------------------------------

    def status(self):
        """JSON-able summary of the live map."""
        with self._lock:
            def present(name):
                path = os.path.join(self.out_dir, name)
                return path if os.path.exists(path) else None
            latencies = [s.shown - s.saved for s in self.images if s.shown is not None]
            result = {
                'images_received': self.received,
                'images_accepted': len(self.images),
                'images_skipped': dict(self.skipped),
                'images_registered': len(self.registered),
                'images_aligned': sum(1 for s in self.images if s.aligned_to),
                'last_mosaic_update': self.mosaic_updated,
                'last_refined_update': self.refined_updated,
                'mosaic_updates': self.mosaic_writes,
                'mosaic_path': present('mosaic.tif'),
                'orthophoto_path': present('orthophoto.tif'),
                'dsm_path': present('dsm.tif'),
                'mosaic_latency_median_s': float(np.median(latencies)) if latencies else None,
                'mosaic_memory_mib': (self.canvas.nbytes if self.canvas else 0) / 2.0 ** 20,
                'origin': list(self.origin) if self.origin else None,
                'finished': self.finished is not None,
            }
            grid = getattr(self, '_mosaic_grid', None)
            if grid is not None:
                result['mosaic_bounds_map'] = self._bounds_map(grid)
            if self.incremental is not None:
                result['refined'] = self.incremental.status()
            return result

    def timeline(self):
        """Per accepted image: name, saved (file time), received, drawn, shown (mosaic.tif), refined."""
        with self._lock:
            return [{'name': s.name, 'saved': s.saved, 'received': s.received, 'drawn': s.drawn, 'shown': s.shown,
                     'refined': s.refined} for s in self.images]

    def coverage(self):
        """Per planned viewpoint (pegasus_map x, y): 'registered' (its image registered by structure from
        motion), 'imaged' (ground covered by the mosaic) or 'uncovered'."""
        with self._lock:
            result = []
            positions = {}
            if self.map_frame is not None:
                for s in self.images:
                    positions[s.name] = self.map_frame.to_map(s.record.latitude, s.record.longitude)
            for k, (x, y) in enumerate(self.viewpoints):
                status = 'uncovered'
                if self.canvas is not None:
                    near = [n for n, p in positions.items()
                            if math.hypot(p[0] - x, p[1] - y) <= self.config.viewpoint_match_m]
                    if any(n in self.registered for n in near):
                        status = 'registered'
                    elif self.canvas.covered_at(x + self.map_frame.origin_easting, y + self.map_frame.origin_northing):
                        status = 'imaged'
                result.append({'index': k, 'x': x, 'y': y, 'status': status})
            return result

    # --- 3. final map -------------------------------------------------------------------------------------

    def finish(self):
        """The final map into out_dir (the builder's outputs) from the state already built; returns the report
        (also ``map_report.json``), with 'error' when no map could be built."""
        with self._lock:
            if self.final_report is not None:
                return self.final_report
            if self.finished is None:
                self.finished = time.time()
            accepted = [s.record for s in self.images]
        if self._adjust_due(now=True):
            self.adjust_mosaic()
        self.write_mosaic(force=True)
        started = time.time()
        report = None
        error = None
        if len(accepted) < 3:
            error = 'only %d images accepted; a map needs at least 3' % len(accepted)
        else:
            try:
                if self.incremental is not None:
                    report = self.incremental.finish(accepted)
                else:
                    report = self._offline_build(accepted)
            except (sfm.SfmError, images.MapInputError, ValueError, RuntimeError) as exc:
                error = str(exc)
        if report is None:
            report = {'engine': 'live', 'images_total': len(accepted), 'images_registered': 0, 'error': error}
        else:
            with self._lock:
                unregistered = set(report.get('images_unregistered', ()))
                self.registered = set(r.name for r in accepted) - unregistered
        report['final_map_time_s'] = time.time() - started
        report['skipped'] = list(self.skipped_images)
        report['coverage'] = self.coverage()
        report['live_map'] = self.status()
        report['timeline'] = self.timeline()
        report['peak_rss_mib'] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        atomic_write(os.path.join(self.out_dir, 'map_report.json'), outputs.report_json(report))
        self.final_report = report
        return report

    def sfm_options(self, threads=None, gsd=None):
        """The builder's options for this live map (its origin, features, neighbours; ``gsd``: orthophoto m/px,
        None for the images' own)."""
        config = self.config
        return sfm.SfmOptions(max_features=config.max_features, neighbours=config.sfm_neighbours,
                              max_pair_distance=config.neighbour_radius_m, rectified=config.rectified,
                              origin=self.origin, threads=threads, gsd=gsd)

    def _offline_build(self, accepted):
        """The builder on the accepted images (a folder of links to them)."""
        folder = os.path.join(self.out_dir, '.live-accepted')
        shutil.rmtree(folder, ignore_errors=True)
        os.makedirs(folder)
        try:
            for record in accepted:
                os.symlink(os.path.abspath(record.path), os.path.join(folder, record.name))
            return sfm.build_map_sfm(folder, self.out_dir, self.camera_files, self.sfm_options())
        finally:
            shutil.rmtree(folder, ignore_errors=True)
