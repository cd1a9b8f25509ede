"""The plan's figures before flying (as QGroundControl's Survey shows them): area, images, distances, flight
time and battery per drone, ground sampling distance and the overlaps achieved, and the mesh links the plan
needs. Pure Python: computed from the paths the planner published and :class:`FlightModel`.

Flight time follows what pegasus_controller flies (doc/motion-control.md), stage by stage, every stage in
lockstep (the fleet moves on when the slowest drone is done):

- take-off: climb to ``hover_height + altitude_step * i`` at ``climb_speed``;
- calibration: the square of side ``calibration_size`` (four legs, ``calibration_dwell`` at each corner);
- pre-run: from the take-off point to the map origin (the controller's PRE_RUN);
- survey: at lockstep index k every drone with a k-th pose flies there; a pose not imaged by that drone yet
  adds ``image_time`` (settle + transfer); the index ends when the slowest drone is done;
- return: home at ``horizontal_speed`` and down at ``descent_speed``.

Per agent: ``path_length_m`` from the take-off point through the map origin and every pose back home,
``distance_m`` that plus the calibration square, ``return_length_m``/``return_time_s`` the way home from the
last pose (which the report leaves out when it compares with the flown track: the heartbeat, and so the track,
stops at the end of the mission).

Each command adds ``command_time``: the controller sees it completed in the next 1 Hz heartbeat reply. A drone
whose path ends early hovers as a relay until the survey is over, so its flight time includes the whole survey.
"""
import collections
import dataclasses
import math
from typing import List, Optional

from shapely.geometry import Polygon

from ..mission_defaults import ALTITUDE_STEP, CALIBRATION_DWELL, CALIBRATION_SIZE
from .geometry import PlanningError
from .model import MeshRule, lockstep_positions

#: A drone flying more than this fraction of its endurance gets a warning.
BATTERY_WARNING_FRACTION = 0.8


@dataclasses.dataclass
class FlightModel:
    """How the drones fly, for the plan's flight times (the planner's ``~`` parameters of the same names).

    Speeds in m/s (the simulated PX4's limits: MPC_XY_VEL_MAX 5, MPC_Z_VEL_MAX_UP 3, a descent between
    MPC_Z_VEL_MAX_DN 1.5 and MPC_LAND_SPEED 0.7), times in s. ``calibration_size``, ``calibration_dwell`` and
    ``altitude_step`` are pegasus_controller's parameters (one default for both). ``takeoff_positions``:
    [x, y] in pegasus_map per agent, in the order of ``agents`` (empty: every drone at the control station).
    ``stats_camera_file``: a camera_calibration YAML for the ground sampling distance and the overlaps when the
    planner's ``camera_file`` is not set (the grid then stays ``grid_size``). ``endurance_s``: flight time on a
    full battery (the simulated drone's hover endurance).
    """
    horizontal_speed: float = 5.0
    climb_speed: float = 3.0
    descent_speed: float = 1.0
    image_time: float = 3.0
    command_time: float = 1.0
    calibration_size: float = CALIBRATION_SIZE
    calibration_dwell: float = CALIBRATION_DWELL
    altitude_step: float = ALTITUDE_STEP
    endurance_s: float = 1200.0
    takeoff_positions: List[List[float]] = dataclasses.field(default_factory=list)
    stats_camera_file: Optional[str] = None

    def validated(self):
        """A copy with checked values; :class:`PlanningError` naming the parameter otherwise."""
        model = dataclasses.replace(self)
        for name, positive in (('horizontal_speed', True), ('climb_speed', True), ('descent_speed', True),
                               ('endurance_s', True), ('image_time', False), ('command_time', False),
                               ('calibration_size', False), ('calibration_dwell', False),
                               ('altitude_step', False)):
            value = getattr(model, name)
            try:
                if isinstance(value, bool):
                    raise TypeError
                value = float(value)
            except (TypeError, ValueError):
                raise PlanningError('%s must be a number, got %r' % (name, getattr(model, name)))
            if not math.isfinite(value) or value < 0 or (positive and value == 0):
                raise PlanningError('%s must be a %s number, got %r'
                                    % (name, 'positive' if positive else 'non-negative', value))
            setattr(model, name, value)
        positions = model.takeoff_positions or []
        if isinstance(positions, str):
            import yaml
            try:
                positions = yaml.safe_load(positions) or []
            except yaml.YAMLError as exc:
                raise PlanningError('takeoff_positions is not YAML: %s' % exc)
        try:
            if any(len(p) != 2 for p in positions):
                raise ValueError
            model.takeoff_positions = [[float(p[0]), float(p[1])] for p in positions]
        except (TypeError, ValueError, IndexError, KeyError):
            raise PlanningError('takeoff_positions must be a list of [x, y], got %r' % (model.takeoff_positions,))
        if not all(math.isfinite(v) for p in model.takeoff_positions for v in p):
            raise PlanningError('takeoff_positions must be finite')
        if model.stats_camera_file in ('',):
            model.stats_camera_file = None
        return model


def _distance(a, b):
    return math.hypot(b[0] - a[0], b[1] - a[1])


def _length(points):
    return sum(_distance(a, b) for a, b in zip(points, points[1:]))


def _distinct(poses):
    """How many distinct (x, y) the poses visit (to the millimetre): the images a drone takes."""
    return len({(round(p[0], 3), round(p[1], 3)) for p in poses})


def camera_figures(camera_file, hover_height, grid_size):
    """(gsd cm/px, front overlap %, side overlap %, footprint [x, y] m) of a nadir camera at ``hover_height``
    over a ``grid_size`` grid (landscape, QGroundControl's convention: the image height along track). A negative
    overlap is a gap between neighbouring images."""
    from pegasus_uav_ros.camera import CalibrationError, footprint, ground_sampling_distance, load_calibration
    try:
        calibration = load_calibration(camera_file)
        across, along = footprint(calibration, hover_height)
        gsd = max(ground_sampling_distance(calibration, hover_height))
    except (CalibrationError, ValueError) as exc:
        raise PlanningError('camera figures: %s' % exc)
    front = 100.0 * (1.0 - grid_size / along)
    side = 100.0 * (1.0 - grid_size / across)
    return gsd, front, side, [across, along]


def mesh_links(paths, rule):
    """(longest station link, longest link between drones) the mesh rule needs over the lockstep plan, m.

    At each index: ``connected``, the longest station and drone-to-drone edges of the minimum spanning tree of
    station and drones (the tree minimises the longest link any connection needs); ``pairwise``, the drone
    nearest the station and the farthest pair; ``original``, the drone nearest the station (no drone-to-drone
    link is needed: None). One drone: None between drones.
    """
    worst_station, worst_pair = 0.0, None
    for frame in lockstep_positions(paths):
        points = [(float(p[0]), float(p[1]), float(p[2]) if len(p) > 2 else rule.height) for p in frame]
        station = [rule.station_distance(*p) for p in points]
        n = len(points)
        if rule.mode == 'connected':
            pair = _spanning_tree_links(points, station)
            worst_station = max(worst_station, pair[0])
            if pair[1] is not None:
                worst_pair = pair[1] if worst_pair is None else max(worst_pair, pair[1])
            continue
        worst_station = max(worst_station, min(station))
        if rule.mode == 'pairwise' and n > 1:
            longest = max(math.dist(points[a], points[b]) for a in range(n) for b in range(a + 1, n))
            worst_pair = longest if worst_pair is None else max(worst_pair, longest)
    return worst_station, worst_pair


def _spanning_tree_links(points, station):
    """Prim's tree over the station (node -1) and the drones: (longest station edge, longest drone edge)."""
    n = len(points)
    best = {a: (station[a], -1) for a in range(n)}  # cheapest link into the tree and where from
    longest_station, longest_pair = 0.0, None
    while best:
        a = min(best, key=lambda k: best[k][0])
        length, source = best.pop(a)
        if source < 0:
            longest_station = max(longest_station, length)
        else:
            longest_pair = length if longest_pair is None else max(longest_pair, length)
        for b in best:
            d = math.dist(points[a], points[b])
            if d < best[b][0]:
                best[b] = (d, a)
    return longest_station, longest_pair


def plan_stats(polygon, result, config, flight=None):
    """The figures of ``result`` (a :class:`~pegasus_ros.planning.planner.PlanResult` for ``polygon`` with the
    validated :class:`~pegasus_ros.planning.config.PlannerConfig` ``config``), as a JSON-able ordered dict."""
    flight = (flight or FlightModel()).validated()
    agents = [a for a in config.agents if a in result.paths] + [a for a in result.paths if a not in config.agents]
    paths = collections.OrderedDict((a, [tuple(map(float, p)) for p in result.paths[a]]) for a in agents)
    if flight.takeoff_positions and len(flight.takeoff_positions) != len(agents):
        raise PlanningError('takeoff_positions has %d entries for %d agents'
                            % (len(flight.takeoff_positions), len(agents)))
    station = tuple(config.control_station_position)
    homes = {a: tuple(flight.takeoff_positions[i]) if flight.takeoff_positions else station
             for i, a in enumerate(agents)}
    hover = float(config.agents_hover_height)
    origin = (0.0, 0.0)
    v, command = flight.horizontal_speed, flight.command_time

    heights = {a: hover + flight.altitude_step * i for i, a in enumerate(agents)}
    take_off = max([heights[a] / flight.climb_speed + command for a in agents] + [0.0])
    square = flight.calibration_size
    calibration = 4.0 * (square / v + command + flight.calibration_dwell)
    pre_run = max([_distance(homes[a], origin) / v + command for a in agents] + [0.0])
    survey = 0.0
    seen = {a: set() for a in agents}
    previous = {a: origin for a in agents}
    steps = max([len(p) for p in paths.values()] + [0])
    for k in range(steps):
        slowest = 0.0
        for a in agents:
            if k >= len(paths[a]):
                continue
            pose = paths[a][k]
            seconds = _distance(previous[a], pose) / v + command
            key = (round(pose[0], 3), round(pose[1], 3))
            if key not in seen[a]:
                seen[a].add(key)
                seconds += flight.image_time
            previous[a] = pose
            slowest = max(slowest, seconds)
        survey += slowest
    in_air = take_off + calibration + pre_run + survey

    warnings = []
    per_agent = collections.OrderedDict()
    for a in agents:
        poses = paths[a]
        route = [homes[a], origin] + [p[:2] for p in poses] + [homes[a]]
        path_length = _length(route)
        back = _distance(poses[-1] if poses else origin, homes[a])
        return_time = back / v + heights[a] / flight.descent_speed + command
        flight_time = in_air + return_time
        fraction = flight_time / flight.endurance_s
        per_agent[a] = collections.OrderedDict([
            ('poses', len(poses)),
            ('images', _distinct(poses)),
            ('survey_length_m', _length([p[:2] for p in poses])),
            ('path_length_m', path_length),
            ('distance_m', path_length + 4.0 * square),
            ('return_length_m', back),
            ('flight_time_s', flight_time),
            ('return_time_s', return_time),
            ('battery_fraction', fraction),
            ('height_m', heights[a]),
            ('takeoff_position', list(homes[a])),
        ])
        if fraction > BATTERY_WARNING_FRACTION:
            warnings.append('%s: flight time %.1f min is %.0f %% of the endurance (%.1f min)%s'
                            % (a, flight_time / 60.0, 100.0 * fraction, flight.endurance_s / 60.0,
                               ': it cannot fly this plan' if fraction > 1.0 else ''))

    camera_file = config.camera_file or flight.stats_camera_file
    gsd = front = side = footprint = None
    if camera_file and hover > 0:
        gsd, front, side, footprint = camera_figures(camera_file, hover, float(result.grid_size))
        if min(front, side) < 0:
            warnings.append('the images do not overlap (front %.0f %%, side %.0f %%): gaps between viewpoints'
                            % (front, side))
    if result.unreachable:
        warnings.append('%d viewpoints cannot be reached within mesh range' % len(result.unreachable))
    left = len(result.uncovered) - len(result.unreachable)
    if left > 0:
        warnings.append('%d reachable viewpoints left uncovered' % left)

    rule = MeshRule(config)
    station_link, pair_link = mesh_links(paths, rule) if steps else (None, None)
    stats = collections.OrderedDict([
        ('area_m2', float(Polygon(polygon).area)),
        ('viewpoints', len(result.viewpoints)),
        ('uncovered', len(result.uncovered)),
        ('unreachable', len(result.unreachable)),
        ('images_expected', sum(entry['images'] for entry in per_agent.values())),
        ('grid_size_m', float(result.grid_size)),
        ('hover_height_m', hover),
        ('camera_file', camera_file),
        ('ground_sampling_distance_cm', gsd),
        ('footprint_m', footprint),
        ('front_overlap', front),
        ('side_overlap', side),
        ('mesh_constraint', config.mesh_constraint),
        ('mesh_distance_m', float(config.mesh_distance)),
        ('transition_check', result.stats.get('transition_check', config.transition_check)),
        ('max_station_distance_m', station_link),
        ('max_inter_agent_distance_m', pair_link),
        ('steps', steps),
        ('total_poses', sum(len(p) for p in paths.values())),
        ('total_path_length_m', sum(entry['path_length_m'] for entry in per_agent.values())),
        ('calibration_length_m', 4.0 * square),
        ('mission_time_s', max([entry['flight_time_s'] for entry in per_agent.values()] + [0.0])),
        ('stage_times_s', collections.OrderedDict([('take_off', take_off), ('calibration', calibration),
                                                   ('pre_run', pre_run), ('survey', survey)])),
        ('endurance_s', flight.endurance_s),
        ('algorithm', config.algorithm),
        ('memory_estimate_mb', result.stats.get('memory_estimate_mb')),
        ('planning_time_s', result.stats.get('planning_time_s')),
        ('agents', per_agent),
        ('warnings', warnings),
    ])
    return stats


def stats_lines(stats):
    """The figures as a few lines of text (the planner CLI, the mission console, the planner's log)."""
    def number(value, fmt, unit=''):
        return '-' if value is None else (fmt % value) + unit

    lines = ['area %s, %d viewpoints on a %s grid at %s, %d images expected'
             % (number(stats['area_m2'], '%.0f', ' m²'), stats['viewpoints'], number(stats['grid_size_m'], '%g', ' m'),
                number(stats['hover_height_m'], '%g', ' m'), stats['images_expected'])]
    if stats.get('ground_sampling_distance_cm') is not None:
        lines.append('camera: %s/px, overlap front %s, side %s'
                     % (number(stats['ground_sampling_distance_cm'], '%.1f', ' cm'),
                        number(stats['front_overlap'], '%.0f', ' %'), number(stats['side_overlap'], '%.0f', ' %')))
    lines.append('mesh %s: range %s; links needed: station %s, between drones %s'
                 % (stats['mesh_constraint'], number(stats['mesh_distance_m'], '%g', ' m'),
                    number(stats['max_station_distance_m'], '%.1f', ' m'),
                    number(stats['max_inter_agent_distance_m'], '%.1f', ' m')))
    for name, agent in stats['agents'].items():
        lines.append('%s: %d poses, %d images, %s, flight %s, battery %s'
                     % (name, agent['poses'], agent['images'], number(agent['path_length_m'], '%.0f', ' m'),
                        _duration(agent['flight_time_s']), number(100.0 * agent['battery_fraction'], '%.0f', ' %')))
    if stats['uncovered'] or stats['unreachable']:
        lines.append('%d viewpoints uncovered (%d unreachable within mesh range)'
                     % (stats['uncovered'], stats['unreachable']))
    lines.extend('warning: ' + text for text in stats['warnings'])
    return lines


def _duration(seconds):
    if seconds is None:
        return '-'
    seconds = int(round(seconds))
    return '%d:%02d min' % (seconds // 60, seconds % 60) if seconds >= 60 else '%d s' % seconds
