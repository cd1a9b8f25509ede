"""The display's state and markers: a fake fleet in, rviz-valid markers out, bounded memory (no roscore)."""
import json
import math
import os

import pytest
from visualization_msgs.msg import Marker

from pegasus_ros.station.config import DisplayConfig
from pegasus_ros.station.fleet import FleetState, Pose, Track, apply_transform, footprint_corners
from pegasus_ros.station.markers import (
    AGENT_COLOURS,
    STATUS_COLOURS,
    MarkerBuilder,
    agent_label,
    mission_lines,
    plan_lines,
    snr_colour,
)
from pegasus_uav_ros.camera.calibration import load_calibration
from pegasus_uav_ros.geodesy import PegasusMapFrame

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# 640 x 480, f 500
SIM_CAMERA = load_calibration(os.path.join(ROOT, 'pegasus_uav_ros', 'calibration', 'sim_camera.yaml'))
ORIGIN = (14.081104, 100.612743, 7.0)
LIST_TYPES = (Marker.LINE_STRIP, Marker.LINE_LIST, Marker.SPHERE_LIST, Marker.CUBE_LIST, Marker.POINTS,
              Marker.TRIANGLE_LIST)


def rviz_problems(array):
    """What rviz 1.14's marker checks (and common sense) would complain about, for every marker of ``array``."""
    problems, keys = [], set()
    for m in array.markers:
        where = '%s/%d' % (m.ns, m.id)
        if m.action == Marker.DELETEALL:
            continue
        if (m.ns, m.id) in keys:
            problems.append('%s twice' % where)
        keys.add((m.ns, m.id))
        q = m.pose.orientation
        if abs(math.sqrt(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2) - 1.0) > 1e-6:
            problems.append('%s: quaternion not normalised' % where)
        if not m.header.frame_id:
            problems.append('%s: no frame' % where)
        values = [m.pose.position.x, m.pose.position.y, m.pose.position.z, m.scale.x, m.scale.y, m.scale.z]
        values += [v for p in m.points for v in (p.x, p.y, p.z)]
        if not all(math.isfinite(v) for v in values):
            problems.append('%s: non-finite value' % where)
        if m.type in (Marker.LINE_STRIP, Marker.LINE_LIST):
            if not m.scale.x > 0:
                problems.append('%s: line width 0' % where)
        elif m.type == Marker.TEXT_VIEW_FACING:
            if not m.scale.z > 0 or not m.text:
                problems.append('%s: text without size or text' % where)
        elif m.type == Marker.ARROW:
            if len(m.points) not in (0, 2) or not (m.scale.x > 0 and m.scale.y > 0):
                problems.append('%s: bad arrow' % where)
        elif not (m.scale.x > 0 and m.scale.y > 0 and m.scale.z > 0):
            problems.append('%s: zero scale' % where)
        if m.type in LIST_TYPES and not m.points:
            problems.append('%s: empty points' % where)
        if m.type == Marker.LINE_STRIP and len(m.points) < 2:
            problems.append('%s: a line of one point' % where)
        if m.type == Marker.LINE_LIST and len(m.points) % 2:
            problems.append('%s: odd line list' % where)
        if m.type == Marker.TRIANGLE_LIST and len(m.points) % 3:
            problems.append('%s: triangle list not a multiple of 3' % where)
        if m.colors and len(m.colors) != len(m.points):
            problems.append('%s: %d colours for %d points' % (where, len(m.colors), len(m.points)))
        if not m.color.a > 0:
            problems.append('%s: transparent' % where)
    return problems


def by_ns(array):
    out = {}
    for m in array.markers:
        out.setdefault(m.ns, []).append(m)
    return out


def fleet_with_mission():
    config = DisplayConfig(agents=['uav0', '/uav1/mavros'], mesh_distance=40.0)
    fleet = FleetState(config, SIM_CAMERA)
    fleet.set_origin(*ORIGIN, projection=PegasusMapFrame(*ORIGIN))
    fleet.set_region([(0, 0), (50, 0), (50, 50), (0, 50)])
    fleet.set_grid([(5, 5), (15, 5)], [(45, 45)])
    fleet.set_path('uav0', [(5, 5, 30), (15, 5, 30), (25, 5, 30)])
    fleet.set_path('uav1', [(5, 15, 30), (15, 15, 30)])
    fleet.set_calibration('uav0', [(0, 0, 30), (5, 0, 30), (5, 5, 30), (0, 5, 30), (0, 0, 30)])
    for k in range(20):
        fleet.map_pose('uav0', 5.0 + k, 5.0, 30.0, 0.0, 100.0 + k)
    fleet.map_pose('uav1', 5.0, 15.0, 32.0, math.pi / 2, 119.0)
    fleet.snr('uav0', 30.0, 119.0)
    fleet.snr('uav1', 4.0, 119.0)
    fleet.snr('control_station', 20.0, 119.0)
    fleet.set_mission({'state': 'RUN', 'mission': 2, 'step': 3, 'steps': 10, 'reason': '', 'lost': [], 'held': [],
                       'agents': [{'name': 'uav0', 'status': 'active', 'path_index': 3, 'path_length': 3,
                                   'images': 2, 'held': [], 'mode': 'OFFBOARD', 'armed': True, 'battery': 0.87,
                                   'transform': {'yaw_deg': 90.0, 'x': 10.0, 'y': -2.0, 'rms': 0.1}},
                                  {'name': 'uav1', 'status': 'returned', 'path_index': 1, 'path_length': 2,
                                   'images': 0, 'held': [], 'mode': 'AUTO.RTL', 'armed': True, 'battery': 0.5}]})
    fleet.set_plan_stats({'area_m2': 2500.0, 'viewpoints': 25, 'mesh_distance_m': 45.0,
                          'agents': {'uav0': {'poses': 3, 'flight_time_s': 312.25}}})
    return config, fleet


def test_the_config_reads_the_original_namespaces_and_refuses_bad_values():
    assert DisplayConfig(agents=['/uav0/mavros', 'uav1']).agents == ['uav0', 'uav1']
    assert DisplayConfig(control_station_position='[3, 4]').control_station_position == [3.0, 4.0]
    for bad in (dict(agents=['uav0', 'uav0']), dict(rate=0), dict(snr_good=3.0), dict(mesh_distance='far'),
                dict(image_geotag_topic='geotag'), dict(control_station_position=[1]), dict(unknown=1),
                dict(track_max_points=1.5)):
        with pytest.raises(ValueError):
            DisplayConfig(**bad)


def test_a_mission_draws_everything_with_markers_rviz_accepts():
    config, fleet = fleet_with_mission()
    array = MarkerBuilder(config).build(fleet, now=119.5)
    assert array.markers[0].action == Marker.DELETEALL
    assert rviz_problems(array) == []
    markers = by_ns(array)
    for ns in ('region', 'viewpoints', 'uncovered', 'path/uav0', 'path/uav1', 'calibration/uav0', 'track/uav0',
               'drone/uav0', 'drone/uav1', 'links', 'station', 'mesh_range', 'text'):
        assert ns in markers, ns
    assert [(p.x, p.y) for p in markers['region'][0].points] == [(0, 0), (50, 0), (50, 50), (0, 50), (0, 0)]
    # each path in its drone's colour, its body in its status' colour
    path0 = markers['path/uav0'][0]
    assert (path0.color.r, path0.color.g, path0.color.b) == AGENT_COLOURS[0]
    body0, body1 = markers['drone/uav0'][0], markers['drone/uav1'][0]
    assert (body0.color.r, body0.color.g, body0.color.b) == STATUS_COLOURS['active']
    assert (body1.color.r, body1.color.g, body1.color.b) == STATUS_COLOURS['returned']
    assert (body0.pose.position.x, body0.pose.position.y, body0.pose.position.z) == (24.0, 5.0, 30.0)
    # the calibration square through the controller's transform (yaw 90, (10, -2))
    square = [(round(p.x, 6), round(p.y, 6)) for p in markers['calibration/uav0'][0].points]
    assert square == [(10, -2), (10, 3), (5, 3), (5, -2), (10, -2)]
    # the mesh range from the plan figures, not the parameter
    ring = markers['mesh_range'][0].points
    assert math.isclose(math.hypot(ring[0].x, ring[0].y), 45.0)
    # the label and the text
    label = [m for m in markers['drone/uav0'] if m.type == Marker.TEXT_VIEW_FACING][0].text
    assert label.splitlines() == ['uav0  active', 'OFFBOARD  armed  bat 87%', 'pose 3/3  img 2  SNR 30.0 dB']
    text = markers['text'][0].text
    assert 'mission 2: RUN, step 3/10' in text and 'area_m2: 2500' in text and 'flight_time_s 312' in text


def test_links_are_coloured_by_the_weaker_end():
    config, fleet = fleet_with_mission()
    links = by_ns(MarkerBuilder(config).build(fleet, now=119.5))['links'][0]
    assert len(links.points) == 6  # station-uav0, station-uav1, uav0-uav1
    colours = [(round(c.r, 3), round(c.g, 3), round(c.b, 3)) for c in links.colors[::2]]
    assert colours[0] == (0.5, 1.0, 0.0)   # station 20 dB / uav0 30 dB: the weaker, 20 dB, is 3/4 of 5 .. 25 dB
    assert colours[1] == (1.0, 0.0, 0.0)   # uav1 at 4 dB: red
    assert snr_colour(25.0, 25.0, 5.0) == (0.0, 1.0, 0.0)
    fleet.agents['uav1'].status = 'lost'  # the controller hears nothing from it: no link, a red body
    markers = by_ns(MarkerBuilder(config).build(fleet, now=119.5))
    assert len(markers['links'][0].points) == 2
    body = markers['drone/uav1'][0]
    assert (body.color.r, body.color.g, body.color.b) == STATUS_COLOURS['lost']
    assert snr_colour(float('nan'), 25.0, 5.0) == (0.5, 0.5, 0.5)


def test_a_window_without_packets_keeps_the_last_snr_for_a_while():
    config, fleet = fleet_with_mission()
    fleet.snr('uav0', float('nan'), 120.0)  # the emulator's 100 ms window heard nothing
    builder = MarkerBuilder(config)
    label = by_ns(builder.build(fleet, now=121.0))['drone/uav0'][2].text
    assert label.endswith('SNR 30.0 dB')
    later = by_ns(builder.build(fleet, now=125.0))  # more than snr_hold (5 s) after the last finite value
    assert later['drone/uav0'][2].text.endswith('SNR n/a')
    assert later['station'][1].text == 'GCS SNR n/a'
    fresh = FleetState(config)
    fresh.snr('uav0', float('nan'), 1.0)  # no finite value yet: n/a at once
    assert math.isnan(fresh.agents['uav0'].snr[0])


def test_without_snr_links_are_coloured_by_distance_and_stale_drones_turn_grey():
    config = DisplayConfig(agents=['uav0'], mesh_distance=40.0)
    fleet = FleetState(config)
    fleet.map_pose('uav0', 30.0, 0.0, 0.0, 0.0, 10.0)
    builder = MarkerBuilder(config)
    links = by_ns(builder.build(fleet, now=11.0))['links'][0]
    assert (links.colors[0].r, links.colors[0].g) == (1.0, 0.85)  # 30 m of 40: yellow
    later = by_ns(builder.build(fleet, now=30.0))
    body = later['drone/uav0'][0]
    assert (body.color.r, body.color.g, body.color.b) == STATUS_COLOURS['stale']
    assert 'no pose for 20 s' in later['drone/uav0'][2].text
    assert 'links' not in later  # a stale drone has no link


def test_before_calibration_the_drone_is_where_its_gps_says():
    config = DisplayConfig(agents=['uav0'])
    fleet = FleetState(config)
    projection = PegasusMapFrame(*ORIGIN)
    fleet.set_origin(*ORIGIN, projection=projection)
    lat, lon = projection.to_lat_lon(12.0, -7.0)
    fleet.local_pose('uav0', 2.0, 1.0, 5.0, 0.3, 50.0)
    fleet.gps_fix('uav0', 0, lat, lon, 12.0, 50.0)
    pose, stale = fleet.agents['uav0'].position(50.5, 5.0)
    assert not stale and (round(pose.x, 3), round(pose.y, 3), pose.z, pose.yaw) == (12.0, -7.0, 5.0, 0.3)
    # the calibration square before the calibration: local (0, 0) is where the GPS puts it
    assert [round(v, 3) for v in fleet.agents['uav0'].transform] == [10.0, -8.0, 0.0]
    fleet.gps_fix('uav0', -1, lat + 1, lon, 12.0, 51.0)  # no fix: ignored
    assert round(fleet.agents['uav0'].gps[0], 3) == 12.0


def test_an_image_footprint_is_the_camera_model_at_the_pose_it_was_taken_from():
    # the sim camera at 30 m sees 38.4 m across the image width (the drone's y) and 28.8 m along its x
    corners = footprint_corners(SIM_CAMERA, Pose(10.0, 20.0, 30.0, 0.0, 0.0))
    assert [(round(x, 6), round(y, 6)) for x, y in corners] == [
        (24.4, 39.2), (24.4, 0.8), (-4.4, 0.8), (-4.4, 39.2)]  # image top = forward (+x at yaw 0), right = -y
    turned = footprint_corners(SIM_CAMERA, Pose(0.0, 0.0, 30.0, math.pi / 2, 0.0))
    assert [(round(x, 6), round(y, 6)) for x, y in turned][0] == (-19.2, 14.4)
    config = DisplayConfig(agents=['uav0'])
    fleet = FleetState(config, SIM_CAMERA)
    for k in range(10):
        fleet.map_pose('uav0', float(k), 0.0, 30.0, 0.0, 100.0 + k)
    corners = fleet.image('uav0', ORIGIN[0], ORIGIN[1], 104.2)  # the pose at 104 s
    assert corners == footprint_corners(SIM_CAMERA, Pose(4.0, 0.0, 30.0, 0.0, 104.0))
    assert fleet.image('uav0', ORIGIN[0], ORIGIN[1], 500.0) == footprint_corners(
        SIM_CAMERA, Pose(9.0, 0.0, 30.0, 0.0, 109.0))  # far from every pose: the latest
    markers = by_ns(MarkerBuilder(config).build(fleet, now=109.0))['footprints/uav0']
    assert [len(m.points) for m in markers] == [16, 12]  # two outlines of 4 edges, two fills of 2 triangles
    no_camera = FleetState(config)
    no_camera.map_pose('uav0', 0.0, 0.0, 30.0, 0.0, 1.0)
    assert no_camera.image('uav0', ORIGIN[0], ORIGIN[1], 1.0) is None and no_camera.agents['uav0'].images == 1


def test_memory_is_bounded():
    track = Track(0.5, 100)
    for k in range(10000):
        track.add(k * 1.0, 0.0, 0.0)
    assert len(track.points) <= 101 and track.points[0] == (0.0, 0.0, 0.0)
    assert track.drawn()[-1] == (9999.0, 0.0, 0.0) and track.resolution >= 64.0
    config = DisplayConfig(agents=['uav0'], max_footprints=5)
    fleet = FleetState(config, SIM_CAMERA)
    fleet.map_pose('uav0', 0.0, 0.0, 30.0, 0.0, 1.0)
    for _ in range(50):
        fleet.image('uav0', ORIGIN[0], ORIGIN[1], 1.0)
    assert len(fleet.agents['uav0'].footprints) == 5 and fleet.agents['uav0'].images == 50
    for k in range(40):
        fleet.set_mission({'agents': [{'name': 'extra%d' % k, 'status': 'active'}]})
    assert len(fleet.agents) == 16
    assert not fleet.set_path('uav0', [(0.0, 0.0, 0.0)] * 100001)


def test_bad_values_are_ignored():
    config = DisplayConfig(agents=['uav0'])
    fleet = FleetState(config)
    fleet.map_pose('uav0', float('nan'), 0.0, 0.0, 0.0, 1.0)
    assert fleet.agents['uav0'].map_pose is None
    assert not fleet.set_mission(['not', 'a', 'dict']) and not fleet.set_plan_stats('x')
    fleet.set_mission({'agents': [5, {'name': 7}, {'name': 'uav0', 'battery': 'full'}]})
    assert fleet.agents['uav0'].battery is None
    fleet.set_path('uav0', [(0.0, 0.0, 0.0), (float('inf'), 1.0, 2.0), (1.0, 1.0, 1.0)])
    assert fleet.agents['uav0'].path == [(0.0, 0.0, 0.0), (1.0, 1.0, 1.0)]
    assert rviz_problems(MarkerBuilder(config).build(fleet, now=0.0)) == []


def test_an_empty_display_still_shows_the_station_and_waits_for_the_controller():
    config = DisplayConfig()
    array = MarkerBuilder(config).build(FleetState(config), now=0.0)
    assert rviz_problems(array) == []
    markers = by_ns(array)
    assert set(markers) == {'', 'station', 'mesh_range', 'text'}
    assert markers['text'][0].text == 'mission: no controller state yet'


def test_text_shows_whatever_the_plan_figures_have():
    stats = json.loads('{"area_m2": 2500.0, "front_overlap": 0.7, "new_key": "x", "flag": true, "list": [1, 2],'
                       ' "agents": {"uav0": {"poses": 24, "battery_fraction": 0.456}, "uav1": 3}}')
    assert plan_lines(stats) == ['plan', '  area_m2: 2500', '  front_overlap: 0.70', '  new_key: x', '  flag: true',
                                 '  list: [1, 2]', '  uav0: poses 24, battery_fraction 0.46', '  uav1: 3']
    assert mission_lines({'state': 'IDLE', 'mission': 1, 'reason': 'completed', 'lost': ['uav1'], 'held': [],
                          'report': {'result': 'completed', 'reason': 'all paths flown'}}) == [
        'mission 1: IDLE', '  completed', '  lost: uav1', '  last report: completed (all paths flown)']


def test_the_planners_figures_read_as_the_console_prints_them():
    from pegasus_ros.planning.stats import stats_lines
    stats = {'area_m2': 2500.0, 'viewpoints': 25, 'grid_size_m': 10.0, 'hover_height_m': 30.0,
             'images_expected': 24, 'ground_sampling_distance_cm': None, 'mesh_constraint': 'connected',
             'mesh_distance_m': 40.0, 'max_station_distance_m': 36.7, 'max_inter_agent_distance_m': 36.1,
             'uncovered': 1, 'unreachable': 1, 'warnings': ['1 viewpoints cannot be reached within mesh range'],
             'stage_times_s': {'survey': 147.69848480963498},
             'agents': {'uav0': {'poses': 23, 'images': 23, 'path_length_m': 321.4, 'flight_time_s': 222.8,
                                 'battery_fraction': 0.19}}}
    lines = plan_lines(stats)
    assert lines[0] == 'plan' and all(len(line) <= 44 for line in lines)
    text = ' '.join(line.strip() for line in lines[1:])
    assert text == ' '.join(stats_lines(stats))  # the console's lines, wrapped for rviz
    assert 'area 2500 m², 25 viewpoints on a 10 m grid at 30 m, 24 images expected' in text
    assert 'uav0: 23 poses, 23 images, 321 m, flight 3:43 min, battery 19 %' in text
    assert '147.698' not in text  # the raw figures stay in the JSON


def test_the_label_of_a_held_drone_says_with_whom():
    config, fleet = fleet_with_mission()
    view = fleet.agents['uav0']
    view.mission = dict(view.mission, held=['uav1'])
    assert agent_label(view, None).splitlines()[0] == 'uav0  held (uav1)'


def test_apply_transform_rotates_then_translates():
    assert [tuple(round(v, 6) for v in p) for p in apply_transform([(1.0, 0.0, 3.0)], (5.0, 0.0, math.pi))] == [
        (4.0, 0.0, 3.0)]
