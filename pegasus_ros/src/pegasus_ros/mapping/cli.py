"""Command line of the map builder (no roscore needed):

    rosrun pegasus_ros pegasus_map_builder.py <images folder> --out <folder> [--engine sfm|odm]
        [--camera-file [<ns>=]<yaml> ...] [options]

Exit status 0 when the map is built, 1 when the engine fails, 2 for bad input (with the reason on stderr).
"""
import argparse
import sys

from . import images, odm, sfm
from .progress import TerminalProgress


def parser():
    p = argparse.ArgumentParser(
        prog='pegasus_map_builder.py',
        description='Build a georeferenced map (point cloud, camera positions, orthophoto GeoTIFF, report) from a '
                    'folder of rectified, geotagged images. The input folder is never modified.')
    p.add_argument('images', help='folder of geotagged JPEG images (<ns>-<i>.jpeg)')
    p.add_argument('--out', required=True, help='output folder (created; not inside the image folder)')
    p.add_argument('--engine', choices=['sfm', 'odm'], default='sfm',
                   help='sfm: structure from motion with pycolmap on this machine (default); '
                        'odm: OpenDroneMap through NodeODM/ClusterODM or Docker')
    p.add_argument('--camera-file', action='append', default=[], metavar='[NS=]YAML',
                   help='camera_calibration YAML of the images (repeat with NS= for one drone namespace); '
                        'without it the EXIF focal length is used')
    p.add_argument('--raw', action='store_true',
                   help='the images are not rectified: use K and the distortion of the calibration '
                        '(default: rectified images, the calibration\'s projection matrix P)')
    p.add_argument('--quiet', action='store_true', help='no progress bars')
    s = p.add_argument_group('sfm engine')
    s.add_argument('--mapper', choices=['incremental', 'global'], default='incremental',
                   help='COLMAP\'s incremental mapper (default) or the global mapper (GLOMAP)')
    s.add_argument('--max-features', type=int, default=4096, help='SIFT features per image (4096)')
    s.add_argument('--neighbours', type=int, default=15, help='images matched with each image, by GPS (15)')
    s.add_argument('--max-pair-distance', type=float, default=None,
                   help='m; pairs further apart by GPS are not matched (default: no limit)')
    s.add_argument('--gps-threshold', type=float, default=4.0,
                   help='m; GPS positions further than this from the fit are outliers (4)')
    s.add_argument('--level', choices=['ground', 'cameras'], default='ground',
                   help='vertical from the ground plane of the points (default) or the cameras\' mean view')
    s.add_argument('--intrinsics', choices=['auto', 'fixed', 'refine'], default='auto',
                   help='fixed, refine, or auto: refine only a focal length from the EXIF and only on sites '
                        'with relief (a calibration file\'s stays fixed)')
    s.add_argument('--gsd', type=float, default=None, help='orthophoto m/px (default: the images\' own)')
    s.add_argument('--origin', default=None, metavar='LAT,LON,ALT',
                   help='origin of the ENU frame (default: the mean GPS position)')
    s.add_argument('--threads', type=int, default=None, help='threads (default: all cores)')
    s.add_argument('--seed', type=int, default=0, help='random seed (0)')
    s.add_argument('--keep-work', action='store_true', help='keep COLMAP\'s database in <out>/work')
    s.add_argument('--verbose', action='store_true', help='COLMAP\'s own log on stderr')
    o = p.add_argument_group('odm engine')
    o.add_argument('--node-url', default=odm.DEFAULT_NODE_URL,
                   help='NodeODM or ClusterODM URL, ?token=... if needed (%s)' % odm.DEFAULT_NODE_URL)
    o.add_argument('--docker', action='store_true',
                   help='no NodeODM: run the %s image here with the local Docker engine' % odm.DOCKER_IMAGE)
    o.add_argument('--split', type=int, default=None, help='split-merge: images per submodel (ClusterODM)')
    o.add_argument('--split-overlap', type=float, default=None, help='split-merge: overlap in metres (150)')
    o.add_argument('--gcp', default=None, help='ground control point file (gcp_list.txt)')
    o.add_argument('--odm-option', action='append', default=[], metavar='KEY=VALUE',
                   help='any other ODM option, e.g. --odm-option orthophoto-resolution=2')
    return p


parse_origin = images.parse_origin  # the command line's --origin LAT,LON,ALT


def run(args, progress=None, log=None):
    """Build the map for parsed ``args``; returns the report. Raises MapInputError, SfmError, OdmError."""
    progress = progress or TerminalProgress(enabled=not args.quiet)
    log = log or progress.message
    cameras = images.parse_camera_files(args.camera_file)
    if args.engine == 'odm':
        sfm.check_output_folder(args.images, args.out)
        request = odm.build_request(args.images, args.out, cameras, rectified=not args.raw, split=args.split,
                                    split_overlap=args.split_overlap, gcp_file=args.gcp,
                                    extra_options=dict(odm.parse_option(o) for o in args.odm_option))
        if args.docker:
            return odm.run_docker(request, args.out, progress, log)
        return odm.run_on_node(request, args.node_url, args.out, progress, log)
    options = sfm.SfmOptions(mapper=args.mapper, max_features=args.max_features, neighbours=args.neighbours,
                             max_pair_distance=args.max_pair_distance, gps_threshold=args.gps_threshold,
                             level=args.level, intrinsics=args.intrinsics, gsd=args.gsd, rectified=not args.raw,
                             origin=parse_origin(args.origin), threads=args.threads, seed=args.seed,
                             keep_work=args.keep_work, verbose=args.verbose)
    return sfm.build_map_sfm(args.images, args.out, cameras, options, progress, log)


def summary_lines(report):
    if report.get('engine') == 'odm':
        return ['OpenDroneMap task %s: %d images, assets: %s' % (report.get('task_uuid', report.get('mode')),
                                                                report['images_total'], ', '.join(report['assets']))]
    a = report['alignment']
    return ['registered %d of %d images, mean reprojection error %.2f px, %d points'
            % (report['images_registered'], report['images_total'], report['mean_reprojection_error_px'],
               report['points']),
            'alignment to GPS: %d inliers, RMS %.2f m horizontal, %.2f m vertical; scale %.4g, yaw %.2f deg'
            % (a['inliers'], a['rms_horizontal_m'], a['rms_vertical_m'], a['scale'], a['yaw_deg']),
            'orthophoto %d x %d px at %.3f m/px in %s; %.0f s in all'
            % (report['orthophoto']['width'], report['orthophoto']['height'], report['ground_sampling_distance_m'],
               report['crs'], report['time_s']['total'])]


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        report = run(args)
    except images.MapInputError as exc:
        sys.stderr.write('pegasus_map_builder: bad input: %s\n' % exc)
        return 2
    except (sfm.SfmError, odm.OdmError) as exc:
        sys.stderr.write('pegasus_map_builder: failed: %s\n' % exc)
        return 1
    for line in summary_lines(report):
        sys.stdout.write(line + '\n')
    sys.stdout.write('outputs in %s\n' % args.out)
    return 0
