"""What the bring-up launch files get from the fleet file (no roscore): the bundle roles (every node of one
computer), the mesh emulator's ports and proxy table for a fleet (the thesis' for the thesis' ports, one for any
number of drones), the GCS addressing the drones through the emulator, the simulated drones' layout, the files
``pegasus_fleet.py params --out`` and ``pegasus_fleet.py launch`` write, and ``pegasus_fleet.py sim``'s options."""
import math
import os
import xml.etree.ElementTree as ET

import pytest
import yaml

from pegasus_uav_ros.fleet import load_fleet, node_parameters, parse_fleet, sim_fleet
from pegasus_uav_ros.fleet.cli import run
from pegasus_uav_ros.fleet.emulation import TRACE_PORTS, EmulationError, emulator_ports, proxy_table
from pegasus_uav_ros.fleet.launch_files import launch_file
from pegasus_uav_ros.geodesy import EnuFrame

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(os.path.dirname(os.path.dirname(HERE)), 'pegasus_ros', 'config')
EXAMPLE = os.path.join(CONFIG, 'fleet.yaml')

# The thesis' three-drone table (original system: {port, peer_port, virtual_peer_port} per node)
THESIS_TABLE = {
    'uav0': [(5444, 4444, 3444), (7300, 7400, 7200)],
    'uav1': [(5445, 4445, 3445), (7301, 7401, 7201)],
    'uav2': [(5446, 4446, 3446), (7302, 7402, 7202)],
    'control_station': [(3444, 6444, 5444), (7200, 8200, 7300), (3445, 6445, 5445), (7201, 8201, 7301),
                        (3446, 6446, 5446), (7202, 8202, 7302)],
}


def rows(table):
    return {node: [(r['port'], r['peer_port'], r['virtual_peer_port']) for r in entries]
            for node, entries in table.items()}


def application_ports(fleet):
    return {p for d in fleet.drones for p in (d.command_port, d.image_port, d.gcs_command_port, d.gcs_image_port)}


# -- the mesh emulator ---------------------------------------------------------------------------------------------

def test_the_thesis_simulation_ports_give_the_thesis_proxy_table():
    table = proxy_table(sim_fleet(3, network='ns3'))
    assert rows(table) == THESIS_TABLE
    assert list(table) == ['uav0', 'uav1', 'uav2', 'control_station']
    assert [r['flow'] for r in table['control_station'][:2]] == ['uav0/control', 'uav0/images']


@pytest.mark.parametrize('network', ['direct', 'ns3'])
@pytest.mark.parametrize('count', [1, 7, 150])
def test_any_number_of_drones_gets_a_table_that_delivers_to_the_fleets_ports(count, network):
    fleet = sim_fleet(count, network=network)
    table = proxy_table(fleet)
    ports = [r['port'] for entries in table.values() for r in entries]
    assert len(ports) == len(set(ports)) == 4 * count
    assert not set(ports) & (application_ports(fleet) | set(TRACE_PORTS))
    owner = {r['port']: node for node, entries in table.items() for r in entries}
    by_port = {r['port']: r for entries in table.values() for r in entries}
    links = emulator_ports(fleet)
    for drone in fleet.drones:
        link = links[drone.name]
        # the GCS sends to station_control; it leaves at the drone, towards the commander's port
        assert owner[link.station_control] == 'control_station'
        assert owner[by_port[link.station_control]['virtual_peer_port']] == drone.name
        assert by_port[by_port[link.station_control]['virtual_peer_port']]['peer_port'] == drone.command_port
        # the commander's reply comes back to the controller's port
        assert by_port[link.drone_control]['peer_port'] == drone.command_port
        assert by_port[by_port[link.drone_control]['virtual_peer_port']]['peer_port'] == drone.gcs_command_port
        # images, both ways
        assert by_port[by_port[link.station_image]['virtual_peer_port']]['peer_port'] == drone.image_port
        assert by_port[by_port[link.drone_image]['virtual_peer_port']]['peer_port'] == drone.gcs_image_port


def test_the_emulator_carries_a_fleet_on_this_machine_only():
    fleet = load_fleet(EXAMPLE)
    with pytest.raises(EmulationError, match=r'not a loopback address: gcs \(192.168.40.216\), uav0'):
        proxy_table(fleet)
    with pytest.raises(ValueError, match='loopback'):
        node_parameters(fleet, 'controller', network='ns3')


def test_the_gcs_reaches_the_drones_through_the_emulator_and_the_drones_do_not_change():
    fleet = sim_fleet(2)
    links = emulator_ports(fleet)
    assert node_parameters(fleet, 'controller', network='ns3')['agents'] == [
        ['uav0', ['127.0.0.1', links['uav0'].station_control], 5444],
        ['uav1', ['127.0.0.1', links['uav1'].station_control], 5445]]
    assert node_parameters(fleet, 'controller')['agents'][1] == ['uav1', ['127.0.0.1', 8445], 5445]
    client = node_parameters(fleet, 'image_subscriber', 'uav1', network='ns3')
    assert (client['agent_remote_port'], client['udp_port']) == (links['uav1'].station_image, 8201)
    for role in ('sim_drone', 'drone'):
        assert node_parameters(fleet, role, 'uav1', network='ns3') == node_parameters(fleet, role, 'uav1')
    assert node_parameters(fleet, 'net_sim') == {'drones': ['uav0', 'uav1'], 'proxy_table': proxy_table(fleet)}
    with pytest.raises(ValueError, match='unknown network'):
        node_parameters(fleet, 'controller', network='wifi')


# -- bundles and the simulated drones -------------------------------------------------------------------------------

def test_a_bundle_is_its_nodes_roles_by_node_name():
    fleet = load_fleet(EXAMPLE)
    assert node_parameters(fleet, 'drone', 'uav1') == {
        'mavros': node_parameters(fleet, 'mavros', 'uav1'), 'gscam': node_parameters(fleet, 'gscam', 'uav1'),
        'pegasus_commander': node_parameters(fleet, 'commander', 'uav1'),
        'pegasus_image_publisher': node_parameters(fleet, 'image_publisher', 'uav1')}
    assert node_parameters(fleet, 'drone', 'uav1')['mavros'] == {'fcu_url': '/dev/ttyACM0:921600',
                                                                 'target_system_id': 2}
    assert set(node_parameters(sim_fleet(1), 'sim_drone', 'uav0')) == {
        'pegasus_sim_uav', 'pegasus_sim_camera', 'pegasus_commander', 'pegasus_image_publisher'}
    gcs = node_parameters(fleet, 'gcs')
    assert gcs == {'pegasus_planner': node_parameters(fleet, 'planner'),
                   'pegasus_controller': node_parameters(fleet, 'controller'),
                   'pegasus_mission': {'publish_origin': False},  # origin auto: the GCS's GPS
                   'pegasus_map_builder': node_parameters(fleet, 'map_builder'),
                   'pegasus_origin': {'local_xy_origin': 'auto'},
                   'pegasus_display': node_parameters(fleet, 'display'),
                   'pegasus_live_map': node_parameters(fleet, 'live_map')}
    assert gcs['pegasus_live_map']['agents'] == fleet.names
    assert gcs['pegasus_map_builder']['camera_files'][1].startswith('uav1=/')


def test_a_fleet_key_reaches_the_controller(tmp_path):
    key = tmp_path / 'fleet.key'
    key.write_text('1' * 64)
    document = yaml.safe_load(open(EXAMPLE))
    document['key_file'] = str(key)
    fleet = parse_fleet(document, CONFIG)
    assert node_parameters(fleet, 'controller')['key_file'] == str(key)
    assert node_parameters(fleet, 'drone', 'uav0')['pegasus_image_publisher']['key_file'] == str(key)


def test_simulated_drones_stand_4_m_apart_with_their_own_heading_error_and_seed():
    fleet = sim_fleet(7, origin=(47.0, 8.0, 400.0))
    frame = EnuFrame(47.0, 8.0, 400.0)
    values = [node_parameters(fleet, 'sim_uav', name) for name in fleet.names]
    for i, value in enumerate(values):
        east, north, _ = frame.enu_from_geodetic(value['home_lat'], value['home_lon'], 400.0)
        assert math.isclose(east, 4.0 * i, abs_tol=0.01) and math.isclose(north, 2.0, abs_tol=0.01)
        assert (value['origin_lat'], value['origin_lon'], value['origin_alt'], value['home_alt']) == \
            (47.0, 8.0, 400.0, 400.0)
        assert value['seed'] == i and value['rtl_return_alt'] == fleet.drones[i].rtl_altitude
    assert [v['heading_error_deg'] for v in values] == [2.5, -3.0, 4.0, -1.5, 3.5, 2.5, -3.0]


# -- files written at start -------------------------------------------------------------------------------------

def test_params_out_writes_what_rosparam_loads_and_prints_its_path(tmp_path, capsys):
    fleet_file = tmp_path / 'fleet.yaml'
    assert run(['sim', '2', '--out', str(fleet_file)]) == 0
    capsys.readouterr()
    out = tmp_path / 'generated' / 'uav1.yaml'
    assert run(['params', str(fleet_file), 'sim_drone', 'uav1', '--out', str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert yaml.safe_load(out.read_text()) == node_parameters(load_fleet(str(fleet_file)), 'sim_drone', 'uav1')
    assert os.listdir(str(out.parent)) == ['uav1.yaml']  # no temporary left behind
    assert run(['params', str(fleet_file), 'sim_drone', 'uav9', '--out', str(tmp_path / 'x.yaml')]) == 2
    assert not (tmp_path / 'x.yaml').exists()


def test_launch_writes_one_image_client_per_drone_with_the_originals_names(tmp_path, capsys):
    import roslaunch.config
    fleet_file = tmp_path / 'fleet.yaml'
    run(['sim', '5', '--out', str(fleet_file)])
    out = tmp_path / 'image_clients.launch'
    assert run(['launch', str(fleet_file), 'image_clients', '--network', 'ns3', '--out', str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    root = ET.parse(str(out)).getroot()
    assert [g.get('ns') for g in root.findall('group')] == ['uav%d' % i for i in range(5)]
    config = roslaunch.config.load_config_default([(str(out), ['save_directory:=/srv/images'])], None)
    fleet = load_fleet(str(fleet_file))
    nodes = {n.namespace + n.name: n for n in config.nodes}
    assert sorted(nodes) == ['/uav%d/pegasus_image_subscriber' % i for i in range(5)]
    for name in fleet.names:
        node = nodes['/%s/pegasus_image_subscriber' % name]
        assert (node.package, node.type) == ('pegasus_ros', 'pegasus_image_subscriber.py')
        assert [tuple(r) for r in node.remap_args] == [('local_xy_origin', '/local_xy_origin')]
        private = {k.split('/')[-1]: p.value for k, p in config.params.items()
                   if k.startswith('/%s/pegasus_image_subscriber/' % name)}
        assert private == dict(node_parameters(fleet, 'image_subscriber', name, 'ns3'), save_directory='/srv/images')


def test_launch_writes_drone_launch_of_every_drone(tmp_path):
    fleet = sim_fleet(3)
    with pytest.raises(ValueError, match='fleet file'):
        launch_file(fleet, 'drones')  # generated, not in a file: drone.launch could not read it
    fleet_file = tmp_path / 'fleet.yaml'
    run(['sim', '3', '--out', str(fleet_file)])
    root = ET.fromstring(launch_file(load_fleet(str(fleet_file)), 'drones'))
    includes = root.findall('include')
    assert [i.get('file') for i in includes] == ['$(find pegasus_uav_ros)/launch/drone.launch'] * 3
    for i, include in enumerate(includes):
        args = {a.get('name'): a.get('value') for a in include.findall('arg')}
        assert args == {'fleet_file': str(fleet_file), 'name': 'uav%d' % i, 'sim': '$(arg sim)',
                        'output': '$(arg output)', 'generated_dir': '$(arg generated_dir)',
                        'insecure': '$(arg insecure)'}
    with pytest.raises(ValueError, match='unknown kind'):
        launch_file(fleet, 'routers')


def test_sim_takes_the_mission_launch_files_arguments_and_empty_ones_are_defaults(tmp_path, capsys):
    out = tmp_path / 'fleet.yaml'
    assert run(['sim', '2', '--out', str(out), '--network', 'ns3', '--latitude=47.5', '--longitude=',
                '--altitude=', '--flight-height=25', '--calibration-size=', '--mesh-range=60',
                '--movement=towards']) == 0
    fleet = load_fleet(str(out))
    assert (fleet.origin.latitude, fleet.origin.longitude, fleet.origin.altitude) == (47.5, 100.612743, 7.0)
    assert (fleet.survey.flight_height, fleet.survey.calibration_size, fleet.mesh.range, fleet.survey.movement) == \
        (25.0, 5.0, 60.0, 'towards')
    assert [d.command_port for d in fleet.drones] == [4444, 4445]  # the thesis' simulation ports
    with pytest.raises(SystemExit):
        run(['sim', '2', '--mesh-range=far'])
    assert run(['sim', '2', '--movement=sideways']) == 2
    assert 'survey.movement' in capsys.readouterr().err


def test_a_launch_files_insecure_false_refuses_a_drone_without_a_key(tmp_path, capsys):
    """Launch files pass their insecure argument: false (the default) stops them at load when the fleet gives a
    drone no signing key, true flies the original MD5 framing; other uses of the command do not check."""
    fleet_file = tmp_path / 'fleet.yaml'
    key = tmp_path / 'fleet.key'
    key.write_text('4' * 64)
    run(['sim', '2', '--out', str(fleet_file)])
    out = tmp_path / 'p.yaml'
    for argv in (['params', str(fleet_file), 'sim_drone', 'uav1', '--insecure=false', '--out', str(out)],
                 ['params', str(fleet_file), 'gcs', '--insecure=false'],
                 ['launch', str(fleet_file), 'image_clients', '--insecure=false', '--out', str(out)]):
        capsys.readouterr()
        assert run(argv) == 2
        assert 'no signing key for uav' in capsys.readouterr().err and not out.exists()
    assert run(['params', str(fleet_file), 'sim_drone', 'uav1', '--insecure=true']) == 0
    assert run(['params', str(fleet_file), 'planner', '--insecure=false']) == 0  # the planner signs nothing
    assert run(['params', str(fleet_file), 'commander', 'uav1']) == 0
    run(['sim', '2', '--out', str(fleet_file), '--key-file=%s' % key])
    capsys.readouterr()
    assert run(['params', str(fleet_file), 'gcs', '--insecure=false']) == 0
    gcs = yaml.safe_load(capsys.readouterr().out)
    assert gcs['pegasus_controller']['key_file'] == str(key) and 'agent_key_files' not in gcs['pegasus_controller']
    bundle = node_parameters(load_fleet(str(fleet_file)), 'sim_drone', 'uav1')
    assert (bundle['pegasus_commander']['index'], bundle['pegasus_commander']['key_file']) == (1, str(key))
    assert bundle['pegasus_image_publisher']['index'] == 1


def test_a_drone_with_its_own_key_gets_it_on_the_controllers_link(tmp_path):
    own = tmp_path / 'uav1.key'
    own.write_text('5' * 64)
    document = yaml.safe_load(open(EXAMPLE))
    document['drones'][1]['key_file'] = str(own)
    fleet = parse_fleet(document, CONFIG)
    controller = node_parameters(fleet, 'controller')
    assert 'key_file' not in controller and controller['agent_key_files'] == {'uav1': str(own)}
    assert node_parameters(fleet, 'image_subscriber', 'uav1')['key_file'] == str(own)
    assert 'key_file' not in node_parameters(fleet, 'image_subscriber', 'uav0')


@pytest.mark.parametrize('network', ['direct', 'ns3'])
def test_sim_host_hosts_the_drones_sim_drone_describes(tmp_path, network):
    """The fleet's simulated drones in one pegasus_sim_fleet process: drone i of the host has the ports, RTL
    altitude, camera, key and home of the fleet's drone i (what drone.launch sim:=true gives it)."""
    from pegasus_uav_ros.geodesy import offset_geodetic
    from pegasus_uav_ros.nodes.sim_fleet_node import HOME_EAST_STEP, HOME_NORTH, SimFleetOptions
    fleet_file, key = tmp_path / 'fleet.yaml', tmp_path / 'fleet.key'
    key.write_text('4' * 64)
    run(['sim', '7', '--out', str(fleet_file), '--network', network, '--key-file=%s' % key,
         '--latitude=47.5', '--longitude=8.25', '--altitude=400'])
    fleet = load_fleet(str(fleet_file))
    host = node_parameters(fleet, 'sim_host')
    options = SimFleetOptions(**host)
    options.validate()
    assert (options.count, options.first, options.key_file) == (7, 0, str(key))
    for drone in fleet.drones:
        bundle = node_parameters(fleet, 'sim_drone', drone.name)
        i = drone.index
        assert drone.name == 'uav%d' % i
        assert options.commander_port + i == bundle['pegasus_commander']['udp_port']
        assert options.image_port + i == bundle['pegasus_image_publisher']['udp_port']
        assert options.key_file == bundle['pegasus_commander']['key_file'] == bundle['pegasus_image_publisher'][
            'key_file']
        uav = bundle['pegasus_sim_uav']
        assert options.rtl_return_alt + i * options.rtl_return_alt_step == pytest.approx(uav['rtl_return_alt'])
        assert (options.origin_lat, options.origin_lon, options.origin_alt) == (
            uav['origin_lat'], uav['origin_lon'], uav['origin_alt'])
        home = offset_geodetic(options.origin_lat, options.origin_lon, HOME_EAST_STEP * i, HOME_NORTH)
        assert home == pytest.approx((uav['home_lat'], uav['home_lon']), abs=1e-9)
        assert options.camera_file == bundle['pegasus_sim_camera']['camera_file']


def test_launch_writes_the_sim_host_and_refuses_what_it_cannot_host(tmp_path, capsys):
    import roslaunch.config
    fleet_file, key = tmp_path / 'fleet.yaml', tmp_path / 'fleet.key'
    key.write_text('4' * 64)
    out = tmp_path / 'drones.launch'
    run(['sim', '4', '--out', str(fleet_file)])
    capsys.readouterr()
    assert run(['launch', str(fleet_file), 'sim_host', '--insecure=false', '--out', str(out)]) == 2
    assert 'no signing key for uav0' in capsys.readouterr().err and not out.exists()
    run(['sim', '4', '--out', str(fleet_file), '--key-file=%s' % key])
    assert run(['launch', str(fleet_file), 'sim_host', '--insecure=false', '--out', str(out)]) == 0
    config = roslaunch.config.load_config_default([(str(out), ['output:=screen', 'insecure:=false'])], None)
    assert [(n.namespace + n.name, n.package, n.type) for n in config.nodes] == [
        ('/pegasus_sim_fleet', 'pegasus_uav_ros', 'pegasus_sim_fleet.py')]
    private = {k.split('/')[-1]: p.value for k, p in config.params.items() if k.startswith('/pegasus_sim_fleet/')}
    assert private == node_parameters(load_fleet(str(fleet_file)), 'sim_host')
    document = yaml.safe_load(fleet_file.read_text())
    for change, reason in ((lambda d: d['drones'][2].update(name='scout'), 'names drone i uav<i>'),
                           (lambda d: d['drones'][3].update(image_port=7500), 'image servers\' ports'),
                           (lambda d: d['drones'][1].update(key_file=str(key) + '.other'), 'key files')):
        changed = yaml.safe_load(yaml.safe_dump(document))
        change(changed)
        if 'key_file' in changed['drones'][1]:
            (tmp_path / 'fleet.key.other').write_text('5' * 64)
        with pytest.raises(ValueError, match=reason + '.*sim_host:=false'):
            node_parameters(parse_fleet(changed, str(tmp_path)), 'sim_host')


def test_launch_writes_the_image_clients_hosted_in_one_process(tmp_path, capsys):
    """image_clients_host: one /pegasus_image_clients node whose ~clients are the per-drone clients' parameters."""
    import roslaunch.config
    fleet_file, key = tmp_path / 'fleet.yaml', tmp_path / 'fleet.key'
    key.write_text('4' * 64)
    out = tmp_path / 'image_clients.launch'
    run(['sim', '4', '--out', str(fleet_file), '--network', 'ns3'])
    capsys.readouterr()
    assert run(['launch', str(fleet_file), 'image_clients_host', '--insecure=false', '--out', str(out)]) == 2
    assert 'no signing key for uav0' in capsys.readouterr().err and not out.exists()
    run(['sim', '4', '--out', str(fleet_file), '--network', 'ns3', '--key-file=%s' % key])
    assert run(['launch', str(fleet_file), 'image_clients_host', '--network', 'ns3', '--insecure=false',
                '--out', str(out)]) == 0
    config = roslaunch.config.load_config_default([(str(out), ['save_directory:=/srv/images'])], None)
    assert [(n.namespace + n.name, n.package, n.type) for n in config.nodes] == [
        ('/pegasus_image_clients', 'pegasus_ros', 'pegasus_image_clients.py')]
    fleet = load_fleet(str(fleet_file))
    assert config.params['/pegasus_image_clients/clients'].value == [
        node_parameters(fleet, 'image_subscriber', name, 'ns3') for name in fleet.names]
    assert config.params['/pegasus_image_clients/save_directory'].value == '/srv/images'
