"""The ``sfm`` engine: structure from motion with pycolmap (COLMAP) on the CPU, georeferenced by GPS.

Stages (each timed in the report, each shown by the progress reporter):
1. features: SIFT per image; the cameras are written to the database first with the focal length of the
   calibration or the EXIF (COLMAP's default guess, 1.2 x the image size, fails on nadir surveys);
2. matching: only pairs of images near each other by GPS (:mod:`.pairs`), with geometric verification;
3. mapping: COLMAP's incremental mapper (default) or the global mapper (GLOMAP), intrinsics fixed;
4. alignment: the largest model taken onto the GPS positions (ENU about the map origin) by the levelled
   robust similarity of :mod:`.alignment`; with ``intrinsics='auto'`` the focal length stays as given when it
   comes from a calibration file, and one from the EXIF (FocalLengthIn35mmFilm is rounded to a millimetre) is
   refined by a final bundle adjustment only on a site with relief (heights spread over more than
   ``relief_ratio`` of the flight height: on flat sites focal length and height cannot be told apart), after
   which the model is aligned again;
5. outputs: the point cloud (PLY, UTM + altitude), camera positions (CSV, GeoJSON), the surface model and the
   orthophoto (GeoTIFF, UTM), the aligned COLMAP model (``sparse/``) and ``map_report.json``.

Nothing is written into the image folder; COLMAP's database lives in a temporary folder inside the output
folder (kept as ``work/`` with ``keep_work``).
"""
import collections
import math
import os
import resource
import shutil
import tempfile
import time

import cv2
import numpy as np

from pegasus_uav_ros.atomic_file import atomic_path, atomic_write
from pegasus_uav_ros.geodesy import EnuFrame

from . import alignment, images, orthophoto, outputs, pairs
from .progress import Progress

ENGINE_NAME = 'sfm'


class SfmError(RuntimeError):
    """Structure from motion could not build a map (too few matches, nothing registered)."""


SfmOptions = collections.namedtuple('SfmOptions', [
    'mapper',             # 'incremental' or 'global'
    'max_features',       # SIFT features per image
    'first_octave',       # SIFT first octave: 0 (COLMAP's -1 upsamples first: 2-3 x the features, 5 x slower)
    'neighbours',         # images matched with each image (GPS nearest)
    'max_pair_distance',  # m; None: no limit (the nearest ``neighbours`` only)
    'gps_threshold',      # m, horizontal residual of an inlier GPS position in the alignment
    'level',              # 'ground' (plane of the sparse points) or 'cameras' (mean viewing direction)
    'intrinsics',         # 'auto' (refine an EXIF focal length on sites with relief), 'fixed' or 'refine'
    'relief_ratio',       # auto: refine the focal length when the relief exceeds this fraction of the height
    'gsd',                # orthophoto m/px; None: the images' median ground sampling distance
    'max_ortho_pixels',   # the orthophoto's pixel size grows if it would exceed this
    'surface_cell',       # m, cell of the surface model
    'rectified',          # images are rectified (calibration P, no distortion) or raw (K and D)
    'origin',             # (lat, lon, alt) of the ENU frame; None: mean of the GPS positions
    'threads',            # None: all cores
    'seed',
    'keep_work',
    'verbose',
])
SfmOptions.__new__.__defaults__ = ('incremental', 4096, 0, 15, None, 4.0, 'ground', 'auto', 0.25, None,
                                   60e6, 2.0, True, None, None, 0, False, False)


def _pycolmap():
    try:
        import pycolmap
    except ImportError as exc:
        raise SfmError('the sfm engine needs pycolmap (pip install -r requirements.txt): %s' % exc)
    return pycolmap


def check_output_folder(images_dir, out_dir):
    """The output folder must not be the image folder or inside it (the input is never modified)."""
    src = os.path.realpath(images_dir)
    dst = os.path.realpath(out_dir)
    if dst == src or dst.startswith(src + os.sep):
        raise images.MapInputError('the output folder %s is (inside) the image folder: choose another one, the '
                                   'input folder is never modified' % out_dir)


def colmap_camera(pycolmap, intrinsics):
    """A pycolmap Camera of :class:`images.Intrinsics` (COLMAP puts pixel centres at +0.5)."""
    cx, cy = intrinsics.cx + 0.5, intrinsics.cy + 0.5
    d = list(intrinsics.distortion)
    if not d or not np.any(np.asarray(d) != 0):
        model, params = 'PINHOLE', [intrinsics.fx, intrinsics.fy, cx, cy]
    elif len(d) <= 4:
        model, params = 'OPENCV', [intrinsics.fx, intrinsics.fy, cx, cy] + (d + [0.0] * 4)[:4]
    elif len(d) <= 8:
        model, params = 'FULL_OPENCV', [intrinsics.fx, intrinsics.fy, cx, cy] + (d + [0.0] * 8)[:8]
    else:
        raise images.MapInputError('distortion with %d coefficients is not supported' % len(d))
    camera = pycolmap.Camera(model=model, width=intrinsics.width, height=intrinsics.height, params=params)
    camera.has_prior_focal_length = True
    return camera


def posed_camera(image, camera):
    """:class:`orthophoto.PosedCamera` of a registered pycolmap image (OpenCV pixel convention)."""
    pose = image.cam_from_world() if callable(image.cam_from_world) else image.cam_from_world
    matrix = pose.matrix()
    params = list(camera.params)
    model = camera.model_name if hasattr(camera, 'model_name') else str(camera.model)
    fx, fy, cx, cy = params[0], params[1], params[2] - 0.5, params[3] - 0.5
    distortion = params[4:] if model in ('OPENCV', 'FULL_OPENCV') else ()
    return orthophoto.PosedCamera(image.name, matrix[:, :3], matrix[:, 3], fx, fy, cx, cy, camera.width,
                                  camera.height, distortion)


def _centre(image):
    return np.asarray(image.projection_center(), float)


def _viewing_direction(image):
    return np.asarray(image.viewing_direction(), float)


def write_cameras(pycolmap, database, intrinsics_list):
    """{intrinsics: camera id} of cameras written to the COLMAP database (the focal length given, never
    guessed)."""
    db = pycolmap.Database.open(database)
    try:
        return {key: db.write_camera(colmap_camera(pycolmap, key)) for key in intrinsics_list}
    finally:
        db.close()


def extract_features(pycolmap, database, images_dir, names, camera_id, options, threads):
    """SIFT features of the images ``names`` (relative to ``images_dir``) of one camera into the database."""
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.num_threads = int(threads)
    extraction.sift.max_num_features = int(options.max_features)
    extraction.sift.first_octave = int(options.first_octave)
    reader = pycolmap.ImageReaderOptions()
    reader.existing_camera_id = camera_id
    pycolmap.extract_features(database, images_dir, image_names=list(names), camera_mode=pycolmap.CameraMode.SINGLE,
                              reader_options=reader, extraction_options=extraction, device=pycolmap.Device.cpu)


def match_pairs(pycolmap, database, work, name_pairs, threads):
    """Match and geometrically verify the image pairs [(name, name), ...] (a pair list file in ``work``)."""
    if not name_pairs:
        return
    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = int(threads)
    pair_file = os.path.join(work, 'pairs.txt')
    with open(pair_file, 'w') as stream:
        stream.write(''.join('%s %s\n' % pair for pair in name_pairs))
    pairing = pycolmap.ImportedPairingOptions()
    pairing.match_list_path = pair_file
    pycolmap.match_image_pairs(database, matching_options=matching, pairing_options=pairing,
                               device=pycolmap.Device.cpu)


def incremental_options(pycolmap, options, threads):
    """COLMAP's incremental mapper options of the builder: intrinsics fixed, models from 3 images."""
    pipeline = pycolmap.IncrementalPipelineOptions()
    pipeline.num_threads = int(threads)
    pipeline.random_seed = int(options.seed or 0)
    pipeline.ba_refine_focal_length = False
    pipeline.ba_refine_principal_point = False
    pipeline.ba_refine_extra_params = False
    pipeline.mapper.abs_pose_refine_focal_length = False
    pipeline.mapper.abs_pose_refine_extra_params = False
    pipeline.min_model_size = 3
    return pipeline


class SfmEngine(object):
    """Builds the map of one image folder: ``run()`` returns the report (also written to the folder)."""

    def __init__(self, images_dir, out_dir, camera_files=None, options=None, progress=None, log=None):
        self.images_dir = images_dir
        self.out_dir = out_dir
        self.camera_files = camera_files or {}
        self.options = options or SfmOptions()
        self.progress = progress or Progress()
        self.log = log or (lambda text: None)
        if self.options.mapper not in ('incremental', 'global'):
            raise images.MapInputError('mapper must be incremental or global, not %r' % (self.options.mapper,))
        if self.options.level not in ('ground', 'cameras'):
            raise images.MapInputError('level must be ground or cameras, not %r' % (self.options.level,))
        if self.options.intrinsics not in ('auto', 'fixed', 'refine'):
            raise images.MapInputError('intrinsics must be auto, fixed or refine, not %r'
                                       % (self.options.intrinsics,))

    # --- stages ------------------------------------------------------------------------------------------

    def run(self):
        started = time.monotonic()
        pycolmap = _pycolmap()
        if not self.options.verbose:
            pycolmap.logging.minloglevel = 2
        check_output_folder(self.images_dir, self.out_dir)
        self.progress.stage('reading images')
        records = images.scan_images(self.images_dir, self.camera_files, self.options.rectified)
        os.makedirs(self.out_dir, exist_ok=True)
        origin = self.options.origin or (float(np.mean([r.latitude for r in records])),
                                         float(np.mean([r.longitude for r in records])),
                                         float(np.mean([r.altitude for r in records])))
        frame = EnuFrame(*origin)   # altitudes above mean sea level as the heights: see EnuFrame
        gps = frame.enu_from_geodetic([r.latitude for r in records], [r.longitude for r in records],
                                      [r.altitude for r in records])
        work = tempfile.mkdtemp(prefix='.sfm-work-', dir=self.out_dir)
        try:
            report = self._run(pycolmap, records, frame, gps, work)
        finally:
            if self.options.keep_work:
                kept = os.path.join(self.out_dir, 'work')
                shutil.rmtree(kept, ignore_errors=True)
                os.replace(work, kept)
            else:
                shutil.rmtree(work, ignore_errors=True)
        self.progress.finish()
        report['time_s'] = dict(self.progress.times, total=time.monotonic() - started)
        report['peak_rss_mib'] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        atomic_write(os.path.join(self.out_dir, 'map_report.json'), outputs.report_json(report))
        return report

    def _threads(self):
        return int(self.options.threads or os.cpu_count() or 1)

    def _run(self, pycolmap, records, frame, gps, work):
        options = self.options
        database = os.path.join(work, 'database.db')
        names = [r.name for r in records]
        if options.seed is not None:
            pycolmap.set_random_seed(int(options.seed))

        # 1. features, with the cameras written first
        self.progress.stage('features', len(records))
        groups = collections.OrderedDict()
        for record in records:
            groups.setdefault(record.intrinsics, []).append(record.name)
        camera_ids = write_cameras(pycolmap, database, list(groups))
        for key, group in groups.items():
            chunk = max(1, len(records) // 20)
            for start in range(0, len(group), chunk):
                part = group[start:start + chunk]
                extract_features(pycolmap, database, self.images_dir, part, camera_ids[key], options,
                                 self._threads())
                self.progress.advance(len(part))

        # 2. matching GPS-near pairs
        chosen = pairs.gps_near_pairs(gps, options.neighbours, options.max_pair_distance)
        self.progress.stage('matching', len(chosen))
        self.log('matching %d image pairs near each other by GPS (of %d possible)'
                 % (len(chosen), len(records) * (len(records) - 1) // 2))
        pair_block = max(1, len(chosen) // 20)
        for start in range(0, len(chosen), pair_block):
            block = chosen[start:start + pair_block]
            match_pairs(pycolmap, database, work, [(names[i], names[j]) for i, j in block], self._threads())
            self.progress.advance(len(block))

        # 3. mapping, intrinsics fixed
        self.progress.stage('mapping', len(records))
        sparse = os.path.join(work, 'sparse')
        os.makedirs(sparse, exist_ok=True)
        if options.mapper == 'global':
            pipeline = pycolmap.GlobalPipelineOptions()
            pipeline.num_threads = self._threads()
            pipeline.random_seed = int(options.seed or 0)
            pipeline.mapper.bundle_adjustment.refine_focal_length = False
            pipeline.mapper.bundle_adjustment.refine_principal_point = False
            pipeline.mapper.bundle_adjustment.refine_extra_params = False
            models = pycolmap.global_mapping(database, self.images_dir, sparse, options=pipeline)
        else:
            pipeline = incremental_options(pycolmap, options, self._threads())
            models = pycolmap.incremental_mapping(database, self.images_dir, sparse, options=pipeline,
                                                  next_image_callback=lambda: self.progress.advance())
        return self.map_from_models(pycolmap, models, records, frame, gps, len(chosen))

    def map_from_models(self, pycolmap, models, records, frame, gps, pair_count):
        """Stages 4 and 5 on the largest of ``models`` (pycolmap Reconstructions of ``records``): alignment to
        the GPS positions ``gps`` (ENU of ``frame``) and the outputs; returns the report (without times)."""
        options = self.options
        index_of = {r.name: i for i, r in enumerate(records)}
        if not models:
            raise SfmError('structure from motion registered no images: too few matches between the %d images '
                           '(overlap, texture, focal length?)' % len(records))
        model = max(models.values(), key=lambda m: m.num_reg_images())
        if model.num_reg_images() < 3:
            raise SfmError('only %d images registered; a map needs at least 3' % model.num_reg_images())

        # 4. alignment to GPS
        self.progress.stage('alignment')
        reg_images = [model.images[i] for i in model.reg_image_ids()]
        reg_index = np.array([index_of[im.name] for im in reg_images])
        centres = np.array([_centre(im) for im in reg_images])
        fit, levelling = self._align(model, reg_images, centres, gps[reg_index])
        self._transform(pycolmap, model, fit.transform)
        refined = False
        relief = self._relief(model, reg_images)
        from_exif = any(r.intrinsics.source.startswith('EXIF') for r in records)
        if options.intrinsics == 'refine' or (options.intrinsics == 'auto' and from_exif
                                              and relief['relief_ratio'] > options.relief_ratio):
            self.log('refining the focal length (relief %.2f of the flight height)' % relief['relief_ratio'])
            ba = pycolmap.BundleAdjustmentOptions()
            if hasattr(ba, 'print_summary'):
                ba.print_summary = False
            ba.refine_focal_length = True
            ba.refine_principal_point = False
            ba.refine_extra_params = False
            pycolmap.bundle_adjustment(model, ba)
            first = fit.transform
            centres = np.array([_centre(im) for im in reg_images])
            fit, levelling = self._align(model, reg_images, centres, gps[reg_index])
            self._transform(pycolmap, model, fit.transform)
            fit.transform = fit.transform.after(first)     # report model -> ENU as one transform
            refined = True
        reprojection = float(model.compute_mean_reprojection_error())

        # 5. outputs
        return self._write_outputs(pycolmap, model, records, frame, gps, reg_images, reg_index, fit, levelling,
                                   relief, refined, reprojection, pair_count, len(models))

    def _align(self, model, reg_images, centres, gps):
        options = self.options
        scale0 = alignment.rough_scale(centres, gps)
        xyz = np.array([p.xyz for p in model.points3D.values()]) if model.num_points3D() else np.zeros((0, 3))
        view_up = alignment.up_from_viewing_directions([_viewing_direction(im) for im in reg_images])
        levelling = {'method': options.level}
        ground_up = None
        if len(xyz) >= 20:
            ground_up, inliers = alignment.up_from_ground(xyz, centres, 0.3 / scale0, seed=options.seed or 0)
            levelling['ground_inlier_fraction'] = float(inliers.mean())
            levelling['angle_ground_vs_cameras_deg'] = float(math.degrees(math.acos(
                np.clip(np.dot(ground_up, view_up), -1.0, 1.0))))
        up = ground_up if (options.level == 'ground' and ground_up is not None) else view_up
        if options.level == 'ground' and ground_up is None:
            levelling['method'] = 'cameras (too few points for the ground plane)'
        fit = alignment.levelled_similarity(centres, gps, up, options.gps_threshold, seed=options.seed or 0)
        return fit, levelling

    @staticmethod
    def _transform(pycolmap, model, similarity):
        sim = pycolmap.Sim3d(similarity.scale, pycolmap.Rotation3d(similarity.rotation), similarity.translation)
        model.transform(sim)

    @staticmethod
    def _relief(model, reg_images):
        z = np.array([p.xyz[2] for p in model.points3D.values()])
        cam_z = np.array([_centre(im)[2] for im in reg_images])
        ground = float(np.percentile(z, 10)) if len(z) else 0.0
        height = float(np.median(cam_z) - ground)
        relief = float(np.percentile(z, 95) - np.percentile(z, 5)) if len(z) else 0.0
        return {'ground_height_m': ground, 'flight_height_m': height, 'relief_m': relief,
                'relief_ratio': relief / height if height > 0 else 0.0}

    def _write_outputs(self, pycolmap, model, records, frame, gps, reg_images, reg_index, fit, levelling, relief,
                       refined, reprojection, pair_count, model_count):
        options = self.options
        out = self.out_dir
        self.progress.stage('point cloud and cameras')
        point_ids = list(model.points3D.keys())
        xyz = np.array([model.points3D[i].xyz for i in point_ids]).reshape(-1, 3)
        rgb = np.array([model.points3D[i].color for i in point_ids], np.uint8).reshape(-1, 3)
        utm_points = frame.utm_from_enu(xyz)
        crs_name = 'EPSG:%d' % frame.epsg
        atomic_write(os.path.join(out, 'point_cloud.ply'), outputs.ply_bytes(
            utm_points, rgb, ['crs %s (WGS 84 / UTM) easting northing, altitude above mean sea level' % crs_name,
                              'generated by pegasus_map_builder sfm engine']))
        # cameras
        registered = {records[k].name: im for k, im in zip(reg_index, reg_images)}
        residual_of = {records[k].name: fit.residuals[n] for n, k in enumerate(reg_index)}
        inlier_of = {records[k].name: bool(fit.inliers[n]) for n, k in enumerate(reg_index)}
        gps_utm = frame.utm_from_enu(gps)
        rows = []
        for k, record in enumerate(records):
            row = {'name': record.name, 'registered': record.name in registered,
                   'gps_latitude': record.latitude, 'gps_longitude': record.longitude,
                   'gps_altitude': record.altitude, 'gps_easting': gps_utm[k, 0], 'gps_northing': gps_utm[k, 1]}
            image = registered.get(record.name)
            if image is not None:
                centre = _centre(image)
                lat, lon, alt = frame.geodetic_from_enu(centre)
                e, n, _ = frame.utm_from_enu(centre)[0]
                direction = _viewing_direction(image)
                # heading of the image's top edge (the drone's forward): minus the camera's y axis
                pose = image.cam_from_world() if callable(image.cam_from_world) else image.cam_from_world
                up_image = -pose.rotation.matrix()[1]
                row.update({'easting': e, 'northing': n, 'altitude': float(alt), 'latitude': float(lat),
                            'longitude': float(lon),
                            'heading_deg': float(math.degrees(math.atan2(up_image[0], up_image[1])) % 360.0),
                            'residual_m': float(np.linalg.norm(residual_of[record.name])),
                            'gps_inlier': inlier_of[record.name], 'tilt_deg': float(math.degrees(math.acos(
                                np.clip(-direction[2], -1, 1))))})
            rows.append(row)
        atomic_write(os.path.join(out, 'cameras.csv'), outputs.cameras_csv(rows))
        atomic_write(os.path.join(out, 'cameras.geojson'), outputs.cameras_geojson(rows))
        model_dir = os.path.join(out, 'sparse')
        with atomic_path(model_dir) as tmp_model:
            os.mkdir(tmp_model)
            model.write(tmp_model)

        # surface and orthophoto
        cameras = [posed_camera(im, model.cameras[im.camera_id]) for im in reg_images]
        ground = relief['ground_height_m']
        boxes = [orthophoto.footprint(c, ground, ground) for c in cameras]
        boxes = np.array([b for b in boxes if b is not None])
        if len(boxes) == 0:
            raise SfmError('no registered camera sees the ground')
        x_min, y_min = boxes[:, 0].min(), boxes[:, 1].min()
        x_max, y_max = boxes[:, 2].max(), boxes[:, 3].max()
        utm_from_enu, affine_residual = frame.enu_to_utm_affine(x_min, y_min, x_max, y_max)
        corners = np.array([[x_min, y_min, 1], [x_max, y_min, 1], [x_min, y_max, 1], [x_max, y_max, 1]]) \
            @ utm_from_enu.T
        heights_above = np.array([c.centre[2] - ground for c in cameras])
        native_gsd = float(np.median(heights_above / np.array([c.K[0, 0] for c in cameras])))
        gsd = float(options.gsd or native_gsd)
        grid = orthophoto.Grid.covering(corners[:, 0].min(), corners[:, 1].min(), corners[:, 0].max(),
                                        corners[:, 1].max(), gsd, options.max_ortho_pixels)
        self.progress.stage('surface model')
        grid_points = np.column_stack([utm_points[:, :2], xyz[:, 2]])
        heights = orthophoto.surface_model(grid_points, grid, cell=options.surface_cell)
        enu_from_utm = np.linalg.inv(np.vstack([utm_from_enu, [0.0, 0.0, 1.0]]))[:2]
        self.progress.stage('orthophoto', len(cameras))
        path_of = {r.name: r.path for r in records}

        def load(name):
            image = cv2.imread(path_of[name], cv2.IMREAD_COLOR)
            if image is None:
                raise SfmError('cannot read %s' % path_of[name])
            return image

        bgr, covered = orthophoto.compose_orthophoto(grid, heights, cameras, load, enu_from_utm, self.progress)
        self.progress.stage('writing GeoTIFFs')
        orthophoto.write_geotiff(os.path.join(out, 'orthophoto.tif'), grid, frame.epsg, bgr=bgr, coverage=covered)
        altitude_offset = frame.height   # ENU up -> altitude above mean sea level (see EnuFrame)
        orthophoto.write_geotiff(os.path.join(out, 'dsm.tif'), grid, frame.epsg, heights=heights + altitude_offset,
                                 coverage=covered)
        unregistered = [r.name for r in records if r.name not in registered]
        summary = fit.summary()
        return {
            'engine': ENGINE_NAME,
            'pycolmap_version': getattr(pycolmap, '__version__', ''),
            'images_dir': os.path.abspath(self.images_dir),
            'images_total': len(records),
            'images_registered': len(reg_images),
            'images_unregistered': unregistered,
            'models': model_count,
            'image_pairs_matched': pair_count,
            'points': int(len(xyz)),
            'mean_reprojection_error_px': reprojection,
            'mapper': options.mapper,
            'intrinsics': {'mode': options.intrinsics, 'focal_refined': refined,
                           'cameras': [{'model': c.model_name if hasattr(c, 'model_name') else str(c.model),
                                        'params': [float(v) for v in c.params], 'width': c.width,
                                        'height': c.height} for c in model.cameras.values()]},
            'alignment': dict(summary, levelling=levelling, gps_threshold_m=options.gps_threshold),
            'site': relief,
            'origin': {'latitude': frame.latitude, 'longitude': frame.longitude, 'altitude': frame.height},
            'crs': crs_name,
            'ground_sampling_distance_m': grid.gsd,
            'native_ground_sampling_distance_m': native_gsd,
            'orthophoto': {'file': 'orthophoto.tif', 'width': grid.cols, 'height': grid.rows,
                           'bounds': list(grid.bounds), 'coverage': float(covered.mean()),
                           'enu_to_utm_affine_residual_m': affine_residual},
            'files': ['point_cloud.ply', 'cameras.csv', 'cameras.geojson', 'orthophoto.tif', 'dsm.tif', 'sparse/',
                      'map_report.json'],
        }


def build_map_sfm(images_dir, out_dir, camera_files=None, options=None, progress=None, log=None):
    """Run the sfm engine; returns the report dict (``map_report.json``)."""
    return SfmEngine(images_dir, out_dir, camera_files, options, progress, log).run()
