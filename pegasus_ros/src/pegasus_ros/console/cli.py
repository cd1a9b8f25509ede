"""The console's commands for tools/mission.sh::

    python3 -m pegasus_ros.console.cli check LAUNCH_FILE --output DIR --shell FILE -- [name:=value ...]
    python3 -m pegasus_ros.console.cli follow LOG_FILE --pid PID [--label map]

``check``: the arguments of ``./pegasus mission`` before anything starts (everything after ``--`` is the
user's).
Checks every argument against the launch file's own ``<arg>`` list (:mod:`pegasus_ros.console.launch_args`);
a wrong one ends with ``pegasus mission: <argument>: <why>`` on stderr and exit status 2. Otherwise it writes
``FILE``, shell assignments for mission.sh to source (``PEGASUS_OUT``, ``PEGASUS_VERBOSE``, ``PEGASUS_NETWORK``,
``PEGASUS_ORIGIN`` (LAT,LON,ALT), ``PEGASUS_LIVE_MAP`` (true or false: the launch file's ``live_map``),
``PEGASUS_ARGS``: the roslaunch arguments), and prints the banner: the real region, drone count and network.

``follow``: while process PID runs, a live line with the latest progress that a command writing tqdm bars (the
map builder) has logged in LOG_FILE: its stage, count and the time so far (redrawn on a terminal, a plain line
every 30 s elsewhere).
"""
import argparse
import os
import re
import shlex
import sys
import time

from pegasus_uav_ros.atomic_file import atomic_write

from .launch_args import THESIS_ORIGIN, ArgumentError, check_args, effective, launch_args


def resolve(text):
    """``$(find pkg)`` in a launch file default, resolved with rospkg (None for other substitutions)."""
    if text is None:
        return None

    def find(match):
        import rospkg
        try:
            return rospkg.RosPack().get_path(match.group(1))
        except rospkg.ResourceNotFound:
            return match.group(0)
    text = re.sub(r'\$\(find ([\w-]+)\)', find, text)
    return None if '$(' in text else text


def banner(values, declared, network, out_dir):
    """The mission in one line, as it will run."""
    count = effective(values, declared, 'count') or '?'
    region = resolve(effective(values, declared, 'region_file')) or '?'
    where = region
    try:
        from pegasus_ros.planning.files import read_region
        origin = list(THESIS_ORIGIN)
        for k, key in enumerate(('origin_latitude', 'origin_longitude', 'origin_altitude')):
            if values.get(key):
                origin[k] = float(values[key])
        polygon = read_region(region, tuple(origin)).polygon
        xs, ys = [p[0] for p in polygon], [p[1] for p in polygon]
        from shapely.geometry import Polygon
        where = '%s (%d vertices, %.0f x %.0f m, %.0f m²)' % (
            os.path.relpath(region) if not os.path.relpath(region).startswith('..') else region,
            len(polygon), max(xs) - min(xs), max(ys) - min(ys), Polygon(polygon).area)
    except Exception:  # the banner names the file anyway; the mission runner reports a region it cannot use
        pass
    mesh = 'the mesh emulated with ns-3' if network == 'ns3' else 'UDP straight between the nodes, no mesh emulation'
    return ('Pegasus mission: %s simulated drone%s over %s; network %s (%s); outputs in %s'
            % (count, '' if str(count) == '1' else 's', where, network, mesh, out_dir))


def check(argv):
    parser = argparse.ArgumentParser(prog='pegasus_ros.console.cli check')
    parser.add_argument('launch')
    parser.add_argument('--output', required=True, help='output folder unless output_dir:= is given')
    parser.add_argument('--shell', required=True, help='file for the shell assignments')
    given = argv[argv.index('--') + 1:] if '--' in argv else []
    options = parser.parse_args(argv[:argv.index('--')] if '--' in argv else argv)
    try:
        declared = launch_args(options.launch)
        values = check_args(given, declared)
    except ArgumentError as exc:
        print('pegasus mission: %s' % exc, file=sys.stderr)
        return 2
    notes = []
    if 'network' not in values and 'network' in declared:
        from pegasus_ros.network.emulator import ns3_available
        values['network'] = 'ns3' if ns3_available() else 'direct'
        if values['network'] == 'direct':
            notes.append('ns-3 is not installed (pip install ns3): UDP goes direct, no mesh emulation')
    out_dir = os.path.abspath(os.path.expanduser(values.pop('output_dir', options.output)))
    verbose = values.pop('verbose', 'false').lower() in ('true', '1')
    network = values.get('network', effective(values, declared, 'network') or 'direct')
    live_map = effective(values, declared, 'live_map') or 'false'
    origin = [values.get(key) or str(default) for key, default in zip(
        ('origin_latitude', 'origin_longitude', 'origin_altitude'), THESIS_ORIGIN)]
    lines = ['PEGASUS_OUT=%s' % shlex.quote(out_dir),
             'PEGASUS_ORIGIN=%s' % shlex.quote(','.join(origin)),
             'PEGASUS_VERBOSE=%s' % ('true' if verbose else 'false'),
             'PEGASUS_NETWORK=%s' % shlex.quote(network),
             'PEGASUS_LIVE_MAP=%s' % ('false' if live_map.lower() in ('false', '0') else 'true'),
             'PEGASUS_ARGS=(%s)' % ' '.join(shlex.quote('%s:=%s' % item) for item in values.items())]
    atomic_write(options.shell, '\n'.join(lines) + '\n')
    print(banner(values, declared, network, out_dir))
    for note in notes:
        print('note: %s' % note)
    return 0


TQDM = re.compile(r'^\s*(?P<name>[^:|]+):\s*(?:(?P<percent>\d+)%\|[^|]*\|\s*(?P<done>\d+)/(?P<total>\d+)|'
                  r'(?P<count>\d+)it)')


def progress_text(log_tail):
    """The latest progress in the tail of a log of tqdm bars (segments separated by carriage returns):
    ``features 11/21 (52 %)``; the last line as it is when it is no bar; '' for nothing."""
    parts = re.split(r'[\r\n]', log_tail)
    if len(parts) > 1:
        parts = parts[:-1]  # the last one may still be being written
    segments = [s.strip() for s in parts if s.strip()]
    if not segments:
        return ''
    match = TQDM.match(segments[-1])
    if not match:
        return segments[-1][:100]
    if match.group('total'):
        return '%s %s/%s (%s %%)' % (match.group('name').strip(), match.group('done'), match.group('total'),
                                     match.group('percent'))
    return match.group('name').strip()


def follow(argv):
    from .display import Display
    from .format import clock
    from .monitor import process_alive
    parser = argparse.ArgumentParser(prog='pegasus_ros.console.cli follow')
    parser.add_argument('log')
    parser.add_argument('--pid', type=int, required=True)
    parser.add_argument('--label', default='map')
    parser.add_argument('--interval', type=float, default=30.0, help='s between plain lines off a terminal')
    options = parser.parse_args(argv)
    display = Display(sys.stdout, plain_interval=options.interval)
    started = time.monotonic()
    try:
        while process_alive(options.pid):
            text = ''
            try:
                with open(options.log, 'rb') as stream:
                    stream.seek(max(0, os.path.getsize(options.log) - 4096))
                    text = progress_text(stream.read().decode('utf-8', 'replace'))
            except OSError:
                pass
            display.live(['  %s: %s (%s)' % (options.label, text or 'starting', clock(time.monotonic() - started))])
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    display.clear_live()
    return 0


COMMANDS = {'check': check, 'follow': follow}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in COMMANDS:
        print('usage: python3 -m pegasus_ros.console.cli %s ...' % '|'.join(COMMANDS), file=sys.stderr)
        return 2
    return COMMANDS[argv[0]](argv[1:])


if __name__ == '__main__':
    sys.exit(main())
