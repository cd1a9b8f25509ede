"""pegasus_plan: plan coverage paths from a region file without ROS.

    pegasus_plan.py REGION [--origin LAT,LON[,ALT]] [--output-dir DIR] [--name NAME] [planner options]

REGION is GeoJSON (lon/lat; the origin from --origin or the file's properties.origin) or YAML/CSV of x, y
metres in pegasus_map. Writes NAME_paths.csv, NAME_paths.geojson, NAME_stats.json (the plan's figures, as the
planner node publishes them on pegasus/plan/stats) and NAME.png (grid + paths) into DIR, prints the summary and
the figures; exit status 1 with a message on bad input or when planning is impossible.
"""
import argparse
import dataclasses
import json
import os
import sys

from pegasus_uav_ros.atomic_file import atomic_write

from .config import PlannerConfig
from .files import map_frame, parse_origin, paths_csv, paths_geojson, plot_png, read_region
from .geometry import PlanningError
from .model import check_plan
from .planner import plan_coverage
from .stats import FlightModel, plan_stats, stats_lines

_HELP = {
    'agents': 'agent names, comma-separated (default uav0,uav1,uav2)',
    'agents_hover_height': 'flight height of the agents, m',
    'grid_size': 'cell size, m (ignored with --camera-file)',
    'mesh_distance': 'mesh radio range, m',
    'control_station_position': 'station position X,Y in pegasus_map, m',
    'depth_exit': 'thesis A*: depth exit d',
    'c_power': 'thesis A*: exponent c of the increasing depth exit',
    'retry_threshold': 'thesis A*: stop after this many non-improving iterations',
    'early_exit': 'thesis A*: expansions without a better h before an early exit',
    'num_directions': '9 (eight moves and stay) or 4 (straight moves)',
    'mesh_constraint': 'connected | pairwise | original',
    'station_distance': '3d | ground',
    'algorithm': 'auto (default: fleet, and lockstep too on small problems) | fleet | lockstep | thesis',
    'max_cells': 'largest grid (bounding-box cells) accepted',
    'camera_file': 'camera_calibration YAML: the grid size from the camera footprint',
    'front_overlap': 'front overlap %% with --camera-file',
    'side_overlap': 'side overlap %% with --camera-file',
    'beam_width': 'lockstep: beam width (0: automatic)',
    'time_limit_s': 'safety net on planning time, s',
    'transition_check': 'mesh rule also between two poses: auto | any_timing | synchronous | poses',
    'max_memory_mb': 'refuse problems whose planning would need more memory, MB',
    'horizontal_speed': 'figures: horizontal speed, m/s',
    'climb_speed': 'figures: climb speed, m/s',
    'descent_speed': 'figures: descent speed, m/s',
    'image_time': 'figures: hover time per image, s',
    'command_time': 'figures: time per command until it is confirmed, s',
    'calibration_size': 'figures: side of the calibration square, m',
    'calibration_dwell': 'figures: pause at each corner of the calibration square, s',
    'altitude_step': "the controller's altitude stagger per drone (drone i at height + i * step), m; the plan and "
                     'its checks use it, 0: every drone at one height (the thesis)',
    'endurance_s': 'figures: flight time on a full battery, s',
    'takeoff_positions': 'figures: take-off point per agent X,Y;X,Y;... (default: the station)',
    'stats_camera_file': 'figures: camera YAML for GSD and overlaps when --camera-file is not given',
}


def _pair(text):
    parts = [p for p in text.replace(';', ',').split(',') if p.strip()]
    if len(parts) != 2:
        raise argparse.ArgumentTypeError('expected X,Y, got %r' % text)
    try:
        return float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError('expected X,Y numbers, got %r' % text)


def _pairs(text):
    return [list(_pair(part)) for part in text.split(';') if part.strip()]


def build_parser():
    parser = argparse.ArgumentParser(prog='pegasus_plan.py', description=__doc__.split('\n\n')[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('region', help='region file: .geojson (lon/lat), .yaml or .csv (x, y metres)')
    parser.add_argument('--origin', help='map origin LAT,LON[,ALT] for a GeoJSON region (and GeoJSON output)')
    parser.add_argument('--output-dir', default='.', help='directory for the outputs (default .)')
    parser.add_argument('--name', help='output file prefix (default: the region file name)')
    parser.add_argument('--no-plot', action='store_true', help='do not write the PNG plot')
    fields = [(f, PlannerConfig()) for f in dataclasses.fields(PlannerConfig)] + [
        (f, FlightModel()) for f in dataclasses.fields(FlightModel)]
    for field, defaults in fields:
        flag = '--' + field.name.replace('_', '-')
        default = getattr(defaults, field.name)
        kwargs = {'dest': field.name, 'default': None,
                  'help': '%s (default %s)' % (_HELP.get(field.name, field.name), default)}
        if field.name == 'agents':
            kwargs['type'] = lambda text: [a for a in text.replace(' ', ',').split(',') if a]
        elif field.name == 'control_station_position':
            kwargs['type'] = _pair
        elif field.name == 'takeoff_positions':
            kwargs['type'] = _pairs
        elif field.name in ('mesh_constraint', 'station_distance', 'algorithm', 'camera_file', 'stats_camera_file',
                            'transition_check'):
            kwargs['type'] = str
        elif isinstance(default, int) and not isinstance(default, bool):
            kwargs['type'] = int
        else:
            kwargs['type'] = float
        parser.add_argument(flag, **kwargs)
    return parser


def config_from_args(args):
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(PlannerConfig)
              if getattr(args, f.name) is not None}
    return PlannerConfig(**values).validated()


def flight_from_args(args):
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(FlightModel)
              if getattr(args, f.name) is not None}
    return FlightModel(**values).validated()


def main(argv=None):
    """Entry point of scripts/pegasus_plan.py: exits with run()'s status."""
    sys.exit(run(argv))


def run(argv=None):
    """Plan from the command line ``argv``; returns the exit status (argparse exits 2 on bad options)."""
    args = build_parser().parse_args(argv)
    try:
        config = config_from_args(args)
        flight = flight_from_args(args)
        origin = parse_origin(args.origin)
        region = read_region(args.region, origin)
        result = plan_coverage(region.polygon, config)
        problems = check_plan(result.paths, config, grid_size=result.grid_size, viewpoints=result.viewpoints)
        if problems:
            raise PlanningError('internal error, the plan breaks constraints: %s' % '; '.join(problems[:5]))
        stats = plan_stats(region.polygon, result, config, flight)
        frame = map_frame(region.origin) if region.origin else None
        out_dir = args.output_dir
        os.makedirs(out_dir, exist_ok=True)
        name = args.name or os.path.splitext(os.path.basename(args.region))[0]
        written = []
        target = os.path.join(out_dir, name + '_paths.csv')
        atomic_write(target, paths_csv(result, frame))
        written.append(target)
        target = os.path.join(out_dir, name + '_paths.geojson')
        atomic_write(target, paths_geojson(result, region.polygon, frame))
        written.append(target)
        target = os.path.join(out_dir, name + '_stats.json')
        atomic_write(target, json.dumps(stats, indent=1) + '\n')
        written.append(target)
        if not args.no_plot:
            target = os.path.join(out_dir, name + '.png')
            atomic_write(target, plot_png(result, region.polygon, station=config.control_station_position))
            written.append(target)
    except PlanningError as exc:
        print('pegasus_plan: error: %s' % exc, file=sys.stderr)
        return 1
    except OSError as exc:
        print('pegasus_plan: error: cannot write the outputs: %s' % exc, file=sys.stderr)
        return 1
    print(result.summary())
    for line in stats_lines(stats):
        print(line)
    for path in written:
        print('wrote %s' % path)
    return 0


if __name__ == '__main__':
    main()
