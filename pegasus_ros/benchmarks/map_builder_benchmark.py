#!/usr/bin/env python3
"""Map builder benchmark: the sfm engine on a simulated 3-drone survey whose true geometry is known.

    ./pegasus env python pegasus_ros/benchmarks/map_builder_benchmark.py [--sizes 640 1280] [--mapper incremental]

For each image size: renders the survey (``pegasus_testing.survey_sim``: 3 drones, a 6 x 5 lawnmower
grid over 50 x 50 m of the simulation's town at 30/32/34 m, GPS = true position + seeded noise, 1 m
horizontal and 1.5 m vertical standard deviation by default, 1 degree attitude noise), runs
``pegasus_map_builder.py`` on it as a separate process (so time and memory are its own), and prints:
images registered / total, mean reprojection error, camera position error against the true positions (RMS,
horizontal, vertical; the GPS error for comparison), orthophoto georeferencing error at known ground points
(true top-view patches located in the orthophoto by normalised cross-correlation), time per stage and peak
memory. 1280 x 960 uses the simulated camera with doubled intrinsics (written to a temporary calibration).
Targets (issue 7): >= 95 % registered, camera RMS <= 1 m, orthophoto error <= 1.5 m, 30 images at 640 x 480
in < 2 min and at 1280 x 960 in < 6 min, < 2 GiB.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from pegasus_testing.survey_sim import camera_errors, orthophoto_errors, simulate_survey
from pegasus_uav_ros.camera import load_calibration
from pegasus_uav_ros.camera.calibration import CameraCalibration, save_calibration
from pegasus_uav_ros.geodesy import EnuFrame
from pegasus_uav_ros.sim.frames import THESIS_ORIGIN, world_frame
from pegasus_uav_ros.sim.scene import scene_from_config

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SCRIPT = os.path.join(ROOT, 'pegasus_ros', 'scripts', 'pegasus_map_builder.py')


def scaled_calibration(path, factor, out_path):
    c = load_calibration(path)
    K = c.K.copy()
    K[:2] *= factor
    K[0, 2] = (c.cx + 0.5) * factor - 0.5
    K[1, 2] = (c.cy + 0.5) * factor - 0.5
    P = np.hstack([K, np.zeros((3, 1))])
    save_calibration(CameraCalibration(c.width * factor, c.height * factor, K, c.D, c.R, P, c.distortion_model,
                                       '%s_x%d' % (c.camera_name, factor)), out_path)
    return out_path


def run_case(size, args, work):
    factor = size // 640
    camera = os.path.join(ROOT, 'pegasus_uav_ros', 'calibration', 'sim_camera.yaml')
    if factor != 1:
        camera = scaled_calibration(camera, factor, os.path.join(work, 'sim_camera_x%d.yaml' % factor))
    image_dir = os.path.join(work, 'images_%d' % size)
    out_dir = os.path.join(work, 'map_%d' % size)
    t0 = time.monotonic()
    truth = simulate_survey(image_dir, camera, drones=3, columns=6, rows=5, width=50.0, length=50.0,
                            height=30.0, gps_horizontal_std=args.gps_std, gps_vertical_std=args.gps_vertical_std,
                            seed=args.seed)
    render_s = time.monotonic() - t0
    command = [sys.executable, SCRIPT, image_dir, '--out', out_dir, '--camera-file', camera, '--quiet',
               '--mapper', args.mapper, '--level', args.level, '--intrinsics', args.intrinsics,
               '--max-features', str(args.max_features)] + args.extra
    t0 = time.monotonic()
    proc = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    wall = time.monotonic() - t0
    output = proc.stdout.decode(errors='replace')
    if proc.returncode != 0:
        return {'size': size, 'failed': output[-3000:]}
    report = json.load(open(os.path.join(out_dir, 'map_report.json')))
    world = world_frame(*THESIS_ORIGIN)
    frame = EnuFrame(report['origin']['latitude'], report['origin']['longitude'], report['origin']['altitude'])
    cameras, gps = camera_errors(out_dir, truth, world, frame)
    scene = scene_from_config({})
    positions = np.array([t['position'] for t in truth])
    bounds = (positions[:, 0].min() - 5, positions[:, 1].min() - 5, positions[:, 0].max() + 5,
              positions[:, 1].max() + 5)
    ortho = orthophoto_errors(out_dir, scene, world, frame, bounds)
    return {'size': size, 'render_s': render_s, 'wall_s': wall, 'report': report, 'cameras': cameras,
            'gps': gps, 'orthophoto': ortho}


def print_case(case):
    size = case['size']
    print('\n=== %d x %d, 30 images ===' % (size, size * 3 // 4))
    if 'failed' in case:
        print('FAILED:\n' + case['failed'])
        return
    r = case['report']
    print('images registered        %d / %d (%.0f %%)' % (r['images_registered'], r['images_total'],
                                                         100.0 * r['images_registered'] / r['images_total']))
    print('mean reprojection error  %.3f px   (%d points, %d pairs matched)'
          % (r['mean_reprojection_error_px'], r['points'], r['image_pairs_matched']))
    c, g = case['cameras'], case['gps']
    print('camera position vs truth RMS %.2f m (horizontal %.2f, vertical %.2f, worst %.2f)'
          % (c['rms_3d_m'], c['rms_horizontal_m'], c['rms_vertical_m'], c['max_3d_m']))
    print('  (GPS input vs truth    RMS %.2f m (horizontal %.2f, vertical %.2f))'
          % (g['rms_3d_m'], g['rms_horizontal_m'], g['rms_vertical_m']))
    o = case['orthophoto']
    print('orthophoto georeferencing at %d ground points (%d matched): median %.2f m, RMS %.2f m, worst %.2f m'
          % (o['points'], o['matched'], o['median_m'], o['rms_m'], o['max_m']))
    print('alignment to GPS         RMS %.2f m horizontal, %.2f m vertical, %d/%d inliers, levelling %s '
          '(ground vs cameras %.2f deg)' % (r['alignment']['rms_horizontal_m'], r['alignment']['rms_vertical_m'],
                                           r['alignment']['inliers'], r['alignment']['positions'],
                                           r['alignment']['levelling']['method'],
                                           r['alignment']['levelling'].get('angle_ground_vs_cameras_deg',
                                                                           float('nan'))))
    print('orthophoto               %d x %d px at %.3f m/px, coverage %.0f %%'
          % (r['orthophoto']['width'], r['orthophoto']['height'], r['ground_sampling_distance_m'],
             100 * r['orthophoto']['coverage']))
    times = r['time_s']
    print('time per stage (s)       ' + ', '.join('%s %.1f' % (k, v) for k, v in times.items() if k != 'total'))
    print('time                     %.1f s in the map builder (%.1f s wall with start-up), rendering %.1f s'
          % (times['total'], case['wall_s'], case['render_s']))
    print('peak memory              %.0f MiB' % r['peak_rss_mib'])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--sizes', type=int, nargs='+', default=[640, 1280], choices=[640, 1280, 1920])
    parser.add_argument('--mapper', default='incremental', choices=['incremental', 'global'])
    parser.add_argument('--level', default='ground', choices=['ground', 'cameras'])
    parser.add_argument('--intrinsics', default='auto', choices=['auto', 'fixed', 'refine'])
    parser.add_argument('--max-features', type=int, default=4096)
    parser.add_argument('--gps-std', type=float, default=1.0, help='GPS horizontal noise, m (1)')
    parser.add_argument('--gps-vertical-std', type=float, default=1.5, help='GPS vertical noise, m (1.5)')
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--work', default=None, help='keep images and maps here (default: a temporary folder)')
    parser.add_argument('--json', default=None, help='also write the figures to this file')
    parser.add_argument('extra', nargs='*', help='more map builder options (after --)')
    args = parser.parse_args()
    work = args.work or tempfile.mkdtemp(prefix='map-benchmark-')
    os.makedirs(work, exist_ok=True)
    print('map builder benchmark: mapper %s, level %s, intrinsics %s, GPS noise %.1f m / %.1f m, work in %s'
          % (args.mapper, args.level, args.intrinsics, args.gps_std, args.gps_vertical_std, work))
    cases = []
    for size in args.sizes:
        case = run_case(size, args, work)
        print_case(case)
        cases.append(case)
    if args.json:
        with open(args.json, 'w') as stream:
            json.dump(cases, stream, indent=1)
    if not args.work:
        import shutil
        shutil.rmtree(work, ignore_errors=True)


if __name__ == '__main__':
    main()
