"""The bring-up launch files resolved with roslaunch's own loader for sample fleet files, nothing started: the
nodes each computer runs, their remappings and parameters, the wiring between them (mavros' namespace and the
camera's topic as the commander and the image server resolve them), and what mavros and gscam would get on a
real drone (mavros and gscam are not installed here: stand-ins of their launch interface are put on the package
path, pegasus_testing.launch_check). Any number of drones; a bad fleet file stops roslaunch with its reason."""
import copy
import os

import pytest
import yaml

from pegasus_testing.launch_check import STUB_MARKERS, resolve, write_stub_packages
from pegasus_uav_ros.fleet import load_fleet, node_parameters
from pegasus_uav_ros.fleet.emulation import emulator_ports

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DRONE_LAUNCH = os.path.join(ROOT, 'pegasus_uav_ros', 'launch', 'drone.launch')
GCS_LAUNCH = os.path.join(ROOT, 'pegasus_ros', 'launch', 'gcs.launch')
MISSION_LAUNCH = os.path.join(ROOT, 'pegasus_ros', 'launch', 'mission_sim.launch')
EXAMPLE = os.path.join(ROOT, 'pegasus_ros', 'config', 'fleet.yaml')
MOBIUS = os.path.join(ROOT, 'pegasus_uav_ros', 'calibration', 'mobius.yaml')
PIPELINE = 'v4l2src device=/dev/video1 ! video/x-raw,width=1280,height=960 ! videoconvert'


@pytest.fixture(scope='module')
def stubs(tmp_path_factory):
    return write_stub_packages(str(tmp_path_factory.mktemp('stub_packages')))


@pytest.fixture(scope='module')
def real_fleet(tmp_path_factory):
    """The example fleet file (two drones on an OpenWrt mesh) with a signing key, a GStreamer pipeline for uav1
    and a fixed origin."""
    folder = tmp_path_factory.mktemp('fleet')
    (folder / 'fleet.key').write_text('2' * 64)
    document = yaml.safe_load(open(EXAMPLE))
    document['key_file'] = 'fleet.key'
    document['origin'] = {'latitude': 47.4, 'longitude': 8.5, 'altitude': 410.0}
    document['drones'][1]['camera'] = {'pipeline': PIPELINE, 'calibration': MOBIUS, 'frame_id': 'uav1_camera'}
    document['drones'][1]['fcu_url'] = 'serial:///dev/ttyTHS1:921600'
    path = folder / 'fleet.yaml'
    path.write_text(yaml.safe_dump(document))
    return str(path)


def nodes_of(resolved):
    return {name: (n['package'], n['type']) for name, n in resolved.nodes.items()}


def check_drone_wiring(resolved, name):
    """The commander and the image server of drone ``name`` reach its mavros and its camera."""
    ns = '/' + name
    for node in ('pegasus_commander', 'pegasus_image_publisher'):
        full = '%s/%s' % (ns, node)
        assert resolved.resolve(full, resolved.private(full)['mavros_namespace']) == ns + '/mavros'
    publisher = ns + '/pegasus_image_publisher'
    return resolved.resolve(publisher, resolved.private(publisher)['camera_topic'])


# -- a drone -------------------------------------------------------------------------------------------------------

def test_a_real_drone_runs_mavros_gscam_and_the_pegasus_nodes_wired_to_them(stubs, real_fleet, tmp_path):
    fleet = load_fleet(real_fleet)
    drone = fleet.drone('uav1')
    resolved = resolve(DRONE_LAUNCH, ['fleet_file:=' + real_fleet, 'name:=uav1', 'gcs_url:=udp://@192.168.40.216',
                                      'generated_dir:=%s' % tmp_path], [stubs])
    assert resolved.error is None, resolved.error
    assert nodes_of(resolved) == {
        '/uav1/mavros': ('mavros', 'mavros_node'), '/uav1/gscam': ('gscam', 'gscam'),
        '/uav1/pegasus_commander': ('pegasus_uav_ros', 'pegasus_commander.py'),
        '/uav1/pegasus_image_publisher': ('pegasus_uav_ros', 'pegasus_image_publisher.py')}
    mavros = resolved.private('/uav1/mavros')
    # px4.launch's parameters, with the fleet's FCU URL and system id (MAV_SYS_ID), mavros' own files kept
    assert (mavros['fcu_url'], mavros['target_system_id'], mavros['target_component_id']) == \
        ('serial:///dev/ttyTHS1:921600', 2, 1)
    assert (mavros['gcs_url'], mavros['fcu_protocol']) == ('udp://@192.168.40.216', 'v2.0')
    for marker in STUB_MARKERS.values():
        key, value = next(iter(yaml.safe_load(marker).items()))
        assert mavros[key] == value
    assert resolved.node('/uav1/mavros')['required']
    gscam = resolved.private('/uav1/gscam')
    assert gscam == {'gscam_config': PIPELINE, 'camera_info_url': 'file://' + MOBIUS, 'frame_id': 'uav1_camera',
                     'camera_name': 'mobius'}
    # gscam publishes camera/image_raw in its namespace: the topic the image server takes its frames from
    assert resolved.resolve('/uav1/gscam', 'camera/image_raw') == check_drone_wiring(resolved, 'uav1') == \
        '/uav1/camera/image_raw'
    commander = resolved.private('/uav1/pegasus_commander')
    publisher = resolved.private('/uav1/pegasus_image_publisher')
    assert (commander['udp_port'], publisher['udp_port']) == (drone.command_port, drone.image_port) == (8445, 7401)
    assert publisher['camera_info_file'] == MOBIUS
    assert commander['key_file'] == publisher['key_file'] == fleet.key_file
    assert commander['index'] == publisher['index'] == 1  # the signed framing's sender: its place in the file
    assert os.listdir(str(tmp_path)) == ['uav1.yaml']


def test_a_simulated_drone_puts_the_px4_and_camera_stand_ins_in_their_place(tmp_path):
    fleet_file = tmp_path / 'fleet.yaml'
    from pegasus_uav_ros.fleet import fleet_yaml, sim_fleet
    fleet_file.write_text(fleet_yaml(sim_fleet(3)))
    # without a key, the launch stops at load, unless insecure:=true
    refused = resolve(DRONE_LAUNCH, ['fleet_file:=%s' % fleet_file, 'name:=uav2', 'sim:=true',
                                     'generated_dir:=%s' % tmp_path])
    assert refused.error and 'no signing key for uav2' in refused.stderr and 'insecure:=true' in refused.stderr
    key = tmp_path / 'fleet.key'
    key.write_text('6' * 64)
    fleet_file.write_text(fleet_yaml(sim_fleet(3, key_file=str(key))))
    # no stand-ins on the package path: the simulated drone needs neither mavros nor gscam
    resolved = resolve(DRONE_LAUNCH, ['fleet_file:=%s' % fleet_file, 'name:=uav2', 'sim:=true',
                                      'generated_dir:=%s' % tmp_path])
    assert resolved.error is None, resolved.error
    assert nodes_of(resolved) == {
        '/uav2/pegasus_sim_uav': ('pegasus_uav_ros', 'pegasus_sim_uav.py'),
        '/uav2/pegasus_sim_camera': ('pegasus_uav_ros', 'pegasus_sim_camera.py'),
        '/uav2/pegasus_commander': ('pegasus_uav_ros', 'pegasus_commander.py'),
        '/uav2/pegasus_image_publisher': ('pegasus_uav_ros', 'pegasus_image_publisher.py')}
    # the stand-ins publish mavros' and gscam's names in the drone's namespace
    assert resolved.resolve('/uav2/pegasus_sim_uav', 'mavros/state') == '/uav2/mavros/state'
    assert resolved.resolve('/uav2/pegasus_sim_camera', 'camera/image_raw') == check_drone_wiring(resolved, 'uav2')
    loaded = load_fleet(str(fleet_file))
    assert resolved.private('/uav2/pegasus_sim_uav') == node_parameters(loaded, 'sim_uav', 'uav2')
    assert resolved.private('/uav2/pegasus_sim_camera') == node_parameters(loaded, 'sim_camera', 'uav2')
    commander = resolved.private('/uav2/pegasus_commander')
    assert (commander['udp_port'], commander['index'], commander['key_file']) == (8446, 2, str(key))


def test_a_bad_fleet_file_or_an_unknown_drone_stops_roslaunch_with_the_reason(stubs, real_fleet, tmp_path):
    document = yaml.safe_load(open(real_fleet))
    broken = copy.deepcopy(document)
    broken['drones'][1]['image_port'] = 80
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump(broken))
    generated = tmp_path / 'generated'
    resolved = resolve(DRONE_LAUNCH, ['fleet_file:=%s' % bad, 'name:=uav1', 'generated_dir:=%s' % generated],
                       [stubs])
    assert resolved.error and 'Cannot load command parameter' in resolved.error
    assert 'drones[1] (uav1).image_port: port 80 is below 1024' in resolved.stderr
    unknown = resolve(DRONE_LAUNCH, ['fleet_file:=' + real_fleet, 'name:=uav7', 'sim:=true',
                                     'generated_dir:=%s' % generated])
    assert unknown.error and "no drone is called 'uav7' (drones: uav0, uav1)" in unknown.stderr
    assert not generated.exists() and not resolved.nodes


# -- the GCS -------------------------------------------------------------------------------------------------------

def test_the_gcs_runs_the_planner_the_controller_an_image_client_per_drone_and_the_operators_nodes(real_fleet,
                                                                                                  tmp_path):
    fleet = load_fleet(real_fleet)
    resolved = resolve(GCS_LAUNCH, ['fleet_file:=' + real_fleet, 'output_dir:=%s' % tmp_path, 'mission:=true',
                                    'region_file:=/srv/field.geojson', 'map_engine:=odm',
                                    'node_url:=http://nodeodm:3000'])
    assert resolved.error is None, resolved.error
    assert nodes_of(resolved) == {
        '/pegasus_planner': ('pegasus_ros', 'pegasus_planner.py'),
        '/pegasus_controller': ('pegasus_ros', 'pegasus_controller.py'),
        '/uav0/pegasus_image_subscriber': ('pegasus_ros', 'pegasus_image_subscriber.py'),
        '/uav1/pegasus_image_subscriber': ('pegasus_ros', 'pegasus_image_subscriber.py'),
        '/pegasus_network_status_util_node': ('pegasus_ros', 'pegasus_network_status_util_node.py'),
        '/pegasus_mission': ('pegasus_ros', 'pegasus_mission.py'),
        '/pegasus_map_builder': ('pegasus_ros', 'pegasus_map_builder.py'),
        '/pegasus_origin': ('pegasus_ros', 'pegasus_origin.py'),
        '/pegasus_region': ('pegasus_ros', 'pegasus_region.py'),
        '/pegasus_display': ('pegasus_ros', 'pegasus_display.py'), '/rviz': ('rviz', 'rviz'),
        '/pegasus_live_map': ('pegasus_ros', 'pegasus_live_map.py')}
    assert resolved.private('/pegasus_planner') == node_parameters(fleet, 'planner')
    # the operator's station: the fleet's origin (over operator_station.launch's thesis origin) and drones
    origin = resolved.private('/pegasus_origin')
    assert origin['local_xy_origin'] == 'fleet'
    assert origin['local_xy_origins'] == [{'name': 'fleet', 'latitude': 47.4, 'longitude': 8.5, 'altitude': 410.0,
                                           'heading': 0.0}]
    display = resolved.private('/pegasus_display')
    assert (display['agents'], display['mesh_distance'], display['camera_file']) == (['uav0', 'uav1'], 40.0, MOBIUS)
    assert display['orthophoto_file'] == os.path.join(str(tmp_path), 'map', 'orthophoto.tif')
    region = resolved.private('/pegasus_region')
    assert (region['region_file'], region['auto_plan']) == ('/srv/field.geojson', False)  # the mission starts it
    controller = resolved.private('/pegasus_controller')
    assert controller['agents'] == [['uav0', ['192.168.41.200', 8444], 5444], ['uav1', ['192.168.42.200', 8445], 5445]]
    assert controller == node_parameters(fleet, 'controller')
    for drone in fleet.drones:
        client = '/%s/pegasus_image_subscriber' % drone.name
        assert resolved.private(client) == dict(node_parameters(fleet, 'image_subscriber', drone.name),
                                                save_directory=os.path.join(str(tmp_path), 'images'))
        assert resolved.resolve(client, 'local_xy_origin') == '/local_xy_origin'  # the original's one origin
        assert resolved.resolve(client, 'grab_image') == '/%s/grab_image' % drone.name
        assert resolved.private(client)['agent_remote_port'] == drone.image_port
    mission = resolved.private('/pegasus_mission')
    assert (mission['origin_latitude'], mission['origin_longitude'], mission['region_file']) == \
        (47.4, 8.5, '/srv/field.geojson')
    assert mission['publish_origin'] is False  # pegasus_origin publishes it
    assert resolved.node('/pegasus_mission')['required'] and 'ready_topic' not in mission
    builder = resolved.private('/pegasus_map_builder')
    assert (builder['engine'], builder['node_url'], builder['out_dir']) == ('odm', 'http://nodeodm:3000',
                                                                           os.path.join(str(tmp_path), 'map'))
    assert builder['camera_files'] == ['uav0=' + MOBIUS, 'uav1=' + MOBIUS]
    # the live map beside the map builder: a folder of its own; the mission waits for its final map
    live = resolved.private('/pegasus_live_map')
    assert (live['agents'], live['camera_file']) == (['uav0', 'uav1'], MOBIUS)
    assert live['out_dir'] == os.path.join(str(tmp_path), 'live_map')
    assert resolved.resolve('/pegasus_mission', mission['map_finish_service']) == '/pegasus_live_map/finish'
    assert sorted(os.listdir(os.path.join(str(tmp_path), 'launch'))) == ['gcs.yaml', 'image_clients.launch']


# -- the simulated mission -----------------------------------------------------------------------------------------

@pytest.mark.parametrize('sim_host', [True, False])
def test_the_simulated_mission_has_any_number_of_drones_through_the_emulator(tmp_path, sim_host):
    """By default every simulated drone is hosted in one pegasus_sim_fleet process and the GCS's image clients in
    one pegasus_image_clients process; sim_host:=false starts drone.launch sim:=true and an image client per drone.
    Either way the same ports, proxy table and key."""
    count = 7
    resolved = resolve(MISSION_LAUNCH, ['count:=%d' % count, 'network:=ns3', 'output_dir:=%s' % tmp_path]
                       + ([] if sim_host else ['sim_host:=false']))
    assert resolved.error is None, resolved.error
    names = ['uav%d' % i for i in range(count)]
    per_drone = [] if sim_host else ['pegasus_sim_uav', 'pegasus_sim_camera', 'pegasus_commander',
                                     'pegasus_image_publisher', 'pegasus_image_subscriber']
    assert set(resolved.nodes) == {'/%s/%s' % (n, node) for n in names for node in per_drone} | {
        '/pegasus_net_sim', '/pegasus_planner', '/pegasus_controller', '/pegasus_network_status_util_node',
        '/pegasus_mission', '/pegasus_live_map'} | (
            {'/pegasus_sim_fleet', '/pegasus_image_clients'} if sim_host else set())
    if sim_host:
        clients = {c['agent_name']: c for c in resolved.private('/pegasus_image_clients')['clients']}
    else:
        clients = {n: resolved.private('/%s/pegasus_image_subscriber' % n) for n in names}
    assert sorted(clients) == names
    assert resolved.private('/pegasus_net_sim')['realtime_priority'] == 10
    fleet = load_fleet(os.path.join(str(tmp_path), 'fleet.yaml'))
    key = os.path.join(str(tmp_path), 'mission.key')
    if sim_host:  # drone i of the host: the ports of the fleet's drone i, the run's key
        host = resolved.private('/pegasus_sim_fleet')
        assert (host['count'], host['key_file']) == (count, key)
        assert [host['commander_port'] + i for i in range(count)] == [d.command_port for d in fleet.drones]
        assert [host['image_port'] + i for i in range(count)] == [d.image_port for d in fleet.drones]
    assert fleet.names == names
    emulator = resolved.private('/pegasus_net_sim')
    assert emulator['drones'] == names
    # the proxy table is a mapping: an earlier launch's rows for more drones must not stay on the roscore
    assert '/pegasus_net_sim/' in resolved.clear_params
    table = {(node, r['port']): r for node, rows in emulator['proxy_table'].items() for r in rows}
    links = emulator_ports(fleet)
    controller = resolved.private('/pegasus_controller')
    for i, drone in enumerate(fleet.drones):
        link = links[drone.name]
        # the controller sends to the emulator, which delivers to the commander's port, and back
        assert controller['agents'][i] == [drone.name, ['127.0.0.1', link.station_control], drone.gcs_command_port]
        assert table[(drone.name, link.drone_control)]['peer_port'] == drone.command_port
        assert table[('control_station', link.station_control)]['peer_port'] == drone.gcs_command_port
        client = clients[drone.name]
        assert (client['agent_remote_port'], client['index']) == (link.station_image, i)
        assert table[(drone.name, link.drone_image)]['peer_port'] == drone.image_port
        if not sim_host:
            assert resolved.private('/%s/pegasus_commander' % drone.name)['udp_port'] == drone.command_port
            assert resolved.private('/%s/pegasus_image_publisher' % drone.name)['udp_port'] == drone.image_port
            check_drone_wiring(resolved, drone.name)
    assert resolved.private('/pegasus_mission')['ready_topic'] == '/pegasus_net_sim/ready'
    assert resolved.private('/pegasus_net_sim')['statistics_prefix'] == os.path.join(str(tmp_path), 'network')
    # signed: a fresh key of this run (mode 0600) in the output folder, the fleet's, every endpoint's
    assert fleet.key_file == key and os.stat(key).st_mode & 0o777 == 0o600
    assert controller['key_file'] == key
    assert {c['key_file'] for c in clients.values()} == {key}
    if not sim_host:
        assert {resolved.private('/%s/%s' % (n, node))['key_file'] for n in names
                for node in ('pegasus_commander', 'pegasus_image_publisher')} == {key}


def test_every_argument_of_the_simulated_mission_still_reaches_its_node(tmp_path):
    resolved = resolve(MISSION_LAUNCH, [
        'count:=2', 'output_dir:=%s' % tmp_path, 'image_dir:=/srv/images', 'region_file:=/srv/region.yaml',
        'origin_latitude:=47.4', 'origin_longitude:=8.5', 'origin_altitude:=410', 'agents_hover_height:=25',
        'calibration_size:=7', 'mesh_distance:=60', 'movement:=towards', 'mission_timeout:=600', 'output:=screen'])
    assert resolved.error is None, resolved.error
    assert '/pegasus_net_sim' not in resolved.nodes  # network direct
    planner, controller = resolved.private('/pegasus_planner'), resolved.private('/pegasus_controller')
    mission = resolved.private('/pegasus_mission')
    assert (planner['agents_hover_height'], controller['agents_hover_height'], planner['mesh_distance']) == \
        (25.0, 25.0, 60.0)
    assert (controller['calibration_size'], controller['movement']) == (7.0, 'towards')
    assert controller['agents'] == [['uav0', ['127.0.0.1', 8444], 5444], ['uav1', ['127.0.0.1', 8445], 5445]]
    assert (mission['origin_latitude'], mission['origin_longitude'], mission['origin_altitude']) == (47.4, 8.5, 410.0)
    assert (mission['region_file'], mission['image_dir'], mission['mission_timeout']) == \
        ('/srv/region.yaml', '/srv/images', 600)
    simulated = resolved.private('/pegasus_sim_fleet')
    assert (simulated['origin_lat'], simulated['origin_lon']) == (47.4, 8.5)  # the simulated world moves along
    assert resolved.private('/pegasus_image_clients')['save_directory'] == '/srv/images'
    assert resolved.node('/pegasus_sim_fleet')['output'] == 'screen'
    # the live map into the mission's map folder, where the offline builder would write
    assert resolved.private('/pegasus_live_map')['out_dir'] == os.path.join(str(tmp_path), 'map')
    off = resolve(MISSION_LAUNCH, ['count:=1', 'output_dir:=%s' % tmp_path, 'live_map:=false'])
    assert off.error is None, off.error
    assert '/pegasus_live_map' not in off.nodes and 'map_finish_service' not in off.private('/pegasus_mission')


def test_the_simulated_mission_flies_a_fleet_file_of_any_names(tmp_path):
    from pegasus_uav_ros.fleet import fleet_document, sim_fleet
    document = fleet_document(sim_fleet(2))
    for drone, name in zip(document['drones'], ('alpha', 'bravo')):
        drone['name'] = name
    fleet_file = tmp_path / 'survey.yaml'
    fleet_file.write_text(yaml.safe_dump(document))
    # the host names its drones uav<i>: such a fleet is refused at load (pegasus_fleet.py says why and to give
    # sim_host:=false), and flies with one process set per drone
    refused = resolve(MISSION_LAUNCH, ['fleet_file:=%s' % fleet_file, 'output_dir:=%s' % tmp_path, 'insecure:=true'])
    assert refused.error is not None and 'pegasus_fleet/drones_launch' in refused.error
    resolved = resolve(MISSION_LAUNCH, ['fleet_file:=%s' % fleet_file, 'count:=9', 'output_dir:=%s' % tmp_path,
                                        'insecure:=true', 'sim_host:=false'])
    assert resolved.error is None, resolved.error
    assert {n.split('/')[1] for n in resolved.nodes if n.count('/') == 2} == {'alpha', 'bravo'}
    assert resolved.private('/pegasus_planner')['agents'] == ['alpha', 'bravo']
    assert not os.path.exists(os.path.join(str(tmp_path), 'fleet.yaml'))  # count's fleet is not written
    assert not os.path.exists(os.path.join(str(tmp_path), 'mission.key'))  # nor its key
    assert 'key_file' not in resolved.private('/alpha/pegasus_commander')
