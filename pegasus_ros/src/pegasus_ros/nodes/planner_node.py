"""pegasus_planner: coverage paths for several drones over a selected polygon (thesis section 3.3.2).

The operator selects a polygon (rviz or mapviz); ``start_planning`` builds the viewpoint grid and plans one
path per drone that keeps the fleet inside mesh range (see :mod:`pegasus_ros.planning`), and publishes the
paths and markers. Each private parameter falls back to the original system's global name, so the
original's launch files work unchanged. Every name is relative: in the root namespace (planner.launch) they
are the original's ``/pegasus/...`` and ``/mapviz/region_selected``; in a namespace, a second fleet's.

:ROS Parameters:
    ``~agents`` (list of str, default [uav0, uav1, uav2]; global fallback ``pegasus_mavros_namespaces``, whose
    ``/uavN/mavros`` entries are reduced to ``uavN``): the drones' namespaces.
    ``~agents_hover_height`` (float, 20, shared with pegasus_controller; global ``agents_hover_height``): z of
    every pose, m (the thesis' simulation flew at 30).
    ``~grid_size`` (float, 10; global ``grid_size``): viewpoint cell size, m (unless the camera parameters
    below are given).
    ``~camera_file`` (str, unset), ``~front_overlap``, ``~side_overlap`` (%, unset): when all three are set,
    the cell size is the viewpoint spacing of that camera at agents_hover_height (QGroundControl's formula).
    ``~mesh_distance`` (float, 40; global ``mesh_distance``): radio range between drones and to the station, m.
    ``~control_station_position`` ([x, y], [0, 0]; global ``control_station_position``, also as the string
    "[0, 0]"): the GCS in pegasus_map.
    ``~mesh_constraint`` (connected | pairwise | original, connected), ``~station_distance`` (3d | ground, 3d).
    ``~depth_exit`` (16), ``~c_power`` (0.4), ``~retry_threshold`` (8), ``~early_exit`` (1024),
    ``~num_directions`` (9 or 4): the thesis' A* parameters (globals ``param_depth_exit``, ``param_c_power``,
    ``param_retry_threshold``, ``param_early_exit``, ``param_num_directions``).
    ``~algorithm`` (str, auto): ``auto`` (``fleet`` and, for at most 3 drones and 60 viewpoints, ``lockstep`` too,
    the better plan kept), ``fleet`` (per-drone decisions at each lockstep index, relays left behind: scales to
    fleets), ``lockstep`` (beam search over joint steps) or ``thesis`` (the thesis' iterative A*).
    ``~transition_check`` (auto | any_timing | synchronous | poses, auto): where the mesh rule must hold besides
    the poses (auto: any_timing, i.e. all the way between two lockstep poses whatever the drones' timing, for
    lockstep and fleet; poses for thesis).
    ``~beam_width`` (int, 0: chosen from the number of viewpoints), ``~time_limit_s`` (float, the planner's
    default): bounds of the lockstep search.
    ``~max_cells`` (int, 2000): refuse grids with more cells. ``~max_memory_mb`` (int, 1024): refuse, up front
    and with the reason, a problem whose planning would need more memory.
    ``~altitude_step`` (float, 2 m, pegasus_controller's): drone i flies at agents_hover_height +
    altitude_step * i; the plan's mesh links and its figures use these heights (0: one height, as the thesis).
    ``~frame_id`` (str, pegasus_map): the global map frame; polygons in other frames are transformed with tf2.
    ``~horizontal_speed`` (5 m/s), ``~climb_speed`` (3 m/s), ``~descent_speed`` (1 m/s), ``~image_time`` (3 s
    per image), ``~command_time`` (1 s per command), ``~calibration_size`` (15 m), ``~calibration_dwell`` (3 s;
    the last two are pegasus_controller's), ``~endurance_s`` (1200 s),
    ``~takeoff_positions`` ([[x, y], ...] per agent, []: at the station), ``~stats_camera_file`` (unset): the
    flight model of the plan's figures (:class:`pegasus_ros.planning.stats.FlightModel`).
:ROS Subscribers:
    ``pegasus/region_selected`` and ``mapviz/region_selected`` (geometry_msgs/PolygonStamped).
:ROS Publishers:
    ``pegasus/<agent>/path`` (nav_msgs/Path, latched), ``pegasus/grid_markers``
    (visualization_msgs/MarkerArray, latched: polygon, viewpoints, uncovered viewpoints, paths, start/end
    labels, pose indices), ``pegasus/region`` (geometry_msgs/PolygonStamped, latched: the accepted polygon in
    frame_id, echoed as soon as it is received), ``pegasus/plan/stats`` (std_msgs/String, latched): JSON figures
    of each plan (area, viewpoints, images, overlaps, mesh links, per agent poses, path length, flight time,
    battery fraction, warnings; see :func:`pegasus_ros.planning.stats.plan_stats`).
:ROS Services:
    ``start_planning`` (std_srvs/Trigger): plan for the last polygon; success false with the reason when there
    is none, it is invalid, the grid is too large or no start is feasible; the message of a success
    summarises the plan.
"""
import dataclasses
import json
import threading

import rospy
import tf2_geometry_msgs  # noqa: F401  (registers PointStamped with tf2)
import tf2_ros
from geometry_msgs.msg import Point, Point32, PointStamped, PolygonStamped, PoseStamped
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA, String
from std_srvs.srv import Trigger, TriggerResponse
from visualization_msgs.msg import Marker, MarkerArray

from pegasus_ros.planning import PlannerConfig, PlanningError, plan_coverage, validate_polygon
from pegasus_ros.planning.stats import FlightModel, plan_stats, stats_lines
from pegasus_uav_ros.params import ParameterSet
from pegasus_uav_ros.pose_math import quaternion_from_yaw

REGION_TOPICS = ('pegasus/region_selected', 'mapviz/region_selected')  # the operator's polygon (rviz, mapviz)
AGENT_COLOURS = [(0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16),
                 (0.58, 0.4, 0.74), (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5)]




class PlannerNode(object):
    def __init__(self, config, frame_id='pegasus_map', tf_buffer=None, flight=None):
        self.config = config
        self.flight = flight or FlightModel()
        self.frame_id = frame_id
        self.tf_buffer = tf_buffer
        self._lock = threading.Lock()
        self._region = None          # list of (x, y) in frame_id
        self._region_error = None    # why the last polygon was rejected
        self.path_publishers = {
            agent: rospy.Publisher('pegasus/%s/path' % agent, Path, queue_size=1, latch=True)
            for agent in config.agents}
        self.marker_publisher = rospy.Publisher('pegasus/grid_markers', MarkerArray, queue_size=1, latch=True)
        self.region_publisher = rospy.Publisher('pegasus/region', PolygonStamped, queue_size=1, latch=True)
        self.stats_publisher = rospy.Publisher('pegasus/plan/stats', String, queue_size=1, latch=True)
        self.subscribers = [rospy.Subscriber(topic, PolygonStamped, self.on_region,
                                             callback_args=rospy.resolve_name(topic), queue_size=2)
                            for topic in REGION_TOPICS]
        self.service = rospy.Service('start_planning', Trigger, self.on_start_planning)

    # -- input -------------------------------------------------------------------------------------------
    def on_region(self, msg, topic):
        try:
            points = self.to_map_frame(msg)
        except ValueError as exc:
            with self._lock:
                self._region, self._region_error = None, 'polygon on %s rejected: %s' % (topic, exc)
            rospy.logerr('pegasus_planner: %s', self._region_error)
            return
        with self._lock:
            self._region, self._region_error = points, None
        rospy.loginfo('pegasus_planner: polygon of %d vertices received on %s', len(points), topic)
        echo = PolygonStamped()
        echo.header.stamp = rospy.Time.now()
        echo.header.frame_id = self.frame_id
        echo.polygon.points = [Point32(x=x, y=y, z=0.0) for x, y in points]
        self.region_publisher.publish(echo)

    def to_map_frame(self, msg):
        """The polygon's (x, y) vertices in frame_id (tf2 for another frame); ValueError if impossible."""
        frame = msg.header.frame_id.lstrip('/')
        points = [(p.x, p.y, p.z) for p in msg.polygon.points]
        if frame in ('', self.frame_id):
            return [(x, y) for x, y, _ in points]
        if self.tf_buffer is None:
            raise ValueError('frame %r is not %s and no tf2 buffer is available' % (frame, self.frame_id))
        try:
            transform = self.tf_buffer.lookup_transform(self.frame_id, frame, rospy.Time(0), rospy.Duration(0.5))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as exc:
            raise ValueError('no transform from %r to %s: %s' % (frame, self.frame_id, exc))
        result = []
        for x, y, z in points:
            stamped = PointStamped(point=Point(x=x, y=y, z=z))
            stamped.header.frame_id = frame
            out = tf2_geometry_msgs.do_transform_point(stamped, transform)
            result.append((out.point.x, out.point.y))
        return result

    # -- planning ----------------------------------------------------------------------------------------
    def on_start_planning(self, _request):
        with self._lock:
            region, error = self._region, self._region_error
        if region is None:
            reason = error or 'no polygon received yet (publish a geometry_msgs/PolygonStamped on %s)' % ' or '.join(
                rospy.resolve_name(topic) for topic in REGION_TOPICS)
            rospy.logerr('pegasus_planner: start_planning refused: %s', reason)
            return TriggerResponse(success=False, message=reason)
        try:
            polygon = validate_polygon(region)
            result = plan_coverage(polygon, self.config)
        except PlanningError as exc:
            rospy.logerr('pegasus_planner: start_planning failed: %s', exc)
            return TriggerResponse(success=False, message='planning failed: %s' % exc)
        except Exception as exc:  # a planner bug must not take the node down
            rospy.logerr('pegasus_planner: unexpected planner error: %r', exc)
            return TriggerResponse(success=False, message='planner error: %r' % exc)
        self.publish(polygon, result)
        summary = result.summary()
        rospy.loginfo('pegasus_planner: %s', summary)
        for note in result.notes:
            rospy.logwarn('pegasus_planner: %s', note)
        stats = self.publish_stats(polygon, result)
        if stats is not None:
            summary += '; mission about %.1f min, battery up to %.0f %%' % (
                stats['mission_time_s'] / 60.0,
                100.0 * max([a['battery_fraction'] for a in stats['agents'].values()] + [0.0]))
        return TriggerResponse(success=True, message=summary)

    def publish_stats(self, polygon, result):
        """The plan's figures on pegasus/plan/stats (None, logged, when they cannot be computed)."""
        try:
            stats = plan_stats(polygon, result, self.config, self.flight)
        except PlanningError as exc:
            rospy.logerr('pegasus_planner: no plan figures: %s', exc)
            return None
        except Exception as exc:  # a bug in the figures must not fail a good plan
            rospy.logerr('pegasus_planner: no plan figures, unexpected error: %r', exc)
            return None
        stats['stamp'] = rospy.get_time()
        stats['frame_id'] = self.frame_id
        self.stats_publisher.publish(String(data=json.dumps(stats)))
        for line in stats_lines(stats):
            (rospy.logwarn if line.startswith('warning: ') else rospy.loginfo)('pegasus_planner: %s', line)
        return stats

    def publish(self, polygon, result):
        stamp = rospy.Time.now()
        for agent, publisher in self.path_publishers.items():
            path = Path()
            path.header.stamp = stamp
            path.header.frame_id = self.frame_id
            for x, y, z, yaw in result.paths.get(agent, []):
                pose = PoseStamped()
                pose.header = path.header
                pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
                (pose.pose.orientation.x, pose.pose.orientation.y, pose.pose.orientation.z,
                 pose.pose.orientation.w) = quaternion_from_yaw(yaw)
                path.poses.append(pose)
            publisher.publish(path)
        self.marker_publisher.publish(self.markers(polygon, result, stamp))

    def markers(self, polygon, result, stamp):
        markers = MarkerArray()
        clear = Marker(action=Marker.DELETEALL)
        clear.header.frame_id = self.frame_id
        markers.markers.append(clear)

        def marker(ns, marker_id, kind, colour, scale):
            m = Marker(ns=ns, id=marker_id, type=kind, action=Marker.ADD)
            m.header.stamp, m.header.frame_id = stamp, self.frame_id
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = scale
            m.color = ColorRGBA(colour[0], colour[1], colour[2], 1.0)
            markers.markers.append(m)
            return m

        outline = marker('polygon', 0, Marker.LINE_STRIP, (1.0, 1.0, 0.0), 0.3)
        outline.points = [Point(x=x, y=y, z=0.0) for x, y in list(polygon) + [polygon[0]]]
        grid = marker('viewpoints', 0, Marker.SPHERE_LIST, (0.2, 0.8, 1.0), 1.0)
        grid.points = [Point(x=x, y=y, z=0.0) for x, y in result.viewpoints]
        if result.uncovered:
            missed = marker('uncovered', 0, Marker.SPHERE_LIST, (1.0, 0.0, 0.0), 1.5)
            missed.points = [Point(x=x, y=y, z=0.0) for x, y in result.uncovered]
        for index, agent in enumerate(self.config.agents):
            poses = result.paths.get(agent, [])
            if not poses:
                continue
            colour = AGENT_COLOURS[index % len(AGENT_COLOURS)]
            line = marker('path/' + agent, 0, Marker.LINE_STRIP, colour, 0.25)
            line.points = [Point(x=x, y=y, z=z) for x, y, z, _ in poses]
            for label_id, (label, pose) in enumerate((('%s start' % agent, poses[0]), ('%s end' % agent, poses[-1]))):
                text = marker('labels/' + agent, label_id, Marker.TEXT_VIEW_FACING, colour, 1.5)
                text.text = label
                text.pose.position.x, text.pose.position.y, text.pose.position.z = pose[0], pose[1], pose[2] + 2.0
            for pose_index, pose in enumerate(poses):
                text = marker('indices/' + agent, pose_index, Marker.TEXT_VIEW_FACING, colour, 1.0)
                text.text = str(pose_index)
                text.pose.position.x, text.pose.position.y, text.pose.position.z = pose[0], pose[1], pose[2] + 0.8
        return markers


@dataclasses.dataclass
class PlannerNodeOptions:
    """The node's own parameters (the planner's are :class:`PlannerConfig`'s)."""
    frame_id: str = 'pegasus_map'


#: Every parameter of the node: the planner's (falling back to the original system's global names, so that
#: its launch files work unchanged) and the node's.
PLANNER_PARAMETERS = ParameterSet(PlannerConfig, fallbacks=dict(
    agents='pegasus_mavros_namespaces', agents_hover_height='agents_hover_height', grid_size='grid_size',
    mesh_distance='mesh_distance', control_station_position='control_station_position',
    depth_exit='param_depth_exit', c_power='param_c_power', retry_threshold='param_retry_threshold',
    early_exit='param_early_exit', num_directions='param_num_directions'))
NODE_PARAMETERS = ParameterSet(PlannerNodeOptions)
FLIGHT_PARAMETERS = ParameterSet(FlightModel)
PARAMETERS = (PLANNER_PARAMETERS, NODE_PARAMETERS, FLIGHT_PARAMETERS)


def main():
    rospy.init_node('pegasus_planner')
    try:
        config = PLANNER_PARAMETERS.read(rospy).validated()
        options = NODE_PARAMETERS.read(rospy)
        flight = FLIGHT_PARAMETERS.read(rospy).validated()
        if flight.takeoff_positions and len(flight.takeoff_positions) != len(config.agents):
            raise PlanningError('~takeoff_positions has %d entries for %d agents'
                                % (len(flight.takeoff_positions), len(config.agents)))
    except (ValueError, TypeError) as exc:  # PlanningError and ParameterError are ValueErrors
        rospy.logfatal('pegasus_planner: bad parameters: %s', exc)
        raise SystemExit(1)
    tf_buffer = tf2_ros.Buffer()
    listener = tf2_ros.TransformListener(tf_buffer)  # noqa: F841  (kept alive while the node spins)
    PlannerNode(config, options.frame_id, tf_buffer, flight)
    rospy.loginfo('pegasus_planner: ready for %s (mesh %s, %.0f m), waiting for a polygon',
                  ', '.join(config.agents), config.mesh_constraint, config.mesh_distance)
    rospy.spin()
