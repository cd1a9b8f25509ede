"""What each node of a fleet gets from the fleet file: its private parameters, by role.

:func:`node_parameters` answers "the parameters of node ROLE (for drone NAME)" as a dict, and
``pegasus_fleet.py params FLEET ROLE [NAME]`` prints it as YAML, so that a launch file loads a node's parameters
from the fleet file at parse time, before anything starts (a malformed fleet file fails the command, and
roslaunch stops with its message)::

    <group ns="$(arg name)">
      <param name="pegasus_commander" type="yaml"
             command="rosrun pegasus_uav_ros pegasus_fleet.py params $(arg fleet_file) commander $(arg name)"/>
      <node pkg="pegasus_uav_ros" type="pegasus_commander.py" name="pegasus_commander"/>
    </group>

(a dict-valued ``<param>`` named after the node sets the node's private parameters). Drone roles need the drone's
name; GCS roles do not, except ``image_subscriber`` (one per drone). Names are relative: each drone's nodes run
in ``<group ns="NAME">`` with mavros in ``NAME/mavros`` and the camera in ``NAME/camera``. The drone roles get
the drone's ``index`` (its position in the file, as in the controller's ``agents``): the signed framing names
each drone by it, whatever the drone's name. The signing key: the drone's own ``key_file`` or the fleet's, for
the commander, the image server, the image client and the controller (``key_file``, and ``agent_key_files`` for
drones with keys of their own).

The bundle roles give every node of one computer at once, keyed by node name, for one file that a launch file
loads with ``<rosparam command="load">`` (``pegasus_fleet.py params FLEET ROLE [NAME] --out FILE`` writes it and
prints its path): ``drone`` (a real drone's mavros, gscam, commander and image publisher, by the node names of
``drone.launch``), ``sim_drone`` (the simulated drone's PX4 and camera stand-ins instead of mavros and gscam) and
``gcs`` (planner, controller, mission runner, map builder, and the operator station's origin and display, by
the node names of ``gcs.launch``). roslaunch's
``<rosparam>`` adds a dict's values one by one to what is there (a dict-valued ``<param>`` replaces the whole
namespace, and roslaunch warns about any other parameter under it), and a later value of a parameter replaces an
earlier one: loaded after mavros' px4.launch, the file gives mavros the fleet's ``fcu_url`` and
``target_system_id``, and loaded after operator_station.launch, the origin and display the fleet's.

The fleet role ``sim_host`` gives the simulated drones of the whole fleet hosted in one process
(``pegasus_sim_fleet.py``: each drone still its own pegasus_sim_uav, pegasus_sim_camera, pegasus_commander and
pegasus_image_publisher to everything else): the parameters that make its drones those ``sim_drone`` describes
(names ``uav<index>``, ports, homes, RTL altitudes, camera, key). A fleet the host cannot reproduce (another name,
ports that do not follow the index, different keys, cameras or addresses) is refused with the reason: start
its drones one process set each (``drone.launch sim:=true``).

``network='ns3'``: the GCS's roles (controller, image clients) address the drones through the mesh emulator's
ports (:mod:`.emulation`); the role ``net_sim`` gives the emulator its drones and proxy table. The drones'
roles do not change: a drone never knows the emulator is there.
"""
import yaml

from .emulation import EMULATOR_HOST, emulator_ports, proxy_table
from .schema import THESIS_ORIGIN

MAVROS_NAMESPACE = 'mavros'
CAMERA_TOPIC = 'camera/image_raw'
NETWORKS = ('direct', 'ns3')

# the node names of drone.launch (in the drone's namespace) and gcs.launch (in the GCS's): the keys of the
# bundle roles and the names every test and document uses
MAVROS_NODE = 'mavros'  # mavros' px4.launch names its node so: its topics are NAME/mavros/...
GSCAM_NODE = 'gscam'    # gscam publishes camera/image_raw and camera/camera_info in its namespace
COMMANDER_NODE = 'pegasus_commander'
IMAGE_PUBLISHER_NODE = 'pegasus_image_publisher'
SIM_UAV_NODE = 'pegasus_sim_uav'
SIM_CAMERA_NODE = 'pegasus_sim_camera'
IMAGE_SUBSCRIBER_NODE = 'pegasus_image_subscriber'
PLANNER_NODE, CONTROLLER_NODE = 'pegasus_planner', 'pegasus_controller'
MISSION_NODE, MAP_BUILDER_NODE = 'pegasus_mission', 'pegasus_map_builder'
ORIGIN_NODE, DISPLAY_NODE = 'pegasus_origin', 'pegasus_display'  # the operator's station
LIVE_MAP_NODE = 'pegasus_live_map'
FLEET_ORIGIN = 'fleet'  # the name of the fleet's origin among pegasus_origin's local_xy_origins

# The simulated drones' layout (as sim_uav.launch's): drone i's home 4 m east per index and 2 m north of the
# origin, a local frame turned by a few degrees (an EKF's heading error), GPS noise seeded by the index.
SIM_HOME_EAST_STEP, SIM_HOME_NORTH = 4.0, 2.0
SIM_HEADING_ERRORS_DEG = (2.5, -3.0, 4.0, -1.5, 3.5)
SIM_FLEET_NODE = 'pegasus_sim_fleet'  # the host of a simulated fleet (sim_host)


def _with_key(values, fleet, drone):
    """``values`` with the drone's signing key (``~key_file`` of the commander, the image publisher and the
    GCS's image client), when the fleet has one."""
    key = fleet.key_file_of(drone)
    if key:
        values['key_file'] = key
    return values


def _mavros(fleet, drone, network):
    # mavros' own parameter names (node.launch sets them from px4.launch's fcu_url and tgt_system arguments)
    return {'fcu_url': drone.fcu_url, 'target_system_id': drone.system_id}


def _camera_name(drone):
    """The calibration file's camera_name (camera_info_manager warns when gscam's differs), else the drone's."""
    if drone.camera.calibration:
        try:
            with open(drone.camera.calibration) as stream:
                document = yaml.safe_load(stream)
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
            document = None
        name = document.get('camera_name') if isinstance(document, dict) else None
        if isinstance(name, str) and name:
            return name
    return drone.name


def _gscam(fleet, drone, network):
    return {'gscam_config': drone.camera.pipeline, 'camera_name': _camera_name(drone),
            'camera_info_url': drone.camera.camera_info_url, 'frame_id': drone.camera.frame_id}


def _commander(fleet, drone, network):
    return _with_key({'udp_port': drone.command_port, 'mavros_namespace': MAVROS_NAMESPACE, 'index': drone.index},
                     fleet, drone)


def _image_publisher(fleet, drone, network):
    values = {'udp_port': drone.image_port, 'mavros_namespace': MAVROS_NAMESPACE, 'camera_topic': CAMERA_TOPIC,
              'index': drone.index}
    if drone.camera.calibration:
        values['camera_info_file'] = drone.camera.calibration
    return _with_key(values, fleet, drone)


def _sim_uav(fleet, drone, network):
    from pegasus_uav_ros.geodesy import offset_geodetic  # pyproj: only where a simulated drone is asked for
    origin = THESIS_ORIGIN if fleet.origin.auto else (fleet.origin.latitude, fleet.origin.longitude,
                                                      fleet.origin.altitude)
    home_lat, home_lon = offset_geodetic(origin[0], origin[1], SIM_HOME_EAST_STEP * drone.index, SIM_HOME_NORTH)
    values = {'home_lat': home_lat, 'home_lon': home_lon, 'home_alt': origin[2],
              'heading_error_deg': SIM_HEADING_ERRORS_DEG[drone.index % len(SIM_HEADING_ERRORS_DEG)],
              'rtl_return_alt': drone.rtl_altitude, 'seed': drone.index}
    if not fleet.origin.auto:
        values.update(origin_lat=origin[0], origin_lon=origin[1], origin_alt=origin[2])
    return values


def _sim_camera(fleet, drone, network):
    return {'camera_file': drone.camera.calibration} if drone.camera.calibration else {}


def _image_subscriber(fleet, drone, network):
    if network == 'ns3':
        address, remote_port = EMULATOR_HOST, emulator_ports(fleet)[drone.name].station_image
    else:
        address, remote_port = drone.address, drone.image_port
    values = {'agent_name': drone.name, 'agent_ip': address, 'agent_remote_port': remote_port,
              'udp_port': drone.gcs_image_port, 'index': drone.index}
    return _with_key(values, fleet, drone)


def _drone(fleet, drone, network):
    return {MAVROS_NODE: _mavros(fleet, drone, network), GSCAM_NODE: _gscam(fleet, drone, network),
            COMMANDER_NODE: _commander(fleet, drone, network),
            IMAGE_PUBLISHER_NODE: _image_publisher(fleet, drone, network)}


def _sim_drone(fleet, drone, network):
    return {SIM_UAV_NODE: _sim_uav(fleet, drone, network), SIM_CAMERA_NODE: _sim_camera(fleet, drone, network),
            COMMANDER_NODE: _commander(fleet, drone, network),
            IMAGE_PUBLISHER_NODE: _image_publisher(fleet, drone, network)}


def _same(values, what):
    """The one value of ``values`` (ValueError naming ``what`` when they differ)."""
    if len(set(values)) != 1:
        raise ValueError('%s differ between the drones (%s)' % (what, ', '.join(sorted(map(str, set(values))))))
    return values[0]


def _step(values, what):
    """(first, step) of ``values`` when value i is first + i * step (ValueError naming ``what`` otherwise)."""
    first = values[0]
    step = values[1] - first if len(values) > 1 else 0.0
    if any(abs(value - (first + i * step)) > 1e-6 for i, value in enumerate(values)):
        raise ValueError('%s do not grow by the same step per drone (%s)' % (what, ', '.join(map(str, values))))
    return first, step


def _sim_host(fleet, network):
    try:
        names = [d.name for d in fleet.drones]
        expected = ['uav%d' % d.index for d in fleet.drones]
        if names != expected or fleet.drones[0].index != 0:
            raise ValueError('the host names drone i uav<i>, the fleet has %s' % ', '.join(names))
        command_port, command_step = _step([d.command_port for d in fleet.drones], 'the commanders\' ports')
        image_port, image_step = _step([d.image_port for d in fleet.drones], 'the image servers\' ports')
        if len(fleet.drones) > 1 and (command_step, image_step) != (1, 1):
            raise ValueError('the host gives drone i the ports base + i, the fleet has steps %g and %g'
                             % (command_step, image_step))
        rtl, rtl_step = _step([d.rtl_altitude for d in fleet.drones], 'the RTL altitudes')
        key = _same([fleet.key_file_of(d) or '' for d in fleet.drones], 'the key files')
        calibration = _same([d.camera.calibration or '' for d in fleet.drones], 'the camera calibrations')
        _same([d.address for d in fleet.drones], 'the addresses')
    except ValueError as exc:
        raise ValueError('this fleet cannot be hosted in one process: %s; start one process set per drone '
                         '(sim_host:=false)' % exc)
    values = {'count': len(fleet.drones), 'commander_port': int(command_port), 'image_port': int(image_port),
              'rtl_return_alt': float(rtl), 'rtl_return_alt_step': float(rtl_step)}
    if not fleet.origin.auto:
        values.update(origin_lat=fleet.origin.latitude, origin_lon=fleet.origin.longitude,
                      origin_alt=fleet.origin.altitude)
    if calibration:
        values['camera_file'] = calibration
    if key:
        values['key_file'] = key
    return values


def _planner(fleet, network):
    survey, mesh = fleet.survey, fleet.mesh
    values = {'agents': fleet.names, 'agents_hover_height': survey.flight_height, 'mesh_distance': mesh.range,
              'mesh_constraint': mesh.rule, 'station_distance': mesh.station_distance,
              # the controller's square (the plan's figures) and its altitude stagger (the plan's mesh links,
              # its check and its figures)
              'calibration_size': survey.calibration_size, 'altitude_step': survey.altitude_step}
    if survey.camera:
        values.update(camera_file=survey.camera.calibration, front_overlap=survey.camera.front_overlap,
                      side_overlap=survey.camera.side_overlap)
    else:
        values['grid_size'] = survey.grid_size
        if fleet.drones[0].camera.calibration:
            values['stats_camera_file'] = fleet.drones[0].camera.calibration
    return values


def _controller(fleet, network):
    if network == 'ns3':
        links = emulator_ports(fleet)
        targets = {d.name: [EMULATOR_HOST, links[d.name].station_control] for d in fleet.drones}
    else:
        targets = {d.name: [d.address, d.command_port] for d in fleet.drones}
    values = {'agents': [[d.name, targets[d.name], d.gcs_command_port] for d in fleet.drones],
              'agents_hover_height': fleet.survey.flight_height, 'calibration_size': fleet.survey.calibration_size,
              'movement': fleet.survey.movement, 'altitude_step': fleet.survey.altitude_step}
    if fleet.key_file:
        values['key_file'] = fleet.key_file
    own = {d.name: d.key_file for d in fleet.drones if d.key_file and d.key_file != fleet.key_file}
    if own:
        values['agent_key_files'] = own
    return values


def _mission(fleet, network):
    if fleet.origin.auto:
        # the origin comes from the GCS's GPS (the operator station's origin node), not from the mission runner
        return {'publish_origin': False}
    return {'origin_latitude': fleet.origin.latitude, 'origin_longitude': fleet.origin.longitude,
            'origin_altitude': fleet.origin.altitude}


def _origin(fleet, network):
    # swri_transform_util's initialize_origin contract (pegasus_origin): a named origin, or auto (the GCS's GPS)
    if fleet.origin.auto:
        return {'local_xy_origin': 'auto'}
    return {'local_xy_origin': FLEET_ORIGIN,
            'local_xy_origins': [{'name': FLEET_ORIGIN, 'latitude': fleet.origin.latitude,
                                  'longitude': fleet.origin.longitude, 'altitude': fleet.origin.altitude,
                                  'heading': 0.0}]}


def _display(fleet, network):
    camera = _survey_camera(fleet)
    return {'agents': fleet.names, 'mesh_distance': fleet.mesh.range, 'camera_file': camera or ''}


def _survey_camera(fleet):
    return fleet.survey.camera.calibration if fleet.survey.camera else fleet.drones[0].camera.calibration


def _live_map(fleet, network):
    camera = _survey_camera(fleet)
    return dict({'agents': fleet.names}, **({'camera_file': camera} if camera else {}))


def _map_builder(fleet, network):
    files = ['%s=%s' % (d.name, d.camera.calibration) for d in fleet.drones if d.camera.calibration]
    return {'camera_files': files} if files else {}


def _net_sim(fleet, network):
    return {'drones': fleet.names, 'proxy_table': proxy_table(fleet)}


def _gcs(fleet, network):
    return {PLANNER_NODE: _planner(fleet, network), CONTROLLER_NODE: _controller(fleet, network),
            MISSION_NODE: _mission(fleet, network), MAP_BUILDER_NODE: _map_builder(fleet, network),
            ORIGIN_NODE: _origin(fleet, network), DISPLAY_NODE: _display(fleet, network),
            LIVE_MAP_NODE: _live_map(fleet, network)}


# role -> the function giving its parameters
DRONE_ROLES = {'mavros': _mavros, 'gscam': _gscam, 'commander': _commander, 'image_publisher': _image_publisher,
               'sim_uav': _sim_uav, 'sim_camera': _sim_camera, 'image_subscriber': _image_subscriber,
               'drone': _drone, 'sim_drone': _sim_drone}
GCS_ROLES = {'planner': _planner, 'controller': _controller, 'mission': _mission, 'map_builder': _map_builder,
             'origin': _origin, 'display': _display, 'live_map': _live_map, 'net_sim': _net_sim, 'gcs': _gcs}
# roles of every drone at once (the host of a simulated fleet): no drone name, every drone's files
FLEET_ROLES = {'sim_host': _sim_host}
ROLES = sorted(list(DRONE_ROLES) + list(GCS_ROLES) + list(FLEET_ROLES))
# the roles whose nodes run the signed framing (directly or in a bundle)
SIGNED_ROLES = {'commander', 'image_publisher', 'image_subscriber', 'controller', 'drone', 'sim_drone', 'gcs',
                'sim_host'}
# the roles a GCS computes (it holds every drone's files, not a drone's only)
GCS_SIDE_ROLES = set(GCS_ROLES) | {'image_subscriber'}


def node_parameters(fleet, role, drone_name=None, network='direct'):
    """The private parameters of the node playing ``role`` (for the drone ``drone_name`` when the role is a
    drone's), its traffic ``network`` ``direct`` or through the mesh emulator (``ns3``); ``ValueError`` for an
    unknown role or network, a missing or unknown drone, a fleet the emulator cannot carry."""
    if network not in NETWORKS:
        raise ValueError('unknown network %r (networks: %s)' % (network, ', '.join(NETWORKS)))
    if role in GCS_ROLES or role in FLEET_ROLES:
        if drone_name is not None:
            raise ValueError('role %s is the %s: it takes no drone name'
                             % (role, 'GCS\'s' if role in GCS_ROLES else 'whole fleet\'s'))
        return dict(GCS_ROLES, **FLEET_ROLES)[role](fleet, network)
    if role not in DRONE_ROLES:
        raise ValueError('unknown role %r (roles: %s)' % (role, ', '.join(ROLES)))
    if drone_name is None:
        raise ValueError('role %s needs the drone\'s name (one of %s)' % (role, ', '.join(fleet.names)))
    try:
        drone = fleet.drone(drone_name)
    except KeyError as exc:
        raise ValueError(exc.args[0])
    return DRONE_ROLES[role](fleet, drone, network)
