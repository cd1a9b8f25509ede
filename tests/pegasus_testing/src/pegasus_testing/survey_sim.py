"""A simulated multi-drone survey for tests and benchmarks of the map builder (no ROS).

Renders geotagged nadir images of the simulation's scene (``pegasus_uav_ros.sim``) along a lawnmower grid
flown by several drones (drone i at ``height + 2 i``, as the controller staggers them), writes them as
``<ns>-<i>.jpeg`` with the EXIF of the drone's image publisher (GPS from the true pose plus seeded noise,
through pyproj) and returns the ground truth (true camera positions and orientations in the world frame).
"""
import csv
import math
import os

import cv2
import numpy as np

from pegasus_uav_ros.camera import load_calibration
from pegasus_uav_ros.images.capture import heading_from_enu_yaw
from pegasus_uav_ros.images.exif import CameraTags, GeoTag, insert_exif
from pegasus_uav_ros.sim.frames import THESIS_ORIGIN, world_frame
from pegasus_uav_ros.sim.render import R_BODY_CAMERA, CameraPose, Renderer
from pegasus_uav_ros.sim.scene import scene_from_config

#: Start of the survey clock (UTC seconds): 2024-01-15 03:00:00.
START_TIME = 1705287600.0


def lawnmower_grid(width, length, columns, rows, centre=(0.0, 0.0)):
    """(x, y) viewpoints of a ``columns`` x ``rows`` grid over ``width`` (east) x ``length`` (north) metres,
    serpentine column by column."""
    xs = np.linspace(-0.5 * width, 0.5 * width, columns) + centre[0]
    ys = np.linspace(-0.5 * length, 0.5 * length, rows) + centre[1]
    points = []
    for k, x in enumerate(xs):
        for y in (ys if k % 2 == 0 else ys[::-1]):
            points.append((float(x), float(y)))
    return points


def split_among(points, drones):
    """Consecutive runs of ``points`` for each of ``drones`` drones (as equal as possible)."""
    bounds = np.linspace(0, len(points), drones + 1).round().astype(int)
    return [points[bounds[i]:bounds[i + 1]] for i in range(drones)]


def _tilted_pose(x, y, z, yaw, roll, pitch):
    """Camera pose of a drone at (x, y, z) with yaw, roll and pitch (radians, body FLU, ZYX)."""
    cy, sy, cr, sr, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(roll), math.sin(roll), math.cos(pitch), \
        math.sin(pitch)
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1.0]])
    Ry = np.array([[cp, 0, sp], [0, 1.0, 0], [-sp, 0, cp]])
    Rx = np.array([[1.0, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return CameraPose((x, y, z), Rz @ Ry @ Rx @ R_BODY_CAMERA)


def simulate_survey(out_dir, camera_file, drones=3, columns=6, rows=5, width=50.0, length=50.0, height=30.0,
                    centre=(0.0, 0.0), yaw_deg=0.0, gps_horizontal_std=1.0, gps_vertical_std=1.5, tilt_std_deg=1.0,
                    yaw_std_deg=2.0, seed=1, scene_config=None, apply_distortion=False, jpeg_quality=92,
                    origin=THESIS_ORIGIN, names=None):
    """Render the survey into ``out_dir``; returns a list of dicts (one per image): ``name``, ``ns``,
    ``position`` (true camera centre, world ENU m), ``R_wc`` (camera axes in world), ``gps`` (lat, lon,
    AMSL alt written to the EXIF), ``gps_enu`` (the noisy position in the world frame)."""
    os.makedirs(out_dir, exist_ok=True)
    calibration = load_calibration(camera_file)
    scene = scene_from_config(scene_config or {})
    renderer = Renderer(scene, calibration, apply_distortion=apply_distortion)
    world = world_frame(*origin)
    rng = np.random.default_rng(seed)
    points = lawnmower_grid(width, length, columns, rows, centre)
    truth = []
    clock = START_TIME
    for index, chunk in enumerate(split_among(points, drones)):
        ns = 'uav%d' % index if names is None else names[index]
        for i, (x, y) in enumerate(chunk):
            yaw = math.radians(yaw_deg + rng.normal(0.0, yaw_std_deg))
            roll, pitch = np.radians(rng.normal(0.0, tilt_std_deg, 2))
            z = height + 2.0 * index + scene.ground_height
            pose = _tilted_pose(x, y, z, yaw, roll, pitch)
            image = renderer.render(pose)
            noise = rng.normal(0.0, 1.0, 3) * np.array([gps_horizontal_std, gps_horizontal_std, gps_vertical_std])
            gps_enu = pose.position + noise
            lat, lon, h = world.geodetic_from_enu(gps_enu)
            amsl = h - world.geoid.separation(lat, lon)
            ok, jpeg = cv2.imencode('.jpg', image, [int(cv2.IMWRITE_JPEG_QUALITY), int(jpeg_quality)])
            if not ok:
                raise RuntimeError('OpenCV could not encode a simulated image')
            tag = GeoTag(lat, lon, amsl, clock, heading_from_enu_yaw(yaw))
            camera = CameraTags('Pegasus', 'sim_camera', calibration.fx, calibration.width, calibration.height, 0.0)
            name = '%s-%d.jpeg' % (ns, i)
            data = insert_exif(jpeg.tobytes(), tag, camera, clock)
            with open(os.path.join(out_dir, name), 'wb') as stream:
                stream.write(data)
            truth.append({'name': name, 'ns': ns, 'position': pose.position.tolist(), 'R_wc': pose.R_wc.tolist(),
                          'gps': [lat, lon, amsl], 'gps_enu': gps_enu.tolist()})
            clock += 2.0
    return truth


def ground_check_points(scene, bounds, count=30, seed=5, margin=2.0):
    """``count`` points (x, y, z) of the true surface inside ``bounds`` (x_min, y_min, x_max, y_max), on the
    ground and at least ``margin`` metres from any building (where an orthophoto must be exact)."""
    rng = np.random.default_rng(seed)
    x_min, y_min, x_max, y_max = bounds
    found = []
    while len(found) < count:
        x, y = rng.uniform(x_min, x_max), rng.uniform(y_min, y_max)
        near = scene.height_at(x + margin * np.array([-1, 1, 0, 0, 0.7, -0.7]),
                               y + margin * np.array([0, 0, -1, 1, 0.7, 0.7]))
        if float(scene.height_at(x, y)) == scene.ground_height and np.all(near == scene.ground_height):
            found.append((float(x), float(y), scene.ground_height))
    return np.array(found)


def truth_utm(world, frame, enu):
    """UTM easting, northing and AMSL altitude of true world-frame points."""
    out = []
    for p in np.asarray(enu, float).reshape(-1, 3):
        lat, lon, h = world.geodetic_from_enu(p)
        e, n = frame.utm_from_geodetic(lat, lon)
        out.append((float(e), float(n), h - world.geoid.separation(lat, lon)))
    return np.array(out)


def camera_errors(out_dir, truth, world, frame):
    """(estimated, GPS) error statistics of the registered cameras of a map's cameras.csv against the truth."""
    rows = {r['name']: r for r in csv.DictReader(open(os.path.join(out_dir, 'cameras.csv')))}
    names = [t['name'] for t in truth if rows[t['name']]['registered'] == 'true']
    estimated = np.array([[float(rows[n][k]) for k in ('easting', 'northing', 'altitude')] for n in names])
    gps = np.array([[float(rows[n][k]) for k in ('gps_easting', 'gps_northing', 'gps_altitude')] for n in names])
    true = truth_utm(world, frame, [t['position'] for t in truth if t['name'] in names])
    d, g = estimated - true, gps - true

    def stats(e):
        return {'rms_3d_m': float(np.sqrt(np.mean((e ** 2).sum(1)))),
                'rms_horizontal_m': float(np.sqrt(np.mean((e[:, :2] ** 2).sum(1)))),
                'rms_vertical_m': float(np.sqrt(np.mean(e[:, 2] ** 2))),
                'max_3d_m': float(np.max(np.linalg.norm(e, axis=1)))}
    return stats(d), stats(g)


def orthophoto_errors(out_dir, scene, world, frame, bounds_world, count=30, half=3.0, search=3.0,
                      name='orthophoto.tif'):
    """Offsets (m) of true ground patches (``count`` of :func:`ground_check_points`) found by normalised
    cross-correlation in the GeoTIFF ``name`` of ``out_dir`` (an orthophoto or a mosaic, RGBA on the UTM grid of
    ``frame``); points it does not cover are left out. Returns {'points', 'matched', 'median_m', 'rms_m',
    'max_m'}."""
    import rasterio
    with rasterio.open(os.path.join(out_dir, name)) as src:
        rgba = src.read()
        transform = src.transform
    gsd = transform.a
    ortho = cv2.cvtColor(np.ascontiguousarray(np.moveaxis(rgba[:3], 0, -1)), cv2.COLOR_RGB2GRAY)
    alpha = rgba[3]
    points = ground_check_points(scene, bounds_world, count)
    errors, found = [], 0
    for x, y, z in points:
        truth_img, _ = scene.orthophoto(x - half, y - half, x + half, y + half, gsd)
        template = cv2.cvtColor(truth_img, cv2.COLOR_BGR2GRAY)
        th, tw = template.shape
        # the template's centre: its pixel (c, r) is centred at (x - half + (c + 0.5) gsd, y + half - (r + 0.5) gsd)
        x_c, y_c = x - half + 0.5 * tw * gsd, y + half - 0.5 * th * gsd
        e, n, _ = truth_utm(world, frame, [(x_c, y_c, z)])[0]
        col = (e - transform.c) / gsd - 0.5
        row = (transform.f - n) / gsd - 0.5
        r = int(round((half + search) / gsd))
        c0, r0 = int(round(col)) - r, int(round(row)) - r
        c1, r1 = c0 + 2 * r + 1, r0 + 2 * r + 1
        if c0 < 0 or r0 < 0 or c1 > ortho.shape[1] or r1 > ortho.shape[0] or alpha[r0:r1, c0:c1].min() == 0:
            continue
        window = ortho[r0:r1, c0:c1]
        score = cv2.matchTemplate(window, template, cv2.TM_CCOEFF_NORMED)
        _, peak, _, (pc, pr) = cv2.minMaxLoc(score)
        if peak < 0.5:
            errors.append(float('inf'))
            continue
        found += 1

        def refine(values, k):
            if 0 < k < len(values) - 1:
                a, b, c = values[k - 1], values[k], values[k + 1]
                denominator = a - 2 * b + c
                return k + (0.5 * (a - c) / denominator if denominator != 0 else 0.0)
            return float(k)
        fc, fr = refine(score[pr, :], pc), refine(score[:, pc], pr)
        match_col = c0 + fc + 0.5 * (tw - 1)
        match_row = r0 + fr + 0.5 * (th - 1)
        errors.append(gsd * math.hypot(match_col - col, match_row - row))
    errors = np.array(errors)
    finite = errors[np.isfinite(errors)]
    return {'points': int(len(errors)), 'matched': int(found),
            'median_m': float(np.median(finite)) if len(finite) else float('nan'),
            'rms_m': float(np.sqrt(np.mean(finite ** 2))) if len(finite) else float('nan'),
            'max_m': float(np.max(finite)) if len(finite) else float('nan')}
