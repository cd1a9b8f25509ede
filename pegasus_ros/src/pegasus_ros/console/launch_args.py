"""The arguments of ``./pegasus mission``, checked before anything starts.

The arguments a user may give are the launch file's own ``<arg name=... default=...>`` (an ``<arg value=...>``
is computed by the file, not set from outside) plus the runner's own (``verbose``). Each ``name:=value`` is
checked by the rule of its name in :data:`RULES` (arguments without a rule pass as given, as roslaunch would
take them); an unknown name, a malformed argument, a value a rule refuses: :class:`ArgumentError` naming the
argument and why. No ROS import (reading a region file uses pyproj, as the planner does).
"""
import collections
import math
import os
import re
import xml.etree.ElementTree as ET

from pegasus_ros.planning.files import read_region
from pegasus_ros.planning.geometry import PlanningError, validate_polygon

LaunchArg = collections.namedtuple('LaunchArg', 'name default doc')
#: Arguments of the runner itself (tools/mission.sh), not passed to roslaunch.
RUNNER_ARGS = collections.OrderedDict([
    ('verbose', LaunchArg('verbose', 'false', "true: roslaunch's and every node's output on the screen, no console")),
])
THESIS_ORIGIN = (14.081104, 100.612743, 7.0)
ARGUMENT = re.compile(r'^([A-Za-z][A-Za-z0-9_]*):=(.*)$', re.S)


class ArgumentError(ValueError):
    """A refused argument; the message names it and says why."""


def launch_args(path):
    """{name: LaunchArg} of the launch file's top-level arguments a user may set, in file order."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ArgumentError('cannot read the launch file %s: %s' % (path, exc))
    args = collections.OrderedDict()
    for element in root.findall('arg'):
        name = element.get('name')
        if name and element.get('value') is None:
            args[name] = LaunchArg(name, element.get('default'), element.get('doc') or '')
    return args


# -- rules ---------------------------------------------------------------------------------------------------
def _number(name, text, positive=False, minimum=None, maximum=None):
    try:
        value = float(text)
    except ValueError:
        raise ArgumentError('%s:=%s is not a number' % (name, text))
    if not math.isfinite(value):
        raise ArgumentError('%s:=%s is not a finite number' % (name, text))
    if positive and value <= 0:
        raise ArgumentError('%s:=%s must be positive' % (name, text))
    if minimum is not None and value < minimum or maximum is not None and value > maximum:
        raise ArgumentError('%s:=%s must be within %g..%g' % (name, text, minimum, maximum))
    return value


def positive_number(name, text, args, declared):
    if text != '':
        _number(name, text, positive=True)


def latitude(name, text, args, declared):
    if text != '':
        _number(name, text, minimum=-90, maximum=90)


def longitude(name, text, args, declared):
    if text != '':
        _number(name, text, minimum=-180, maximum=180)


def altitude(name, text, args, declared):
    if text != '':
        _number(name, text, minimum=-1000, maximum=10000)


def boolean(name, text, args, declared):
    if text.lower() not in ('true', 'false', '1', '0'):
        raise ArgumentError('%s:=%s must be true or false' % (name, text))


def display(name, text, args, declared):
    """A boolean; true needs an X display (rviz opens on it)."""
    boolean(name, text, args, declared)
    if text.lower() in ('true', '1') and not os.environ.get('DISPLAY'):
        raise ArgumentError('%s:=%s opens rviz, which needs a display: DISPLAY is not set (run it in a desktop '
                            'session, or under xvfb-run)' % (name, text))


def drone_count(name, text, args, declared):
    """A whole number from 1 to the bound the launch file's doc gives ("at most N"), if it gives one."""
    if not re.match(r'^\s*\d+\s*$', text):
        raise ArgumentError('%s:=%s must be a whole number of drones' % (name, text))
    count = int(text)
    match = re.search(r'at most (\d+)', declared[name].doc if name in declared else '')
    limit = int(match.group(1)) if match else None
    if count < 1 or (limit is not None and count > limit):
        raise ArgumentError('%s:=%s must be from 1 to %s' % (name, text, limit if limit is not None else 'any'))


def priority(name, text, args, declared):
    """A real-time priority: 0 (none) or 1..99 (SCHED_RR)."""
    if not re.match(r'^\s*\d+\s*$', text) or int(text) > 99:
        raise ArgumentError('%s:=%s must be a whole number from 0 (none) to 99' % (name, text))


def choice(*allowed):
    def check(name, text, args, declared):
        if text not in allowed:
            raise ArgumentError('%s:=%s must be one of %s' % (name, text, ', '.join(a or "''" for a in allowed)))
    return check


def network(name, text, args, declared):
    choice('direct', 'ns3')(name, text, args, declared)
    if text == 'ns3':
        from pegasus_ros.network.emulator import ns3_available
        if not ns3_available():
            raise ArgumentError('%s:=ns3 needs the ns3 package (pip install ns3): use network:=direct' % name)


def existing_file(name, text, args, declared):
    if text == '':
        return
    if not os.path.isfile(text):
        raise ArgumentError('%s:=%s: no such file' % (name, text))
    if not os.access(text, os.R_OK):
        raise ArgumentError('%s:=%s: not readable' % (name, text))


def region_file(name, text, args, declared):
    """A readable region file the planner accepts (its polygon valid), the origin from the origin arguments."""
    existing_file(name, text, args, declared)
    if text == '':
        raise ArgumentError('%s:= must name a region file' % name)
    origin = list(THESIS_ORIGIN)
    for k, key in enumerate(('origin_latitude', 'origin_longitude', 'origin_altitude')):
        if args.get(key):
            origin[k] = float(args[key])
    try:
        validate_polygon(read_region(text, tuple(origin)).polygon)
    except PlanningError as exc:
        raise ArgumentError('%s:=%s: %s' % (name, text, exc))


def writable_directory(name, text, args, declared):
    """A directory that exists and is writable, or that can be made (its nearest existing parent writable)."""
    path = os.path.abspath(os.path.expanduser(text))
    probe = path
    while not os.path.exists(probe):
        parent = os.path.dirname(probe)
        if parent == probe:
            break
        probe = parent
    if not os.path.isdir(probe):
        raise ArgumentError('%s:=%s: %s is not a directory' % (name, text, probe))
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ArgumentError('%s:=%s: %s is not writable' % (name, text, probe))


#: The rule of each argument, by name (arguments of other launch files with these names get the same rules).
RULES = {
    'count': drone_count,
    'region_file': region_file,
    'output_dir': writable_directory,
    'image_dir': writable_directory,
    'origin_latitude': latitude,
    'origin_longitude': longitude,
    'origin_altitude': altitude,
    'agents_hover_height': positive_number,
    'calibration_size': positive_number,
    'mesh_distance': positive_number,
    'mission_timeout': positive_number,
    'movement': choice('', 'strafe', 'towards'),
    'output': choice('log', 'screen'),
    'network': network,
    'verbose': boolean,
    'record': boolean,
    'gui': display,
    'live_map': boolean,
    'insecure': boolean,
    'sim_host': boolean,
    'image_host': boolean,
    'realtime_priority': priority,
    'key_file': existing_file,
    'fleet_file': existing_file,
}
#: Checked first: the rules of others read them (region_file reads the origin).
FIRST = ('origin_latitude', 'origin_longitude', 'origin_altitude')


def check_args(argv, declared, runner_args=RUNNER_ARGS):
    """{name: value} of the ``name:=value`` strings in ``argv``, every one checked; :class:`ArgumentError`
    for the first wrong one. ``declared``: the launch file's :func:`launch_args`."""
    known = collections.OrderedDict(declared)
    known.update(runner_args)
    values = collections.OrderedDict()
    for text in argv:
        match = ARGUMENT.match(text)
        if not match:
            raise ArgumentError('%r is not an argument: give name:=value (known: %s)' % (text, ', '.join(known)))
        name, value = match.group(1), match.group(2)
        if name not in known:
            raise ArgumentError('unknown argument %s (known: %s)' % (name, ', '.join(known)))
        if name in values:
            raise ArgumentError('%s is given twice' % name)
        if '\n' in value:
            raise ArgumentError('%s: a value on several lines' % name)
        values[name] = value
    order = [n for n in FIRST if n in values] + [n for n in values if n not in FIRST]
    for name in order:
        rule = RULES.get(name)
        if rule is not None:
            rule(name, values[name], values, known)
    return values


def effective(values, declared, name):
    """The value ``name`` takes: given, else the launch file's default (None when neither)."""
    if name in values:
        return values[name]
    arg = declared.get(name)
    return None if arg is None else arg.default
