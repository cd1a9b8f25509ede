#!/usr/bin/env python3
"""Live map benchmark: ``pegasus_live_map.py --watch`` fed a simulated survey at a mission's pace.

    ./pegasus env python pegasus_ros/benchmarks/live_map_benchmark.py [--images 30] [--interval 2.0]
        [--drones 3] [--no-refine] [--no-offline] [--keep DIR]

Renders the survey (``pegasus_testing.survey_sim``: lawnmower grid at 30/32/34 m over the simulation's town,
GPS = true position + seeded noise, 1 m horizontal and 1.5 m vertical standard deviation, 1 degree attitude and
2 degrees heading noise), runs the live map's ``--watch`` command as a separate process (so its time and memory
are its own), saves one image every ``--interval`` seconds into the watched folder (atomically, as the image
client does), writes DONE right after the last image, and prints: per-image mosaic latency from the file saved to
the mosaic.tif holding it (median, p95), the refined map's refresh interval and the fraction of the images
older than 30 s that the refined map included at each refresh, the final map's time after the last image,
the time the offline builder takes on the same images afterwards (same machine, same load), registered %,
georeferencing of the mosaic and of the orthophoto against the scene's truth (true top-view patches
found by normalised cross-correlation), camera-position RMS against the true positions, and peak memory.
Targets (issue 15): latency median <= 2 s, p95 <= 5 s; refresh <= 20 s; >= 90 % of the images older than 30 s
included; final map <= 15 s after the last image; >= 95 % registered; georeferencing median <= 0.5 m; camera RMS
<= 0.5 m; <= 2 GiB for 200 images.
"""
import argparse
import datetime
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from pegasus_testing.survey_sim import camera_errors, orthophoto_errors, simulate_survey
from pegasus_uav_ros.atomic_file import atomic_write
from pegasus_uav_ros.geodesy import EnuFrame
from pegasus_uav_ros.sim.frames import THESIS_ORIGIN, world_frame
from pegasus_uav_ros.sim.scene import scene_from_config

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SIM_CAMERA = os.path.join(ROOT, 'pegasus_uav_ros', 'calibration', 'sim_camera.yaml')


def machine():
    model = ''
    try:
        for line in open('/proc/cpuinfo'):
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return '%s, %s, %d cores (%s), load %.1f' % (platform.node(), platform.platform(), os.cpu_count() or 0, model,
                                                 os.getloadavg()[0])


def survey_grid(images, drones):
    """(columns, rows, width, length) of a lawnmower grid of about ``images`` viewpoints 10 m apart (65-75 %
    overlap of the 29 m x 38 m footprint at 30 m)."""
    columns = max(2, int(round(math.sqrt(images / 2.0))))
    rows = max(2, int(math.ceil(images / float(columns))))
    return columns, rows, 10.0 * (columns - 1), 10.0 * (rows - 1)


def percentile(values, q):
    return float(np.percentile(values, q)) if len(values) else float('nan')


def run(args, work):
    columns, rows, width, length = survey_grid(args.images, args.drones)
    source = os.path.join(work, 'rendered')
    started = time.monotonic()
    truth = simulate_survey(source, SIM_CAMERA, drones=args.drones, columns=columns, rows=rows, width=width,
                            length=length, height=30.0, seed=args.seed)
    render_s = time.monotonic() - started
    watch, out = os.path.join(work, 'incoming'), os.path.join(work, 'map')
    os.makedirs(watch)
    command = [sys.executable, '-c', 'import sys; from pegasus_ros.live_map.cli import main; sys.exit(main())',
               '--watch', watch, '--out', out, '--camera-file', SIM_CAMERA, '--origin', '%.6f,%.6f,%.1f'
               % THESIS_ORIGIN, '--quiet'] + (['--no-refine'] if args.no_refine else [])
    log = open(os.path.join(work, 'live_map.log'), 'w')
    proc = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT)
    try:
        time.sleep(1.0)
        flight_start = time.time()
        for t in truth:
            data = open(os.path.join(source, t['name']), 'rb').read()
            atomic_write(os.path.join(watch, t['name']), data)
            time.sleep(args.interval)
        last_saved = max(os.path.getmtime(os.path.join(watch, t['name'])) for t in truth)
        atomic_write(os.path.join(watch, 'DONE'), b'')
        proc.wait(timeout=3600)
    finally:
        if proc.poll() is None:
            proc.kill()
        log.close()
    report_path = os.path.join(out, 'map_report.json')
    if proc.returncode != 0 or not os.path.exists(report_path):
        sys.stdout.write(open(os.path.join(work, 'live_map.log')).read())
        raise SystemExit('the live map failed (exit %s)' % proc.returncode)
    report = json.load(open(report_path))
    final_s = os.path.getmtime(report_path) - last_saved
    timeline = report['timeline']
    latency = [row['shown'] - row['saved'] for row in timeline if row['shown'] is not None]
    refreshes = [t for t in report.get('live_sfm', {}).get('refresh_times', []) if t <= last_saved]
    intervals = np.diff([flight_start] + refreshes) if refreshes else []
    included = []
    for when in refreshes:
        old = [row for row in timeline if row['saved'] < when - 30.0]
        if old:
            included.append(sum(1 for row in old if row['refined'] is not None and row['refined'] <= when)
                            / float(len(old)))
    world = world_frame(*THESIS_ORIGIN)
    frame = EnuFrame(*THESIS_ORIGIN)
    scene = scene_from_config({})
    bounds = (-0.5 * width, -0.5 * length, 0.5 * width, 0.5 * length)
    count = min(60, max(20, args.images))
    ortho = orthophoto_errors(out, scene, world, frame, bounds, count=count)
    mosaic = orthophoto_errors(out, scene, world, frame, bounds, count=count, name='mosaic.tif')
    cameras, gps = camera_errors(out, truth, world, frame)
    offline_s = None
    if args.offline:
        started = time.monotonic()
        subprocess.run([sys.executable, os.path.join(ROOT, 'pegasus_ros', 'scripts', 'pegasus_map_builder.py'),
                        source, '--out', os.path.join(work, 'offline'), '--camera-file', SIM_CAMERA, '--origin',
                        '%.6f,%.6f,%.1f' % THESIS_ORIGIN, '--quiet'], check=True, stdout=subprocess.DEVNULL)
        offline_s = time.monotonic() - started
    return {'offline_s': offline_s,'images': len(truth), 'grid': (columns, rows, width, length), 'render_s': render_s,
            'latency': latency, 'intervals': list(intervals), 'included': included, 'final_s': final_s,
            'report': report, 'ortho': ortho, 'mosaic': mosaic, 'cameras': cameras, 'gps': gps}


def print_figures(args, r):
    report = r['report']
    lines = [
        'live map benchmark, %s' % datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC'),
        'machine: %s' % machine(),
        'survey: %d images of %d drones, %d x %d grid over %.0f x %.0f m at 30 m, one image every %.1f s%s'
        % (r['images'], args.drones, r['grid'][0], r['grid'][1], r['grid'][2], r['grid'][3], args.interval,
           ' (refined map off)' if args.no_refine else ''),
        'mosaic latency (file saved -> mosaic.tif holding it): median %.2f s, p95 %.2f s, max %.2f s'
        % (percentile(r['latency'], 50), percentile(r['latency'], 95), max(r['latency'] or [float('nan')])),
    ]
    if not args.no_refine:
        lines.append('refined map: %d refreshes during the flight, interval median %.1f s, max %.1f s; images older '
                     'than 30 s included: min %.0f %%, median %.0f %%'
                     % (len(r['intervals']), percentile(r['intervals'], 50), max(r['intervals'] or [float('nan')]),
                        100 * min(r['included'] or [float('nan')]), 100 * percentile(r['included'], 50)))
    lines += [
        'final map: ready %.1f s after the last image (finish() %.1f s)' % (r['final_s'], report['final_map_time_s']),
        'offline build of the same images after the flight (pegasus_map_builder.py, for comparison): %s'
        % ('%.1f s' % r['offline_s'] if r['offline_s'] is not None else 'not run'),
        'registered: %d of %d (%.0f %%)' % (report['images_registered'], report['images_total'],
                                           100.0 * report['images_registered'] / max(1, report['images_total'])),
        'georeferencing against the truth: mosaic median %.2f m (%d of %d patches), orthophoto median %.2f m '
        '(%d of %d)' % (r['mosaic']['median_m'], r['mosaic']['matched'], r['mosaic']['points'],
                        r['ortho']['median_m'], r['ortho']['matched'], r['ortho']['points']),
        'camera positions vs truth: RMS %.2f m (horizontal %.2f, vertical %.2f); GPS alone %.2f m'
        % (r['cameras']['rms_3d_m'], r['cameras']['rms_horizontal_m'], r['cameras']['rms_vertical_m'],
           r['gps']['rms_3d_m']),
        'peak memory of the live map process: %.0f MiB; mosaic accumulators %.0f MiB'
        % (report['peak_rss_mib'], report['live_map']['mosaic_memory_mib']),
    ]
    if 'live_sfm' in report:
        s = report['live_sfm']
        lines.append('structure from motion: %d feature extractions for %d images, %d pairs matched; seconds %s'
                     % (s['feature_extractions'], s['images_with_features'], s['image_pairs_matched'],
                        ', '.join('%s %.1f' % kv for kv in sorted(s['seconds'].items()))))
    sys.stdout.write('\n'.join(lines) + '\n')


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--images', type=int, default=30, help='images in the survey (30)')
    p.add_argument('--drones', type=int, default=3, help='drones (3)')
    p.add_argument('--interval', type=float, default=2.0, help='seconds between two images arriving (2)')
    p.add_argument('--seed', type=int, default=1)
    p.add_argument('--no-refine', action='store_true', help='the mosaic only, the final map built at the end')
    p.add_argument('--no-offline', dest='offline', action='store_false',
                   help='do not time the offline build of the same images')
    p.add_argument('--keep', default=None, help='work in this folder and keep it')
    args = p.parse_args()
    work = args.keep or tempfile.mkdtemp(prefix='live-map-benchmark-')
    if args.keep:
        shutil.rmtree(work, ignore_errors=True)
        os.makedirs(work)
    try:
        print_figures(args, run(args, work))
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == '__main__':
    main()
