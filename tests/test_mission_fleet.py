"""Ten simulated drones through the mission as a user runs it (``./pegasus mission count:=10``: tools/mission.sh,
mission_sim.launch with every simulated drone hosted in one pegasus_sim_fleet process and the GCS's image clients
in one pegasus_image_clients process), through the ns-3 mesh
emulator when ns-3 is installed, signed (the run's own key), without the map: a 60 x 50 m rectangle, 30
viewpoints, one to five per drone (36 poses: a relay pose revisits a viewpoint). Checked from the mission report and
the images folder: completed and the command exits 0; every drone done, none lost or rejoined; one image per pose
flown, every image saved, and every planned viewpoint imaged (an image's EXIF position within 2 m of it); every
GCS <-> drone endpoint (the hosted commanders and image servers among them) signed."""
import dataclasses
import json
import math
import os
import subprocess

import pytest
import yaml
from test_mission import HORIZONTAL_TOLERANCE_M, exif_position

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REGION = {'frame_id': 'pegasus_map', 'polygon': [[0.0, 0.0], [60.0, 0.0], [60.0, 50.0], [0.0, 50.0]]}
COUNT = 10
MISSION_TIMEOUT_S = 840  # the command's bound; about 3 minutes on a loaded 2-core machine


@pytest.fixture(scope='module')
def mission(tmp_path_factory):
    """(output folder, exit status, console, network) of one ``tools/mission.sh count:=10`` run."""
    from pegasus_ros.network.emulator import ns3_available
    work = tmp_path_factory.mktemp('fleet_mission')
    region = work / 'rectangle60x50.yaml'
    region.write_text(yaml.safe_dump(REGION))
    output = work / 'output'
    network = 'ns3' if ns3_available() else 'direct'
    env = dict(os.environ, PEGASUS_OUTPUT=str(output), PEGASUS_MAP='0')
    proc = subprocess.run(['bash', os.path.join(ROOT, 'tools', 'mission.sh'), 'count:=%d' % COUNT,
                           'region_file:=%s' % region, 'network:=%s' % network, 'mission_timeout:=600'],
                          cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          timeout=MISSION_TIMEOUT_S)
    return str(output), proc.returncode, proc.stdout.decode(errors='replace'), network


def planned_viewpoints(output):
    """The viewpoints of the mission's own planner parameters (the fleet file it wrote) over the region."""
    from pegasus_ros.planning.config import PlannerConfig
    from pegasus_ros.planning.planner import plan_coverage
    from pegasus_uav_ros.fleet import load_fleet, node_parameters
    fleet = load_fleet(os.path.join(output, 'fleet.yaml'))
    fields = {f.name for f in dataclasses.fields(PlannerConfig)}
    config = PlannerConfig(**{k: v for k, v in node_parameters(fleet, 'planner').items() if k in fields})
    plan = plan_coverage(REGION['polygon'], config)
    assert not plan.unreachable and not plan.uncovered, plan.summary()
    return fleet, plan.viewpoints


@pytest.mark.timeout(MISSION_TIMEOUT_S + 60)
def test_ten_hosted_drones_complete_the_mission_and_image_every_viewpoint(mission):
    output, status, console, network = mission
    assert status == 0, console[-6000:]
    report = json.load(open(os.path.join(output, 'mission_report.json')))
    assert report['result'] == 'completed', report.get('reason')
    assert (report['lost'], report['unvisited']) == ([], {}), report
    names = ['uav%d' % i for i in range(COUNT)]
    assert sorted(report['agents']) == sorted(names)
    for name in names:
        agent = report['agents'][name]
        assert (agent['status'], agent['images_failed'], agent['rejoins'], agent['unvisited_viewpoints'],
                agent['missing_images']) == ('done', 0, 0, [], []), (name, agent)
    fleet, viewpoints = planned_viewpoints(output)
    images = sorted(os.listdir(os.path.join(output, 'images')))
    poses = sum(report['agents'][n]['visited'] for n in names)
    assert poses == sum(report['agents'][n]['path_length'] for n in names) >= len(viewpoints)
    assert len(images) == len(report['images']) == sum(report['agents'][n]['images'] for n in names) == poses, (
        images, poses)
    assert all(os.path.getsize(os.path.join(output, 'images', name)) > 1000 for name in images)
    from pegasus_uav_ros.geodesy import PegasusMapFrame
    frame = PegasusMapFrame(fleet.origin.latitude, fleet.origin.longitude, fleet.origin.altitude)
    imaged = [frame.to_map(*exif_position(os.path.join(output, 'images', name))[:2]) for name in images]
    for x, y in viewpoints:
        distance = min(math.hypot(x - ix, y - iy) for ix, iy in imaged)
        assert distance <= HORIZONTAL_TOLERANCE_M, 'viewpoint (%.0f, %.0f): the nearest image %.1f m away' % (
            x, y, distance)
    if network == 'ns3':
        assert os.path.isfile(os.path.join(output, 'network.json'))  # the traffic crossed the emulator


def test_the_drones_and_the_image_clients_are_hosted_and_every_link_is_signed(mission):
    output, status, console, _ = mission
    assert status == 0, console[-6000:]
    drones_launch = open(os.path.join(output, 'launch', 'drones.launch')).read()
    assert drones_launch.count('<node ') == 1 and 'pegasus_sim_fleet.py' in drones_launch
    clients_launch = open(os.path.join(output, 'launch', 'image_clients.launch')).read()
    assert clients_launch.count('<node ') == 1 and 'pegasus_image_clients.py' in clients_launch
    fleet, _ = planned_viewpoints(output)
    assert fleet.key_file and os.path.isfile(fleet.key_file)
    links = json.load(open(os.path.join(output, 'mission_report.json')))['links']
    for i in range(COUNT):
        for node in ('pegasus_commander', 'pegasus_image_publisher', 'pegasus_image_subscriber'):
            assert '/uav%d/%s' % (i, node) in links, sorted(links)
    assert {name: str(link['framing']).split(' ')[0] for name, link in links.items()} == {
        name: 'signed' for name in links}
