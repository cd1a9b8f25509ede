"""Launch files resolved with roslaunch's own loader, without starting anything: what each node would get.

:func:`resolve` runs ``roslaunch.config.load_config_default`` (the loader ``roslaunch`` itself uses: ``<param
command=...>`` run, includes followed, ``$(find ...)`` resolved) in a subprocess, with stand-ins of packages the
machine lacks on the package path (:func:`write_stub_packages`: mavros and gscam, their launch interface only),
and returns a :class:`Resolved`: the nodes (name, package, type, remappings) and the parameters as the
parameter server would hold them once roslaunch has set them in order (a dict value replaces what was under its
name, as rosmaster does), as leaves (``params``) and per node (``private``). Names resolve as the nodes' own
would (:meth:`Resolved.resolve`).
"""
import json
import os
import subprocess
import sys

import rosgraph.names

# mavros 1.x's launch interface (mavros' px4.launch and node.launch: their arguments and the mavros node's
# parameters; mavros' documentation and launch files), enough for roslaunch to resolve a launch file that includes
# px4.launch where mavros is not installed. Its plugin list and configuration files are markers.
_MAVROS_PX4_LAUNCH = '''<launch>
  <!-- test stand-in of mavros 1.x's px4.launch: its arguments, passed to node.launch -->
  <arg name="fcu_url" default="/dev/ttyACM0:57600"/>
  <arg name="gcs_url" default=""/>
  <arg name="tgt_system" default="1"/>
  <arg name="tgt_component" default="1"/>
  <arg name="log_output" default="screen"/>
  <arg name="fcu_protocol" default="v2.0"/>
  <arg name="respawn_mavros" default="false"/>
  <include file="$(find mavros)/launch/node.launch">
    <arg name="pluginlists_yaml" value="$(find mavros)/launch/px4_pluginlists.yaml"/>
    <arg name="config_yaml" value="$(find mavros)/launch/px4_config.yaml"/>
    <arg name="fcu_url" value="$(arg fcu_url)"/>
    <arg name="gcs_url" value="$(arg gcs_url)"/>
    <arg name="tgt_system" value="$(arg tgt_system)"/>
    <arg name="tgt_component" value="$(arg tgt_component)"/>
    <arg name="log_output" value="$(arg log_output)"/>
    <arg name="fcu_protocol" value="$(arg fcu_protocol)"/>
    <arg name="respawn_mavros" value="$(arg respawn_mavros)"/>
  </include>
</launch>
'''
_MAVROS_NODE_LAUNCH = '''<launch>
  <!-- test stand-in of mavros 1.x's node.launch: the mavros node and the parameters it gets -->
  <arg name="fcu_url"/>
  <arg name="gcs_url"/>
  <arg name="tgt_system"/>
  <arg name="tgt_component"/>
  <arg name="pluginlists_yaml"/>
  <arg name="config_yaml"/>
  <arg name="log_output" default="screen"/>
  <arg name="fcu_protocol" default="v2.0"/>
  <arg name="respawn_mavros" default="false"/>
  <node pkg="mavros" type="mavros_node" name="mavros" required="$(eval not respawn_mavros)" clear_params="true"
        output="$(arg log_output)" respawn="$(arg respawn_mavros)">
    <param name="fcu_url" value="$(arg fcu_url)"/>
    <param name="gcs_url" value="$(arg gcs_url)"/>
    <param name="target_system_id" value="$(arg tgt_system)"/>
    <param name="target_component_id" value="$(arg tgt_component)"/>
    <param name="fcu_protocol" value="$(arg fcu_protocol)"/>
    <rosparam command="load" file="$(arg pluginlists_yaml)"/>
    <rosparam command="load" file="$(arg config_yaml)"/>
  </node>
</launch>
'''
STUB_MARKERS = {'px4_pluginlists.yaml': 'plugin_blacklist: [stub_pluginlist]\n',
                'px4_config.yaml': 'stub_config: px4\n'}
_PACKAGE_XML = '''<?xml version="1.0"?>
<package format="2">
  <name>%s</name>
  <version>0.0.0</version>
  <description>test stand-in: the launch interface only</description>
  <maintainer email="pegasus-ros@example.org">Pegasus-ROS developers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
</package>
'''


def write_stub_packages(folder, packages=('mavros', 'gscam')):
    """Stand-ins of ``packages`` (mavros: its px4.launch and node.launch; gscam: the package only, its node is an
    executable) in ``folder``; returns ``folder`` for the package path."""
    for package in packages:
        root = os.path.join(folder, package)
        os.makedirs(os.path.join(root, 'launch'), exist_ok=True)
        with open(os.path.join(root, 'package.xml'), 'w') as stream:
            stream.write(_PACKAGE_XML % package)
        if package == 'mavros':
            files = dict(STUB_MARKERS, **{'px4.launch': _MAVROS_PX4_LAUNCH, 'node.launch': _MAVROS_NODE_LAUNCH})
            for name, text in files.items():
                with open(os.path.join(root, 'launch', name), 'w') as stream:
                    stream.write(text)
    return folder


class Resolved(object):
    """A resolved launch: ``nodes`` {full name: {package, type, namespace, remaps, ...}} and ``params`` {key:
    value} as the parameter server would hold them (leaves only), ``clear_params`` the namespaces it empties
    first; ``error`` the loader's message if it
    refused, ``stderr`` what the commands it ran said (a refused fleet file's reasons)."""

    def __init__(self, report, stderr=''):
        self.stderr = stderr
        self.error = report.get('error')
        self.nodes = report.get('nodes', {})
        self.tree = report.get('params', {})
        self.files = report.get('files', [])
        self.clear_params = report.get('clear_params', [])  # namespaces roslaunch empties before it sets params
        self.params = {}

        def walk(prefix, value):
            if isinstance(value, dict) and value:
                for child, item in value.items():
                    walk(prefix + '/' + child, item)
            else:
                self.params[prefix] = value
        for key, value in self.tree.items():
            walk('/' + key, value)

    def node(self, name):
        assert name in self.nodes, 'no node %s (nodes: %s)' % (name, ', '.join(sorted(self.nodes)))
        return self.nodes[name]

    def private(self, node):
        """``node``'s private parameters, as ``rospy.get_param('~')`` would return them ({} if none)."""
        tree = self.tree
        for part in [p for p in node.split('/') if p]:
            tree = tree.get(part, {}) if isinstance(tree, dict) else {}
        return tree

    def resolve(self, node, name):
        """``name`` as node ``node`` resolves it: relative to its namespace, ``~`` in its own, its remappings."""
        info = self.node(node)
        # rosgraph resolves against a caller's name: the node's namespace holds it, ~ is its own
        remappings = {rosgraph.names.resolve_name(source, node): rosgraph.names.resolve_name(target, node)
                      for source, target in info['remaps']}
        resolved = rosgraph.names.resolve_name(name, node)
        return remappings.get(resolved, resolved)


def resolve(launch_file, args=(), package_paths=(), timeout=300):
    """The launch file resolved (a :class:`Resolved`) with ``args`` (``name:=value``), the folders of
    ``package_paths`` first on ROS_PACKAGE_PATH."""
    env = dict(os.environ)
    env['ROS_PACKAGE_PATH'] = ':'.join(list(package_paths) + [p for p in [env.get('ROS_PACKAGE_PATH')] if p])
    proc = subprocess.run([sys.executable, '-m', 'pegasus_testing.launch_check', launch_file] + list(args),
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, timeout=timeout)
    if proc.returncode != 0:
        raise AssertionError('launch_check failed (%d):\n%s' % (proc.returncode, proc.stderr.decode()[-6000:]))
    return Resolved(json.loads(proc.stdout.decode().strip().splitlines()[-1]), proc.stderr.decode(errors='replace'))


def server_view(params):
    """The parameter server's tree after setting ``params`` ([(key, value)]) in order: a dict replaces the subtree
    under its key (rosmaster's setParam)."""
    tree = {}
    for key, value in params:
        parts = [p for p in key.split('/') if p]
        node = tree
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                node[part] = {}
            node = node[part]
        node[parts[-1]] = value
    return tree


def _load(launch_file, args):
    from roslaunch.config import load_config_default
    try:
        config = load_config_default([(launch_file, list(args))], None, verbose=False)
    except Exception as exc:  # roslaunch raises several types; the test shows the message
        return {'error': '%s: %s' % (type(exc).__name__, exc)}
    nodes = {}
    for node in config.nodes:
        name = rosgraph.names.ns_join(node.namespace, node.name)
        nodes[name] = {'package': node.package, 'type': node.type, 'namespace': node.namespace,
                       'remaps': [list(r) for r in node.remap_args], 'args': node.args, 'required': node.required,
                       'respawn': node.respawn, 'output': node.output}
    params = server_view([(p.key, p.value) for p in config.params.values()])
    return {'nodes': nodes, 'params': params, 'files': sorted(set(config.roslaunch_files)),
            'clear_params': sorted(config.clear_params)}


if __name__ == '__main__':
    json.dump(_load(sys.argv[1], sys.argv[2:]), sys.stdout, default=str)
    sys.stdout.write('\n')
