"""The operator's display as markers: a :class:`~pegasus_ros.station.fleet.FleetState` in, one
``visualization_msgs/MarkerArray`` out (genpy messages, no rospy).

Every array starts with DELETEALL and redraws everything, so a drone or a plan that went away leaves nothing
behind; each kind of thing is one marker (a LINE_LIST of all footprints, a LINE_STRIP per track), so an array
holds a few dozen markers whatever the length of the mission. Sizes follow the scene: ``unit`` is the extent of
the region, paths and drones over 40 (1.25 m for the thesis' 50 m square), times ``marker_scale``.
"""
import json
import math
import textwrap

from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from pegasus_ros.planning.stats import stats_lines

from .fleet import apply_transform, current_snr

#: each drone's own colour (its path, track, footprints, heading), as the planner's markers colour paths
AGENT_COLOURS = [(0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16),
                 (0.58, 0.4, 0.74), (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5)]
#: a drone's body by the controller's status (``held``: kept in place by the separation monitor)
STATUS_COLOURS = {
    'active': (0.2, 0.9, 0.2), 'held': (1.0, 0.65, 0.0), 'lost': (1.0, 0.1, 0.1), 'returned': (0.3, 0.6, 1.0),
    'done': (0.6, 0.8, 1.0), 'failed': (0.85, 0.2, 0.85), 'aborted': (0.6, 0.45, 0.75), None: (0.85, 0.85, 0.85),
    'stale': (0.45, 0.45, 0.45)}
REGION = (1.0, 1.0, 0.0)
VIEWPOINT, UNCOVERED = (0.2, 0.8, 1.0), (1.0, 0.0, 0.0)
MESH_RANGE = (0.35, 0.55, 1.0)
STATION = (0.95, 0.95, 0.95)
TEXT = (1.0, 1.0, 1.0)
NO_SIGNAL = (0.5, 0.5, 0.5)
MAX_TEXT_LINES = 40
LINE_WIDTH = 44  # characters: longer lines are wrapped (rviz centres every line of a text)


def colour(rgb, alpha=1.0):
    return ColorRGBA(rgb[0], rgb[1], rgb[2], alpha)


def agent_colour(index):
    return AGENT_COLOURS[index % len(AGENT_COLOURS)]


def snr_colour(snr, good, bad):
    """Red at ``bad`` dB and below, yellow half way, green at ``good`` dB and above; grey for NaN."""
    if snr is None or not math.isfinite(snr):
        return NO_SIGNAL
    t = min(1.0, max(0.0, (snr - bad) / (good - bad)))
    return (1.0, 2.0 * t, 0.0) if t < 0.5 else (2.0 - 2.0 * t, 1.0, 0.0)


def range_colour(distance, mesh_distance):
    """Without SNR: green well inside the mesh range, yellow near it, red beyond."""
    fraction = distance / mesh_distance
    return (0.2, 0.9, 0.2) if fraction <= 0.7 else (1.0, 0.85, 0.0) if fraction <= 1.0 else (1.0, 0.1, 0.1)


def _number(value):
    if isinstance(value, bool) or value is None:
        return str(value).lower()
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return '%d' % value if value == int(value) and abs(value) < 1e9 else '%.3g' % value if abs(value) < 0.1 \
            else '%.2f' % value if abs(value) < 100 else '%.1f' % value
    if isinstance(value, (list, tuple)):
        return '[%s]' % ', '.join(_number(v) for v in value[:6]) + (' ...' if len(value) > 6 else '')
    if isinstance(value, dict):
        return json.dumps(value, sort_keys=True)
    return str(value)


def _wrap(lines):
    """Lines of at most LINE_WIDTH characters; a wrapped line goes on indented."""
    out = []
    for line in lines:
        indent = ' ' * (len(line) - len(line.lstrip()) + 2)
        out += textwrap.wrap(line, LINE_WIDTH, subsequent_indent=indent, drop_whitespace=False) or ['']
    return [line.rstrip() for line in out]


def plan_lines(stats):
    """The plan figures: the planner's own summary (as the console and the planner CLI print it) when the stats
    are the planner's; otherwise, whatever keys they have, one line per top-level value, one line per agent."""
    if not stats:
        return []
    try:
        return _wrap(['plan'] + ['  ' + line for line in stats_lines(stats)])
    except (KeyError, TypeError, ValueError, AttributeError):
        pass
    lines = ['plan']
    for key, value in stats.items():
        if key == 'agents' and isinstance(value, dict):
            for name, figures in value.items():
                if isinstance(figures, dict):
                    lines.append('  %s: %s' % (name, ', '.join('%s %s' % (k, _number(v)) for k, v in figures.items())))
                else:
                    lines.append('  %s: %s' % (name, _number(figures)))
        else:
            lines.append('  %s: %s' % (key, _number(value)))
    return _wrap(lines)


def mission_lines(state):
    """The mission's state in a few lines."""
    if not state:
        return ['mission: no controller state yet']
    head = 'mission %s: %s' % (state.get('mission', '-'), state.get('state', '?'))
    if state.get('step') is not None and state.get('steps'):
        head += ', step %s/%s' % (state['step'], state['steps'])
    lines = [head]
    if state.get('reason'):
        lines.append('  %s' % state['reason'])
    for key in ('lost', 'held'):
        if state.get(key):
            lines.append('  %s: %s' % (key, ', '.join(str(n) for n in state[key])))
    report = state.get('report')
    if isinstance(report, dict) and report.get('result'):
        lines.append('  last report: %s%s' % (report['result'], ' (%s)' % report['reason'] if report.get('reason')
                                                else ''))
    return _wrap(lines)


def agent_label(view, stale_for, snr=None):
    """The drone's label: name and status; mode, armed, battery; path index, images, link SNR (ASCII: rviz's
    font has no other characters)."""
    entry = view.mission or {}
    status = view.status or 'no mission'
    if entry.get('held'):
        status = 'held (%s)' % ', '.join(entry['held'])
    first = '%s  %s' % (view.name, status)
    if stale_for is not None:
        first += ' (no pose for %.0f s)' % stale_for
    mode = view.mode or '?'
    armed = 'armed' if view.armed else 'disarmed' if view.armed is not None else ''
    battery = 'bat %.0f%%' % (100.0 * view.battery) if view.battery is not None else 'bat ?'
    second = '  '.join(p for p in (mode, armed, battery) if p)
    parts = []
    if entry.get('path_length'):
        parts.append('pose %s/%s' % (entry.get('path_index', 0), entry['path_length']))
    parts.append('img %d' % max(view.images, int(entry.get('images') or 0)))
    if snr is not None:
        parts.append('SNR %.1f dB' % snr if math.isfinite(snr) else 'SNR n/a')
    return '\n'.join([first, second, '  '.join(parts)])


class MarkerBuilder(object):
    """Builds the display's MarkerArray in ``config.frame_id`` (a :class:`~.config.DisplayConfig`)."""

    def __init__(self, config):
        self.config = config
        self.frame_id = config.frame_id
        self.marker_scale = config.marker_scale

    def _marker(self, array, ns, kind, rgb, scale, alpha=1.0, marker_id=0):
        m = Marker(ns=ns, id=marker_id, type=kind, action=Marker.ADD)
        m.header.frame_id = self.frame_id
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = scale
        m.color = colour(rgb, alpha)
        array.markers.append(m)
        return m

    def extent(self, fleet, now):
        """(x_min, y_min, x_max, y_max) of the region, paths, drones and the station."""
        sx, sy = self.config.control_station_position
        xs, ys = [sx], [sy]
        for x, y in fleet.region:
            xs.append(x)
            ys.append(y)
        for view in fleet.agents.values():
            for p in view.path:
                xs.append(p[0])
                ys.append(p[1])
            pose, _ = view.position(now, self.config.stale_after)
            if pose is not None:
                xs.append(pose.x)
                ys.append(pose.y)
        return min(xs), min(ys), max(xs), max(ys)

    def build(self, fleet, now):
        array = MarkerArray()
        clear = Marker(action=Marker.DELETEALL)
        clear.header.frame_id = self.frame_id
        clear.pose.orientation.w = 1.0
        array.markers.append(clear)
        x0, y0, x1, y1 = self.extent(fleet, now)
        unit = min(25.0, max(0.5, max(x1 - x0, y1 - y0, 20.0) / 40.0)) * self.marker_scale
        self.add_plan(array, fleet, unit)
        self.add_station(array, fleet, now, unit)
        positions = self.add_agents(array, fleet, now, unit)
        self.add_links(array, fleet, positions, now, unit)
        self.add_text(array, fleet, (x0, y0, x1, y1), unit)
        return array

    # -- the plan --------------------------------------------------------------------------------------------
    def add_plan(self, array, fleet, unit):
        if len(fleet.region) >= 3:
            outline = self._marker(array, 'region', Marker.LINE_STRIP, REGION, 0.25 * unit)
            outline.points = [Point(x=x, y=y, z=0.1) for x, y in fleet.region + fleet.region[:1]]
        if fleet.viewpoints:
            grid = self._marker(array, 'viewpoints', Marker.SPHERE_LIST, VIEWPOINT, 0.5 * unit, 0.8)
            grid.points = [Point(x=x, y=y, z=0.1) for x, y in fleet.viewpoints]
        if fleet.uncovered:
            missed = self._marker(array, 'uncovered', Marker.SPHERE_LIST, UNCOVERED, 0.9 * unit)
            missed.points = [Point(x=x, y=y, z=0.1) for x, y in fleet.uncovered]
        for view in fleet.agents.values():
            rgb = agent_colour(view.index)
            if len(view.path) >= 2:
                path = self._marker(array, 'path/' + view.name, Marker.LINE_STRIP, rgb, 0.3 * unit)
                path.points = [Point(x=x, y=y, z=z) for x, y, z in view.path]
            if view.path:
                poses = self._marker(array, 'poses/' + view.name, Marker.SPHERE_LIST, rgb, 0.45 * unit)
                poses.points = [Point(x=x, y=y, z=z) for x, y, z in view.path]
            transform = view.transform
            if len(view.calibration) >= 2 and transform is not None:
                square = self._marker(array, 'calibration/' + view.name, Marker.LINE_STRIP, rgb, 0.15 * unit, 0.8)
                square.points = [Point(x=x, y=y, z=z) for x, y, z in apply_transform(view.calibration, transform)]

    def add_station(self, array, fleet, now, unit):
        sx, sy = self.config.control_station_position
        station = self._marker(array, 'station', Marker.CUBE, STATION, 1.2 * unit)
        station.pose.position.x, station.pose.position.y, station.pose.position.z = sx, sy, 0.6 * unit
        label = self._marker(array, 'station', Marker.TEXT_VIEW_FACING, TEXT, 1.2 * unit, marker_id=1)
        label.pose.position.x, label.pose.position.y, label.pose.position.z = sx, sy - 2.0 * unit, 1.0
        label.text = 'GCS'
        snr = current_snr(fleet.station_snr, now, self.config.snr_hold)
        if snr is not None:
            label.text += ' SNR %.1f dB' % snr if math.isfinite(snr) else ' SNR n/a'
        radius = fleet.mesh_distance
        ring = self._marker(array, 'mesh_range', Marker.LINE_STRIP, MESH_RANGE, 0.12 * unit, 0.7)
        angles = [2.0 * math.pi * k / 72 for k in range(73)]
        ring.points = [Point(x=sx + radius * math.cos(a), y=sy + radius * math.sin(a), z=0.05) for a in angles]
        text = self._marker(array, 'mesh_range', Marker.TEXT_VIEW_FACING, MESH_RANGE, 1.2 * unit, marker_id=1)
        text.pose.position.x, text.pose.position.y, text.pose.position.z = sx, sy - radius - 1.0 * unit, 0.5
        text.text = 'mesh range %.0f m' % radius

    # -- the drones ------------------------------------------------------------------------------------------
    def add_agents(self, array, fleet, now, unit):
        """Tracks, footprints, bodies, headings and labels; returns {name: (x, y, z)} of the drones with a
        current position and not lost (for the links)."""
        positions = {}
        for view in fleet.agents.values():
            rgb = agent_colour(view.index)
            flown = view.track.drawn()
            if len(flown) >= 2:
                track = self._marker(array, 'track/' + view.name, Marker.LINE_STRIP, rgb, 0.12 * unit, 0.9)
                track.points = [Point(x=x, y=y, z=z) for x, y, z in flown]
            if view.footprints:
                edges = self._marker(array, 'footprints/' + view.name, Marker.LINE_LIST, rgb, 0.08 * unit, 0.85)
                fill = self._marker(array, 'footprints/' + view.name, Marker.TRIANGLE_LIST, rgb, 1.0, 0.1,
                                    marker_id=1)
                for corners in view.footprints:
                    ring = [Point(x=x, y=y, z=0.03) for x, y in corners]
                    for a, b in zip(ring, ring[1:] + ring[:1]):
                        edges.points.extend([a, b])
                    fill.points.extend([ring[0], ring[1], ring[2], ring[0], ring[2], ring[3]])
            pose, stale = view.position(now, self.config.stale_after)
            if pose is None:
                continue
            status = view.status
            if (view.mission or {}).get('held'):
                status = 'held'
            if stale and status not in ('lost', 'returned', 'done', 'failed', 'aborted'):
                status = 'stale'
            if not stale and status != 'lost':  # the controller hears nothing from a lost drone: no link
                positions[view.name] = (pose.x, pose.y, pose.z)
            body = self._marker(array, 'drone/' + view.name, Marker.CYLINDER,
                                STATUS_COLOURS.get(status, STATUS_COLOURS[None]), 1.6 * unit)
            body.scale.z = 0.5 * unit
            body.pose.position.x, body.pose.position.y, body.pose.position.z = pose.x, pose.y, pose.z
            heading = self._marker(array, 'drone/' + view.name, Marker.ARROW, rgb, 1.0, marker_id=1)
            heading.scale.x, heading.scale.y, heading.scale.z = 0.25 * unit, 0.6 * unit, 0.6 * unit
            tip = (pose.x + 2.0 * unit * math.cos(pose.yaw), pose.y + 2.0 * unit * math.sin(pose.yaw), pose.z)
            heading.points = [Point(x=pose.x, y=pose.y, z=pose.z + 0.3 * unit), Point(x=tip[0], y=tip[1], z=tip[2]
                                                                                       + 0.3 * unit)]
            label = self._marker(array, 'drone/' + view.name, Marker.TEXT_VIEW_FACING, TEXT, 1.2 * unit,
                                 marker_id=2)
            label.pose.position.x, label.pose.position.y = pose.x, pose.y + 3.5 * unit
            label.pose.position.z = pose.z + 2.0 * unit
            label.text = agent_label(view, now - pose.stamp if stale else None,
                                     current_snr(view.snr, now, self.config.snr_hold))
        return positions

    def add_links(self, array, fleet, positions, now, unit):
        """Drone-drone and drone-station links, coloured by the weaker end's SNR (by distance without SNR)."""
        if not positions:
            return
        sx, sy = self.config.control_station_position
        hold = self.config.snr_hold
        nodes = [(self.config.station_name, (sx, sy, 0.0), current_snr(fleet.station_snr, now, hold))]
        nodes += [(name, positions[name], current_snr(fleet.agents[name].snr, now, hold)) for name in positions]
        links = self._marker(array, 'links', Marker.LINE_LIST, (1.0, 1.0, 1.0), 0.1 * unit, 0.9)
        cfg = self.config
        for i in range(len(nodes)):
            for j in range(i + 1, len(nodes)):
                (_, a, snr_a), (_, b, snr_b) = nodes[i], nodes[j]
                values = [s for s in (snr_a, snr_b) if s is not None]
                if values:
                    rgb = snr_colour(min(values) if all(math.isfinite(v) for v in values) else float('nan'),
                                     cfg.snr_good, cfg.snr_bad)
                else:
                    rgb = range_colour(math.sqrt(sum((p - q) ** 2 for p, q in zip(a, b))), fleet.mesh_distance)
                links.points.extend([Point(x=a[0], y=a[1], z=a[2]), Point(x=b[0], y=b[1], z=b[2])])
                links.colors.extend([colour(rgb, 0.9), colour(rgb, 0.9)])

    # -- the text --------------------------------------------------------------------------------------------
    def add_text(self, array, fleet, extent, unit):
        """The mission state and the plan figures, left of the region and the paths, level with their top."""
        lines = mission_lines(fleet.mission) + plan_lines(fleet.plan_stats)
        lines = lines[:MAX_TEXT_LINES]
        x0, y1 = extent[0], extent[3]
        size = 1.3 * unit
        width = 0.55 * size * max(len(line) for line in lines)
        height = 1.2 * size * len(lines)
        text = self._marker(array, 'text', Marker.TEXT_VIEW_FACING, TEXT, size)
        text.pose.position.x = x0 - 2.0 * unit - width / 2.0
        text.pose.position.y = y1 - height / 2.0
        text.pose.position.z = 1.0
        text.text = '\n'.join(lines)
