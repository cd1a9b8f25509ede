"""pegasus_map_builder: the map from a mission's images (thesis section 3.3.5), as a command or a node.

As a command (no roscore), when called with arguments::

    rosrun pegasus_ros pegasus_map_builder.py <images folder> --out <folder> [--engine sfm|odm] ... (--help)

As a node, when started by roslaunch (``__name:=`` among the arguments) or with ``--node``: it builds the map
of ``~images_dir`` into ``~out_dir`` when a mission completes (the controller's mission state turns
``COMPLETE``) if ``~build_on_mission_complete``, and whenever ``~build`` is called; one build at a time, in a
worker thread, so the node keeps answering. Engines and options as the command's (pegasus_ros.mapping).

:ROS Parameters:
    ``~images_dir`` (str, required): folder of rectified, geotagged images.
    ``~out_dir`` (str, required): output folder (not inside ``~images_dir``).
    ``~engine`` (str, ``sfm``): ``sfm`` or ``odm``.
    ``~camera_files`` (list of str, []): camera_calibration YAML files, ``<ns>=<path>`` for one namespace.
    ``~raw_images`` (bool, false): images not rectified (use K and D).
    ``~mapper`` (str, ``incremental``), ``~max_features`` (int, 4096), ``~neighbours`` (int, 15),
    ``~gps_threshold`` (float, 4 m), ``~level`` (str, ``ground``), ``~intrinsics`` (str, ``auto``),
    ``~gsd`` (float, 0: the images' own), ``~threads`` (int, 0: all cores): the sfm engine's options.
    ``~node_url`` (str, ``http://localhost:3000``), ``~docker`` (bool, false), ``~split`` (int, 0: none),
    ``~split_overlap`` (float, 150 m), ``~odm_options`` (dict, {}): the odm engine's.
    ``~build_on_mission_complete`` (bool, true), ``~mission_state_topic`` (str, ``pegasus/mission/state``).
    ``~build_on_start`` (bool, false): build once at start.
:ROS Publishers:
    ``~progress`` (std_msgs/String): JSON ``{"stage", "done", "total", "fraction"}`` at every step.
    ``~status`` (std_msgs/String, latched): JSON ``{"state": idle|running|done|failed, "message", "report"}``.
:ROS Subscribers:
    the mission state topic (std_msgs/String, JSON with ``state`` and ``mission``; a malformed message is
    logged and ignored).
:ROS Services:
    ``~build`` (std_srvs/Trigger): start a build; success false with the reason if one is running or the
    parameters are unusable; the result follows on ``~status``.
"""
import json
import sys
import threading

from pegasus_ros.mapping import cli, images, odm, sfm
from pegasus_ros.mapping.progress import CallbackProgress


def _strip_ros_arguments(argv):
    return [a for a in argv if ':=' not in a]


def is_node_invocation(argv):
    return any(a.startswith('__name:=') for a in argv) or '--node' in argv


def options_from_params(params):
    """argparse-like arguments for :func:`cli.run` from the node's parameters (a dict)."""
    args = cli.parser().parse_args([params['images_dir'] or '-', '--out', params['out_dir'] or '-'])
    args.images, args.out = params['images_dir'], params['out_dir']
    args.engine = params['engine']
    args.camera_file = list(params['camera_files'])
    args.raw = bool(params['raw_images'])
    args.mapper, args.max_features = params['mapper'], int(params['max_features'])
    args.neighbours, args.gps_threshold = int(params['neighbours']), float(params['gps_threshold'])
    args.level, args.intrinsics = params['level'], params['intrinsics']
    args.gsd = float(params['gsd']) or None
    args.threads = int(params['threads']) or None
    args.node_url, args.docker = params['node_url'], bool(params['docker'])
    args.split = int(params['split']) or None
    args.split_overlap = float(params['split_overlap']) if args.split else None
    args.odm_option = ['%s=%s' % (k, json.dumps(v)) for k, v in dict(params['odm_options']).items()]
    args.quiet = True
    return args


class MapBuilderNode(object):
    """ROS I/O around :func:`cli.run`: service, mission trigger, progress and status topics."""

    def __init__(self, params):
        import rospy
        from std_msgs.msg import String
        from std_srvs.srv import Trigger
        self.rospy, self.String = rospy, String
        self.params = params
        self.lock = threading.Lock()
        self.worker = None
        self.built_missions = set()
        self.progress_pub = rospy.Publisher('~progress', String, queue_size=20)
        self.status_pub = rospy.Publisher('~status', String, queue_size=1, latch=True)
        self.publish_status('idle', 'waiting for a mission to complete or a call of ~build')
        rospy.Service('~build', Trigger, self.handle_build)
        if params['build_on_mission_complete']:
            rospy.Subscriber(params['mission_state_topic'], String, self.on_mission_state, queue_size=5)
        if params['build_on_start']:
            self.start('start')

    def publish_status(self, state, message, report=None):
        self.status_pub.publish(self.String(data=json.dumps({'state': state, 'message': message,
                                                             'report': report})))

    def publish_progress(self, stage, done, total):
        fraction = float(done) / total if total else 0.0
        self.progress_pub.publish(self.String(data=json.dumps({'stage': stage, 'done': done, 'total': total,
                                                               'fraction': fraction})))

    def handle_build(self, _request):
        from std_srvs.srv import TriggerResponse
        ok, message = self.start('service call')
        return TriggerResponse(success=ok, message=message)

    def on_mission_state(self, msg):
        try:
            state = json.loads(msg.data)
            name, mission = state['state'], state.get('mission')
        except (ValueError, KeyError, TypeError) as exc:
            self.rospy.logwarn_throttle(10, 'pegasus_map_builder: malformed mission state %r: %s'
                                        % (msg.data[:200], exc))
            return
        if name != 'COMPLETE' or json.dumps(mission) in self.built_missions:
            return
        self.built_missions.add(json.dumps(mission))
        ok, message = self.start('mission %s complete' % (mission,))
        if not ok:
            self.rospy.logwarn('pegasus_map_builder: %s', message)

    def start(self, reason):
        with self.lock:
            if self.worker is not None and self.worker.is_alive():
                return False, 'a map is being built already'
            try:
                args = options_from_params(self.params)
                if not args.images or not args.out:
                    raise images.MapInputError('~images_dir and ~out_dir must be set')
            except (images.MapInputError, ValueError, TypeError) as exc:
                self.publish_status('failed', str(exc))
                return False, 'bad parameters: %s' % exc
            self.worker = threading.Thread(target=self.build, args=(args, reason), daemon=True)
            self.worker.start()
        return True, 'building the map of %s into %s (%s)' % (args.images, args.out, reason)

    def build(self, args, reason):
        rospy = self.rospy
        rospy.loginfo('pegasus_map_builder: building the map of %s into %s with the %s engine (%s)',
                      args.images, args.out, args.engine, reason)
        self.publish_status('running', reason)
        progress = CallbackProgress(self.publish_progress, log=lambda text: rospy.loginfo('pegasus_map_builder: %s',
                                                                                          text))
        try:
            report = cli.run(args, progress=progress, log=progress.log)
        except (images.MapInputError, sfm.SfmError, odm.OdmError) as exc:
            rospy.logerr('pegasus_map_builder: %s', exc)
            self.publish_status('failed', str(exc))
            return
        except Exception as exc:  # a bug must not kill the node silently
            rospy.logerr('pegasus_map_builder: unexpected error: %s: %s', type(exc).__name__, exc)
            self.publish_status('failed', '%s: %s' % (type(exc).__name__, exc))
            return
        for line in cli.summary_lines(report):
            rospy.loginfo('pegasus_map_builder: %s', line)
        self.publish_status('done', 'map written to %s' % args.out, report)


def node_main():
    import rospy
    rospy.init_node('pegasus_map_builder')
    params = {
        'images_dir': str(rospy.get_param('~images_dir', '')),
        'out_dir': str(rospy.get_param('~out_dir', '')),
        'engine': rospy.get_param('~engine', 'sfm'),
        'camera_files': rospy.get_param('~camera_files', []),
        'raw_images': rospy.get_param('~raw_images', False),
        'mapper': rospy.get_param('~mapper', 'incremental'),
        'max_features': rospy.get_param('~max_features', 4096),
        'neighbours': rospy.get_param('~neighbours', 15),
        'gps_threshold': rospy.get_param('~gps_threshold', 4.0),
        'level': rospy.get_param('~level', 'ground'),
        'intrinsics': rospy.get_param('~intrinsics', 'auto'),
        'gsd': rospy.get_param('~gsd', 0.0),
        'threads': rospy.get_param('~threads', 0),
        'node_url': rospy.get_param('~node_url', odm.DEFAULT_NODE_URL),
        'docker': rospy.get_param('~docker', False),
        'split': rospy.get_param('~split', 0),
        'split_overlap': rospy.get_param('~split_overlap', 150.0),
        'odm_options': rospy.get_param('~odm_options', {}),
        'build_on_mission_complete': rospy.get_param('~build_on_mission_complete', True),
        'mission_state_topic': rospy.get_param('~mission_state_topic', 'pegasus/mission/state'),
        'build_on_start': rospy.get_param('~build_on_start', False),
    }
    if isinstance(params['camera_files'], str):
        params['camera_files'] = [params['camera_files']] if params['camera_files'] else []
    if not isinstance(params['odm_options'], dict):
        rospy.logerr('pegasus_map_builder: ~odm_options must be a dictionary, ignoring %r', params['odm_options'])
        params['odm_options'] = {}
    MapBuilderNode(params)
    rospy.spin()


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if is_node_invocation(argv):
        node_main()
        return
    sys.exit(cli.main(_strip_ros_arguments(argv)))
