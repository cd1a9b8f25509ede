"""pegasus_fleet_params.py: each drone's PX4 parameters from the fleet file and the region, in QGroundControl's
parameter-file format that mavros' mavparam also loads; and the fleet's GCS parameters as the GCS's own
configuration classes accept them (no roscore)."""
import copy
import csv
import dataclasses
import json
import os

import yaml

from pegasus_ros.motion.config import MOVEMENTS, MissionConfig
from pegasus_ros.network.proxy_table import STATION
from pegasus_ros.planning import config as planner_config
from pegasus_ros.planning.stats import FlightModel
from pegasus_ros.px4.cli import run
from pegasus_ros.px4.params import INT32, PX4_TYPES, REAL32, drone_parameters, format_value
from pegasus_uav_ros.fleet import node_parameters, parse_fleet, schema, sim_fleet

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(os.path.dirname(HERE), 'config')
SQUARE = os.path.join(CONFIG, 'sample_region.yaml')  # 50 x 50 m, the station at the corner (0, 0)

FLEET = {'origin': {'latitude': 14.081104, 'longitude': 100.612743, 'altitude': 7.0},
         'gcs': {'address': '10.0.0.1'},
         'drones': [{'name': 'uav0', 'address': '10.0.0.10'}, {'name': 'uav1', 'address': '10.0.0.11'},
                    {'name': 'uav2', 'address': '10.0.0.12'}]}


def read_like_mavparam(text):
    """Rows as mavros' mavparam reads a QGroundControl file (mavros/param.py QGroundControlParam.read: tab
    separated, '#' lines skipped, exactly five fields, a value with a '.' is a float, else an int)."""
    class Dialect(csv.Dialect):
        delimiter, doublequote, skipinitialspace, lineterminator, quoting = '\t', False, True, '\n', csv.QUOTE_NONE

    rows = []
    for data in csv.reader(text.splitlines(), Dialect):
        if data[0].startswith('#'):  # an empty line would raise here, as in mavparam
            continue
        assert len(data) == 5, data
        rows.append((data[2].strip(), float(data[3]) if '.' in data[3] else int(data[3])))
    return rows


def write_fleet(tmp_path, document):
    path = tmp_path / 'fleet.yaml'
    path.write_text(yaml.safe_dump(document))
    return str(path)


def generate(tmp_path, document, *options):
    out = tmp_path / 'params'
    assert run([write_fleet(tmp_path, document), '--out', str(out)] + list(options)) == 0
    return {name: (out / name).read_text() for name in sorted(os.listdir(str(out)))}


def values(text):
    return dict(read_like_mavparam(text))


def test_one_file_per_drone_with_the_fleets_values(tmp_path):
    files = generate(tmp_path, FLEET, '--region', SQUARE)
    assert sorted(files) == ['uav0.params', 'uav1.params', 'uav2.params']
    # drones fly at 20, 22, 24 m: they return 5 m above the highest, 5 m apart; the square's far corner is
    # 70.7 m from the GCS (the 3-drone chain's 120 m does not bind), plus the 10 m margin
    assert values(files['uav0.params']) == {
        'MAV_SYS_ID': 1, 'RTL_RETURN_ALT': 29.0, 'COM_OBL_RC_ACT': 3, 'COM_RC_IN_MODE': 4, 'COM_LOW_BAT_ACT': 3,
        'GF_ACTION': 3, 'GF_MAX_HOR_DIST': 81.0, 'GF_MAX_VER_DIST': 39.0}
    assert values(files['uav2.params']) == {
        'MAV_SYS_ID': 3, 'RTL_RETURN_ALT': 39.0, 'COM_OBL_RC_ACT': 3, 'COM_RC_IN_MODE': 4, 'COM_LOW_BAT_ACT': 3,
        'GF_ACTION': 3, 'GF_MAX_HOR_DIST': 81.0, 'GF_MAX_VER_DIST': 49.0}


def test_the_file_is_qgroundcontrols_format_with_a_reason_above_each_value(tmp_path):
    text = generate(tmp_path, FLEET, '--region', SQUARE)['uav1.params']
    lines = text.splitlines()
    assert lines[0] == '# Onboard parameters for Vehicle 1'
    assert '# Vehicle-Id Component-Id Name Value Type' in lines
    assert '' not in lines and text.endswith('\n')
    rows = [line.split('\t') for line in lines if not line.startswith('#')]
    assert rows[0] == ['1', '1', 'MAV_SYS_ID', '2', '6']
    assert ['1', '1', 'RTL_RETURN_ALT', '34.0', '9'] in rows
    for k, line in enumerate(lines):
        if not line.startswith('#'):
            name = line.split('\t')[2]
            assert lines[k - 1].startswith('# %s: ' % name)  # the reason, right above
            assert int(line.split('\t')[4]) == PX4_TYPES[name]
    assert 'the region\'s farthest corner is 70.7 m from the GCS, plus a margin of 10 m' in text
    assert 'uav1 flies at 22 m (the fleet\'s highest 24 m), returns at 34 m (others: uav0 29 m, uav2 39 m)' in text
    assert 'PX4 documentation' in text


def test_the_vehicle_id_column_is_the_vehicles_system_id_at_load_time(tmp_path):
    text = generate(tmp_path, FLEET, '--vehicle-id', 'fleet')['uav2.params']
    assert text.splitlines()[0] == '# Onboard parameters for Vehicle 3'
    assert {line.split('\t')[0] for line in text.splitlines() if not line.startswith('#')} == {'3'}


def test_a_safety_pilot_keeps_the_rc_input(tmp_path):
    assert 'COM_RC_IN_MODE' not in values(generate(tmp_path, FLEET, '--with-rc')['uav0.params'])


def test_without_a_region_the_mesh_rule_bounds_the_fence():
    for rule, expected in (('connected', 3 * 40 + 10), ('pairwise', 2 * 40 + 10)):
        document = copy.deepcopy(FLEET)
        document['mesh'] = {'rule': rule}
        fleet = parse_fleet(document, '/')
        fence = {p.name: p.value for p in drone_parameters(fleet, fleet.drones[0])}['GF_MAX_HOR_DIST']
        assert fence == expected
    one = parse_fleet(dict(FLEET, drones=FLEET['drones'][:1], mesh={'rule': 'pairwise', 'range': 60}), '/')
    assert {p.name: p.value for p in drone_parameters(one, one.drones[0])}['GF_MAX_HOR_DIST'] == 70.0


def test_the_mesh_bounds_a_region_that_reaches_farther():
    one = parse_fleet(dict(FLEET, drones=FLEET['drones'][:1]), '/')
    parameters = {p.name: p for p in drone_parameters(one, one.drones[0], polygon=[(0, 0), (200, 0), (0, 200)])}
    assert parameters['GF_MAX_HOR_DIST'].value == 40 + 10
    assert 'closer than the region\'s farthest corner (200.0 m)' in parameters['GF_MAX_HOR_DIST'].reason


def test_a_geojson_region_in_longitude_latitude_gives_the_same_fence(tmp_path):
    from pegasus_uav_ros.geodesy import PegasusMapFrame
    frame = PegasusMapFrame(14.081104, 100.612743)
    ring = [list(frame.to_lat_lon(x, y))[::-1] for x, y in ((0, 0), (50, 0), (50, 50), (0, 50), (0, 0))]
    region = tmp_path / 'region.geojson'
    region.write_text(json.dumps({'type': 'Polygon', 'coordinates': [ring]}))
    assert values(generate(tmp_path, FLEET, '--region', str(region))['uav0.params'])['GF_MAX_HOR_DIST'] == 81.0


def test_refusals_exit_2_with_the_reason(tmp_path, capsys):
    original = dict(FLEET, mesh={'rule': 'original'})
    assert run([write_fleet(tmp_path, original), '--out', str(tmp_path / 'a')]) == 2
    err = capsys.readouterr().err
    assert 'mesh rule original: only one drone must stay within 40 m of the GCS' in err and '--region' in err
    assert run([write_fleet(tmp_path, original), '--out', str(tmp_path / 'b'), '--region', SQUARE]) == 0
    capsys.readouterr()
    assert run([write_fleet(tmp_path, FLEET), '--out', str(tmp_path / 'c'), '--region', '/no/region.yaml']) == 2
    assert 'region file /no/region.yaml does not exist' in capsys.readouterr().err
    bad = dict(FLEET, drones=[{'name': 'uav0'}])
    assert run([write_fleet(tmp_path, bad), '--out', str(tmp_path / 'd')]) == 2
    assert 'drones[0] (uav0).address: is required' in capsys.readouterr().err
    assert not os.path.exists(str(tmp_path / 'd'))  # nothing written for a refused fleet


def test_files_are_written_whole(tmp_path):
    generate(tmp_path, FLEET)
    assert sorted(os.listdir(str(tmp_path / 'params'))) == ['uav0.params', 'uav1.params', 'uav2.params']


def test_values_carry_their_type_in_the_text():
    assert (format_value(3, INT32), format_value(30, REAL32), format_value(29.5, REAL32)) == ('3', '30.0', '29.5')


# -- the fleet's GCS parameters and names, as the GCS's own code has them -----------------------------------------

def test_the_fleets_names_are_the_gcss():
    assert schema.MOVEMENTS == MOVEMENTS
    assert schema.MESH_RULES == planner_config.MESH_CONSTRAINTS
    assert schema.STATION_DISTANCES == planner_config.STATION_DISTANCES
    assert STATION in schema.RESERVED_NAMES


def test_the_planner_and_the_controller_accept_the_fleets_parameters():
    fleet = sim_fleet(3)
    values = node_parameters(fleet, 'planner')
    planning = {f.name for f in dataclasses.fields(planner_config.PlannerConfig)}
    planner = planner_config.PlannerConfig(**{k: v for k, v in values.items() if k in planning}).validated()
    assert (planner.agents, planner.agents_hover_height, planner.mesh_distance, planner.grid_size) == \
        (['uav0', 'uav1', 'uav2'], 30.0, 40.0, 10.0)
    # the fleet file's stagger reaches the planner, which plans against it, and the controller, which flies it
    assert planner.altitude_step == 2.0
    steep = dataclasses.replace(fleet, survey=dataclasses.replace(fleet.survey, altitude_step=3.5))
    assert planner_config.PlannerConfig(**{k: v for k, v in node_parameters(steep, 'planner').items()
                                           if k in planning}).validated().altitude_step == 3.5
    assert node_parameters(steep, 'controller')['altitude_step'] == 3.5
    # the rest: the plan's figures (the planner node's flight model)
    flight = FlightModel(**{k: v for k, v in values.items() if k not in planning}).validated()
    assert flight.calibration_size == 5.0 and flight.stats_camera_file
    controller = node_parameters(fleet, 'controller')
    agents = controller.pop('agents')
    mission = MissionConfig(hover_height=controller.pop('agents_hover_height'), **controller)
    assert (mission.hover_height, mission.calibration_size, mission.altitude_step) == (30.0, 5.0, 2.0)
    # the shape of controller.launch's agents: [[namespace, [address, port], receive port], ...]
    assert agents[2] == ['uav2', ['127.0.0.1', 8446], 5446]
