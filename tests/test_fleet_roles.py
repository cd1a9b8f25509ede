"""The fleet's role table (pegasus_uav_ros.fleet.launch) against the nodes: every parameter a role gives is one
its node reads (its ParameterSets), mavros' and gscam's are theirs (mavros 1.x node.launch, gscam's README), and
each bundle holds its nodes' roles under the node names of the bring-up launch files. The signing key
(``key_file``) goes to the four nodes the signed framing runs in (doc/security.md)."""
import importlib
import os

import pytest
import yaml

from pegasus_uav_ros.fleet import load_fleet, node_parameters, parse_fleet, sim_fleet
from pegasus_uav_ros.fleet.launch import DRONE_ROLES, GCS_ROLES

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE = os.path.join(ROOT, 'pegasus_ros', 'config', 'fleet.yaml')
NODE_MODULES = {
    'commander': 'pegasus_uav_ros.nodes.commander_node',
    'image_publisher': 'pegasus_uav_ros.nodes.image_publisher_node',
    'sim_uav': 'pegasus_uav_ros.nodes.sim_uav_node',
    'sim_camera': 'pegasus_uav_ros.nodes.sim_camera_node',
    'image_subscriber': 'pegasus_ros.nodes.image_subscriber_node',
    'planner': 'pegasus_ros.nodes.planner_node',
    'controller': 'pegasus_ros.nodes.controller_node',
    'mission': 'pegasus_ros.nodes.mission_runner_node',
    'map_builder': 'pegasus_ros.nodes.map_builder_node',
    'net_sim': 'pegasus_ros.nodes.net_sim_node',
    'origin': 'pegasus_ros.nodes.origin_node',
    'display': 'pegasus_ros.nodes.display_node',
    'live_map': 'pegasus_ros.nodes.live_map_node',
}
EXTERNAL = {  # the parameters of nodes of other packages that the fleet sets
    'mavros': {'fcu_url', 'gcs_url', 'target_system_id', 'target_component_id', 'fcu_protocol'},
    'gscam': {'gscam_config', 'camera_name', 'camera_info_url', 'frame_id', 'sync_sink', 'reopen_on_eof'},
}
SIGNED = {'commander', 'image_publisher', 'controller', 'image_subscriber'}
BUNDLES = {
    'drone': {'mavros': 'mavros', 'gscam': 'gscam', 'pegasus_commander': 'commander',
              'pegasus_image_publisher': 'image_publisher'},
    'sim_drone': {'pegasus_sim_uav': 'sim_uav', 'pegasus_sim_camera': 'sim_camera',
                  'pegasus_commander': 'commander', 'pegasus_image_publisher': 'image_publisher'},
    'gcs': {'pegasus_planner': 'planner', 'pegasus_controller': 'controller', 'pegasus_mission': 'mission',
            'pegasus_map_builder': 'map_builder', 'pegasus_origin': 'origin', 'pegasus_display': 'display',
            'pegasus_live_map': 'live_map'},
}


def node_parameter_names(role):
    if role in EXTERNAL:
        return EXTERNAL[role]
    module = importlib.import_module(NODE_MODULES[role])
    return {name for parameters in module.PARAMETERS for name in parameters.parameter_names()}


@pytest.fixture(scope='module')
def fleets(tmp_path_factory):
    """The example fleet with a key and a camera grid, and a simulated one (every role's optional values)."""
    folder = tmp_path_factory.mktemp('roles')
    (folder / 'fleet.key').write_text('3' * 64)
    document = yaml.safe_load(open(EXAMPLE))
    document['key_file'] = 'fleet.key'
    document['origin'] = {'latitude': 47.0, 'longitude': 8.0, 'altitude': 400.0}
    document['survey'].pop('grid_size')
    document['survey']['camera'] = {'calibration': 'package://pegasus_uav_ros/calibration/mobius.yaml'}
    return [parse_fleet(document, str(folder)), load_fleet(EXAMPLE), sim_fleet(3, key_file=str(folder / 'fleet.key'))]


@pytest.mark.parametrize('role', sorted((set(DRONE_ROLES) | set(GCS_ROLES)) - set(BUNDLES)))
def test_every_parameter_a_role_gives_is_one_its_node_reads(role, fleets):
    known = node_parameter_names(role)
    for fleet in fleets:
        if role == 'net_sim' and fleet is not fleets[2]:
            continue  # the emulator carries a fleet on this machine only
        values = node_parameters(fleet, role, fleet.names[-1] if role in DRONE_ROLES else None)
        given = set(values)
        assert given <= known, '%s gives %s, which %s does not read' % (role, sorted(given - known), role)
        if role in SIGNED and fleet.key_file:
            assert values['key_file'] == fleet.key_file


@pytest.mark.parametrize('bundle', sorted(BUNDLES))
def test_a_bundle_holds_its_nodes_roles_under_the_launch_files_node_names(bundle, fleets):
    fleet = fleets[0]
    name = None if bundle == 'gcs' else fleet.names[0]
    values = node_parameters(fleet, bundle, name)
    assert set(values) == set(BUNDLES[bundle])
    for node, role in BUNDLES[bundle].items():
        assert values[node] == node_parameters(fleet, role, name)
