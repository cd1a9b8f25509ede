"""The whole simulated mission as a user runs it (``./pegasus mission``: tools/mission.sh, mission_sim.launch on
drone.launch and gcs.launch), on a case small enough for the test command: two drones over a 30 x 30 m square,
through the ns-3 mesh emulator when ns-3 is installed (the set-up installs it), then the map. Checked as a user
would: the mission completes; every planned viewpoint has exactly one image; each image's EXIF position (read with
exifread) is within 2 m of its viewpoint and its altitude within 3 m of its drone's flight altitude; the map
(the live map's final map: pegasus_live_map, on by default, finished before the launch ended, every image in it)
registers at least 90 % of the images and writes an orthophoto georeferenced in the origin's UTM zone over the
survey; the mission report is there, and its page (report/index.html) says so."""
import dataclasses
import json
import math
import os
import subprocess

import pytest
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REGION = {'frame_id': 'pegasus_map', 'polygon': [[0.0, 0.0], [30.0, 0.0], [30.0, 30.0], [0.0, 30.0]]}
COUNT = 2
HORIZONTAL_TOLERANCE_M, ALTITUDE_TOLERANCE_M = 2.0, 3.0
MIN_REGISTERED = 0.9
MISSION_TIMEOUT_S = 840  # about 4 minutes on a loaded 2-core machine


def exif_position(path):
    """(latitude, longitude, altitude above mean sea level) of a JPEG's GPS EXIF, read with exifread."""
    import exifread
    with open(path, 'rb') as stream:
        tags = exifread.process_file(stream, details=False)

    def degrees(name):
        d, m, s = [float(v.num) / float(v.den) for v in tags['GPS GPS%s' % name].values]
        sign = -1.0 if str(tags['GPS GPS%sRef' % name]) in ('S', 'W') else 1.0
        return sign * (d + m / 60.0 + s / 3600.0)

    altitude = tags['GPS GPSAltitude'].values[0]
    below = str(tags.get('GPS GPSAltitudeRef', '0')) == '1'
    return degrees('Latitude'), degrees('Longitude'), (-1.0 if below else 1.0) * float(altitude.num) / altitude.den


@pytest.fixture(scope='module')
def mission(tmp_path_factory):
    """(output folder, exit status, console) of one ``tools/mission.sh`` run."""
    from pegasus_ros.network.emulator import ns3_available
    work = tmp_path_factory.mktemp('mission')
    region = work / 'square30.yaml'
    region.write_text(yaml.safe_dump(REGION))
    output = work / 'output'
    network = 'ns3' if ns3_available() else 'direct'
    env = dict(os.environ, PEGASUS_OUTPUT=str(output))
    env.pop('PEGASUS_MAP', None)
    proc = subprocess.run(['bash', os.path.join(ROOT, 'tools', 'mission.sh'), 'count:=%d' % COUNT,
                           'region_file:=%s' % region, 'network:=%s' % network], cwd=ROOT, env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=MISSION_TIMEOUT_S)
    return str(output), proc.returncode, proc.stdout.decode(errors='replace'), network


def planned(output):
    """(fleet, pegasus_map frame, the planner's viewpoints) of the mission: the plan of the mission's own
    planner parameters (the fleet file it wrote) over the region."""
    from pegasus_ros.planning.config import PlannerConfig
    from pegasus_ros.planning.planner import plan_coverage
    from pegasus_uav_ros.fleet import load_fleet, node_parameters
    from pegasus_uav_ros.geodesy import PegasusMapFrame
    fleet = load_fleet(os.path.join(output, 'fleet.yaml'))
    fields = {f.name for f in dataclasses.fields(PlannerConfig)}  # the planning ones (not the figures')
    config = PlannerConfig(**{k: v for k, v in node_parameters(fleet, 'planner').items() if k in fields})
    plan = plan_coverage(REGION['polygon'], config)
    assert not plan.unreachable and not plan.uncovered, plan.summary()
    origin = fleet.origin
    return fleet, PegasusMapFrame(origin.latitude, origin.longitude, origin.altitude), plan.viewpoints


@pytest.mark.timeout(MISSION_TIMEOUT_S + 60)
def test_the_mission_completes_with_one_geotagged_image_per_viewpoint(mission):
    output, status, console, network = mission
    assert status == 0, console[-6000:]
    report = json.load(open(os.path.join(output, 'mission_report.json')))
    assert report['result'] == 'completed', report
    assert sorted(report['agents']) == ['uav%d' % i for i in range(COUNT)]
    assert all(agent['status'] == 'done' and not agent['unvisited_viewpoints'] for agent in report['agents'].values())
    if network == 'ns3':
        assert os.path.isfile(os.path.join(output, 'network.json'))  # the traffic crossed the emulator

    fleet, frame, viewpoints = planned(output)
    images = sorted(os.listdir(os.path.join(output, 'images')))
    assert len(images) == len(viewpoints) == len(report['images']), (images, viewpoints)
    taken = {i: [] for i in range(len(viewpoints))}
    for name in images:
        latitude, longitude, altitude = exif_position(os.path.join(output, 'images', name))
        x, y = frame.to_map(latitude, longitude)
        nearest = min(range(len(viewpoints)), key=lambda i: math.hypot(x - viewpoints[i][0], y - viewpoints[i][1]))
        distance = math.hypot(x - viewpoints[nearest][0], y - viewpoints[nearest][1])
        assert distance <= HORIZONTAL_TOLERANCE_M, '%s: %.2f m from viewpoint %s' % (
            name, distance, viewpoints[nearest])
        drone = fleet.drone(name.split('-')[0])
        expected = fleet.origin.altitude + fleet.flight_altitude(drone)
        assert abs(altitude - expected) <= ALTITUDE_TOLERANCE_M, '%s: altitude %.2f m, planned %.2f m' % (
            name, altitude, expected)
        taken[nearest].append(name)
    assert {i: len(names) for i, names in taken.items()} == {i: 1 for i in taken}, taken


@pytest.mark.timeout(120)
def test_the_map_registers_the_images_and_its_orthophoto_is_georeferenced_over_the_survey(mission):
    import rasterio
    output, status, console, _ = mission
    assert status == 0, console[-6000:]
    report = json.load(open(os.path.join(output, 'map', 'map_report.json')))
    assert report['images_total'] == len(os.listdir(os.path.join(output, 'images')))
    # the live map's final map (on by default), finished before the launch ended, with every image
    live = json.load(open(os.path.join(output, 'mission_report.json'))).get('live_map')
    assert live and live['success'], live
    status = json.load(open(os.path.join(output, 'map', 'live_map_status.json')))
    assert status['state'] == 'finished' and status['records']['accepted'] == report['images_total'], status
    assert report['images_registered'] >= MIN_REGISTERED * report['images_total'], report
    _, frame, viewpoints = planned(output)
    with rasterio.open(os.path.join(output, 'map', 'orthophoto.tif')) as orthophoto:
        assert orthophoto.crs.to_epsg() == frame.epsg  # the origin's UTM zone (47N at the thesis origin)
        bounds = orthophoto.bounds
        for x, y in viewpoints:
            easting, northing = x + frame.origin_easting, y + frame.origin_northing
            assert bounds.left < easting < bounds.right and bounds.bottom < northing < bounds.top, (x, y, bounds)
        width, height = bounds.right - bounds.left, bounds.top - bounds.bottom
        assert 30.0 <= width <= 150.0 and 30.0 <= height <= 150.0, bounds  # the survey, not a runaway model
        alpha = orthophoto.read(orthophoto.count)
        assert (alpha > 0).mean() > 0.3  # mostly filled, not a few stray pixels


def test_the_mission_report_is_there(mission):
    output, status, console, _ = mission
    assert status == 0, console[-6000:]
    assert os.path.getsize(os.path.join(output, 'mission_report.json')) > 0
    # the page an operator opens (pegasus_report.py, run by ./pegasus mission) and its figures
    images = len(os.listdir(os.path.join(output, 'images')))
    summary = json.load(open(os.path.join(output, 'report', 'summary.json')))
    assert (summary['result'], summary['images'], summary['images_geotagged']) == ('completed', images, images)
    page = open(os.path.join(output, 'report', 'index.html')).read()
    assert 'completed' in page and all('uav%d' % i in page for i in range(COUNT))
    for name in ('fleet.yaml', 'launch/drones.launch', 'launch/image_clients.launch', 'launch/gcs.yaml'):
        assert os.path.isfile(os.path.join(output, name)), name  # what the bring-up wrote from the fleet
