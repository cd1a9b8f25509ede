"""``pegasus_fleet.py``: check a fleet file and say what would be started, give a node its parameters, write the
mesh routers' configurations, write the simulated mission's fleet.

    pegasus_fleet.py check FLEET [--for gcs|NAME]   # exit 0: usable (warnings printed), 2: refused (reasons)
    pegasus_fleet.py params FLEET ROLE [NAME] [--network direct|ns3] [--out FILE]  # parameters, YAML
    pegasus_fleet.py launch FLEET KIND --out FILE [--network direct|ns3]  # a per-drone launch file; prints FILE
    pegasus_fleet.py mesh FLEET --out DIR            # olsrd-<node> (OpenWrt UCI) and routes-<node>.sh
    pegasus_fleet.py sim COUNT [--out FILE] [--network direct|ns3] [--address A] [--origin LAT,LON,ALT] ...

Every file is written under a temporary name, then renamed. Exit status 2 for a refused fleet or bad arguments.
"""
import argparse
import os
import sys

import yaml

from pegasus_uav_ros.atomic_file import atomic_write

from . import launch, launch_files, mesh
from .documents import fleet_yaml, sim_fleet
from .loader import ALL, GCS, FleetError, load_fleet
from .schema import THESIS_ORIGIN


def describe(fleet):
    """(lines of what would be started, warnings) for a valid fleet."""
    lines, warnings = [], []
    survey, net = fleet.survey, fleet.mesh
    origin = 'auto (the GCS\'s GPS when it starts)' if fleet.origin.auto else \
        '%.7f, %.7f, %.1f m' % (fleet.origin.latitude, fleet.origin.longitude, fleet.origin.altitude)
    grid = ('%g m' % survey.grid_size) if survey.grid_size else 'from camera %s, overlaps %g %% / %g %%' % (
        survey.camera.calibration, survey.camera.front_overlap, survey.camera.side_overlap)
    lines += ['fleet %s: %d drone%s, origin %s' % (fleet.source or '(generated)', len(fleet.drones),
                                                   '' if len(fleet.drones) == 1 else 's', origin),
              'GCS %s: planner (grid %s, flight height %g m + %g m per drone, mesh %g m, rule %s), controller '
              '(%s, calibration square %g m), %d image client%s'
              % (fleet.gcs.address, grid, survey.flight_height, survey.altitude_step, net.range, net.rule,
                 survey.movement, survey.calibration_size, len(fleet.drones), '' if len(fleet.drones) == 1 else 's')]
    if fleet.origin.auto:
        warnings.append('origin is auto: the map origin is the GCS\'s GPS position when it starts')
    for drone in fleet.drones:
        key = fleet.key_file_of(drone)
        lines += ['drone %s at %s (MAVLink system %d):' % (drone.name, drone.address, drone.system_id),
                  '  mavros        fcu_url %s' % drone.fcu_url,
                  '  gscam         %s%s' % (drone.camera.pipeline, ', calibration ' + drone.camera.calibration
                                            if drone.camera.calibration else ''),
                  '  commander     UDP %d (the GCS listens for its replies on %d)' % (drone.command_port,
                                                                                      drone.gcs_command_port),
                  '  images        UDP %d (the GCS\'s image client on %d)' % (drone.image_port, drone.gcs_image_port),
                  '  flies at %g m, returns home at %g m (RTL_RETURN_ALT)%s' % (
                      fleet.flight_altitude(drone), drone.rtl_altitude, ', signed with ' + key if key else '')]
        if not drone.camera.calibration:
            warnings.append('%s: no camera calibration: images cannot be rectified' % drone.name)
        if drone.rtl_altitude < fleet.flight_altitude(drone):
            warnings.append('%s: returns home at %g m, below its flight altitude %g m: PX4 then returns at its '
                            'current altitude' % (drone.name, drone.rtl_altitude, fleet.flight_altitude(drone)))
    if not any(fleet.key_file_of(d) for d in fleet.drones):
        warnings.append('no key_file: the GCS-drone link is not signed (anyone on the mesh can command the drones)')
    routers = [r for r in [fleet.gcs.router] + [d.router for d in fleet.drones] if r is not None]
    if routers:
        lines.append('mesh: %d router%s (pegasus_fleet.py mesh writes their olsrd configurations)'
                     % (len(routers), '' if len(routers) == 1 else 's'))
    return lines, warnings


def _check(args):
    fleet = load_fleet(args.fleet, files_for=args.files_for)
    lines, warnings = describe(fleet)
    print('\n'.join(lines))
    for warning in warnings:
        print('warning: %s' % warning)
    print('fleet file is valid')
    return 0


NO_KEY = ('no signing key for %s in the fleet file: give it a key_file (make one with: rosrun pegasus_uav_ros '
          'pegasus_keygen.py FILE; mode 0600), or insecure:=true to fly with the original, unauthenticated MD5 '
          'framing on purpose')


def _require_keys(fleet, names, insecure):
    """Refuse (``ValueError``) when a launch file's ``insecure`` is false and a drone of ``names`` has no key."""
    if insecure is not False:
        return
    missing = [name for name in names if not fleet.key_file_of(fleet.drone(name))]
    if missing:
        raise ValueError(NO_KEY % ', '.join(missing))


def _params(args):
    fleet = load_fleet(args.fleet, files_for=GCS if args.role in launch.GCS_SIDE_ROLES else (args.name or ALL))
    values = launch.node_parameters(fleet, args.role, args.name, args.network)
    if args.role in launch.SIGNED_ROLES:
        _require_keys(fleet, [args.name] if args.name else fleet.names, args.insecure)
    text = yaml.safe_dump(values, sort_keys=False, default_flow_style=False) if values else '{}\n'
    if args.out:
        _write(args.out, '# %s of %s, written by pegasus_fleet.py params from %s\n%s' % (
            args.role, args.name or 'the GCS', args.fleet, text))
        print(os.path.abspath(args.out))  # a launch file's <param command=...> keeps it
    else:
        sys.stdout.write(text)
    return 0


def _write(path, text):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    atomic_write(path, text)


def _launch(args):
    fleet = load_fleet(args.fleet, files_for=GCS if args.kind.startswith('image_clients') else ALL)
    if args.kind in ('image_clients', 'image_clients_host', 'sim_host'):
        _require_keys(fleet, fleet.names, args.insecure)
    _write(args.out, launch_files.launch_file(fleet, args.kind, args.network))
    print(os.path.abspath(args.out))  # a launch file's <param command=...> keeps it
    return 0


def _mesh(args):
    fleet = load_fleet(args.fleet, files_for=GCS)
    files = mesh.mesh_files(fleet, source=args.fleet)
    os.makedirs(args.out, exist_ok=True)
    for name in sorted(files):
        path = os.path.join(args.out, name)
        atomic_write(path, files[name])
        if name.endswith('.sh'):
            os.chmod(path, 0o755)
        print('wrote %s' % path)
    return 0


def _sim(args):
    origin = list(args.origin) if args.origin else list(THESIS_ORIGIN)
    for i, value in enumerate((args.latitude, args.longitude, args.altitude)):
        if value is not None:
            origin[i] = value
    kwargs = {'address': args.address, 'origin': tuple(origin), 'network': args.network,
              'key_file': args.key_file or None}
    for name in ('flight_height', 'calibration_size', 'mesh_range', 'movement'):
        if getattr(args, name) is not None:
            kwargs[name] = getattr(args, name)
    fleet = sim_fleet(args.count, **kwargs)
    text = fleet_yaml(fleet, comment='The simulated mission\'s fleet: %d drones (pegasus_fleet.py sim %d%s).'
                      % (args.count, args.count, ', network ns3' if args.network == 'ns3' else ''))
    if args.out:
        _write(args.out, text)
        print('wrote %s' % args.out)
    else:
        sys.stdout.write(text)
    return 0


def _insecure(text):
    """A launch file's ``insecure`` argument: true or false."""
    value = text.strip().lower()
    if value not in ('true', 'false', '1', '0'):
        raise argparse.ArgumentTypeError('true or false, got %r' % text)
    return value in ('true', '1')


def _optional(kind):
    """An argparse type for an option a launch file may pass empty (``--mesh-range=``: the default)."""
    def convert(text):
        if text.strip() == '':
            return None
        try:
            return kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError('%s expected, got %r' % (kind.__name__, text))
    convert.__name__ = kind.__name__
    return convert


def _origin(text):
    try:
        values = [float(v) for v in text.split(',')]
    except ValueError:
        raise argparse.ArgumentTypeError('LAT,LON,ALT in degrees and metres, got %r' % text)
    if len(values) != 3:
        raise argparse.ArgumentTypeError('LAT,LON,ALT in degrees and metres, got %r' % text)
    return values


def _count(text):
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError('a positive number of drones, got %r' % text)
    return value


def parser():
    p = argparse.ArgumentParser(prog='pegasus_fleet.py', description='Check a fleet file and what comes from it.')
    commands = p.add_subparsers(dest='command', metavar='COMMAND')
    commands.required = True
    check = commands.add_parser('check', help='check a fleet file and print what would be started')
    check.add_argument('fleet')
    check.add_argument('--for', dest='files_for', default=ALL, metavar='gcs|NAME',
                       help='check only the files this computer holds: the GCS\'s or one drone\'s (default: all)')
    check.set_defaults(run=_check)
    params = commands.add_parser('params', help='one node\'s private parameters as YAML, for a launch file')
    params.add_argument('fleet')
    params.add_argument('role', choices=launch.ROLES)
    params.add_argument('name', nargs='?', help='the drone (drone roles and image_subscriber)')
    params.add_argument('--network', choices=launch.NETWORKS, default='direct',
                        help='ns3: the GCS reaches the drones through the mesh emulator (default direct)')
    params.add_argument('--insecure', type=_insecure, metavar='true|false',
                        help='a launch file\'s insecure argument: false refuses a drone without a signing key')
    params.add_argument('--out', help='write the YAML to this file (for <rosparam command="load">) and print its '
                                      'path')
    params.set_defaults(run=_params)
    written = commands.add_parser('launch', help='write a per-drone launch file (image clients, drones, the '
                                                 'simulated drones in one process) and print its path')
    written.add_argument('fleet')
    written.add_argument('kind', choices=launch_files.KINDS)
    written.add_argument('--out', required=True, help='the launch file to write')
    written.add_argument('--network', choices=launch.NETWORKS, default='direct',
                         help='ns3: the image clients ask through the mesh emulator (default direct)')
    written.add_argument('--insecure', type=_insecure, metavar='true|false',
                         help='a launch file\'s insecure argument: false refuses a drone without a signing key')
    written.set_defaults(run=_launch)
    net = commands.add_parser('mesh', help='write each router\'s olsrd configuration (OpenWrt UCI) and routes')
    net.add_argument('fleet')
    net.add_argument('--out', required=True, help='output folder')
    net.set_defaults(run=_mesh)
    sim = commands.add_parser('sim', help='write the simulated mission\'s fleet file for COUNT drones')
    sim.add_argument('count', type=_count)
    sim.add_argument('--out', help='file to write (default: standard output)')
    sim.add_argument('--address', default='127.0.0.1', help='the address of every node (default 127.0.0.1)')
    sim.add_argument('--origin', type=_origin, help='LAT,LON,ALT (default: the thesis\' origin)')
    sim.add_argument('--network', choices=launch.NETWORKS, default='direct',
                     help='ns3: the thesis\' simulation ports (commander 4444+i, controller 6444+i), for the mesh '
                          'emulator (default direct: the original\'s ports on one machine)')
    # each may be given empty (a launch file's unset argument): the default
    for flag, kind, text in (('--latitude', float, 'the origin\'s latitude (overrides --origin\'s)'),
                             ('--longitude', float, 'the origin\'s longitude'),
                             ('--altitude', float, 'the origin\'s altitude, m above mean sea level'),
                             ('--flight-height', float, 'drone 0\'s flight height, m (default 30)'),
                             ('--calibration-size', float, 'the calibration square, m (default 5)'),
                             ('--mesh-range', float, 'the mesh range, m (default 40)'),
                             ('--movement', str, 'strafe or towards (default strafe)'),
                             ('--key-file', str, 'the fleet\'s signing key file (default none)')):
        sim.add_argument(flag, type=_optional(kind), help=text)
    sim.set_defaults(run=_sim)
    return p


def main(argv=None):
    """Entry point of scripts/pegasus_fleet.py: exits with run()'s status."""
    sys.exit(run(argv))


def run(argv=None):
    """Run the command line ``argv``; returns the exit status (argparse exits 2 on bad arguments)."""
    args = parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return args.run(args)
    except FleetError as exc:
        print(str(exc), file=sys.stderr)
    except (ValueError, OSError, mesh.MeshError) as exc:
        print('pegasus_fleet.py %s: %s' % (args.command, exc), file=sys.stderr)
    return 2
