"""Launch files written from a fleet file at start: what roslaunch cannot do itself, one node (or one include) per
drone, for a number of drones read from a file.

roslaunch has no loops and its arguments cannot come from a file, so ``gcs.launch`` and ``mission_sim.launch``
have ``pegasus_fleet.py launch FLEET KIND --out FILE`` write the per-drone part, then include it (the command
runs while roslaunch reads the file, through a ``<param command=...>`` placed before the include; the parameter
keeps the written file's path). Kinds:

- ``image_clients``: the GCS's image client of every drone, ``NAME/pegasus_image_subscriber`` with its
  parameters from the fleet (the original's names: service ``/NAME/grab_image``, files ``NAME-i.jpeg``); args
  ``save_directory`` and ``output``.
- ``image_clients_host``: the same clients hosted in one process, ``/pegasus_image_clients``
  (``pegasus_ros``' ``pegasus_image_clients.py``: per drone ``/NAME/grab_image`` and the client's topics, its
  parameters one entry of ``~clients``); args ``save_directory`` and ``output``.
- ``drones``: ``drone.launch`` of every drone (``sim:=true``: the simulated mission on one machine); args
  ``sim``, ``output``, ``generated_dir`` (where each drone.launch writes its parameters; default the written
  file's folder) and ``insecure``.
- ``sim_host``: every simulated drone hosted in one process, ``pegasus_sim_fleet`` (the parameters of the role
  ``sim_host``), the drones' names, topics and ports those ``drones`` gives them with ``sim:=true``; args
  ``output`` and ``insecure`` (the key check is the launch command's, as for the image clients).

The written file is plain roslaunch XML, complete (the parameters are in it), and names its fleet file.
"""
from xml.sax.saxutils import escape, quoteattr

import yaml

from .launch import IMAGE_SUBSCRIBER_NODE, SIM_FLEET_NODE, node_parameters

KINDS = ('image_clients', 'image_clients_host', 'drones', 'sim_host')
IMAGE_CLIENTS_NODE = 'pegasus_image_clients'
WHAT = {'image_clients': 'one image client per drone', 'drones': 'drone.launch of every drone',
        'image_clients_host': 'the image clients of every drone in one pegasus_image_clients process',
        'sim_host': 'every simulated drone in one pegasus_sim_fleet process'}


def _attributes(**values):
    return ' '.join('%s=%s' % (name, quoteattr(str(value))) for name, value in values.items())


def _comment(text):
    """``text`` fit for an XML comment (which may not hold ``--``)."""
    return escape(text).replace('--', '- -')


def _header(fleet, kind, network, args):
    what = WHAT[kind]
    lines = ['<launch>',
             '  <!-- Written at start by pegasus_fleet.py launch (kind %s, network %s) from the fleet file %s: %s.'
             % (kind, network, _comment(fleet.source or '(generated)'), what),
             '       Do not edit: it is written again at every start. -->']
    for name, default in args:
        lines.append('  <arg %s/>' % _attributes(name=name, default=default))
    return lines


def image_clients_launch(fleet, network='direct'):
    """The GCS's image clients of ``fleet`` as roslaunch XML (text)."""
    lines = _header(fleet, 'image_clients', network, [('save_directory', ''), ('output', 'screen')])
    for drone in fleet.drones:
        values = node_parameters(fleet, 'image_subscriber', drone.name, network)
        parameters = yaml.safe_dump(values, default_flow_style=True, width=1 << 16).strip()
        lines += [
            '  <group %s>' % _attributes(ns=drone.name),
            '    <node %s output="$(arg output)">' % _attributes(pkg='pegasus_ros', type='pegasus_image_subscriber.py',
                                                               name=IMAGE_SUBSCRIBER_NODE),
            '      <!-- the fleet\'s one map origin, as in the original (image_subscriber.launch) -->',
            '      <remap from="local_xy_origin" to="/local_xy_origin"/>',
            '      <rosparam>%s</rosparam>' % escape(parameters),
            '      <param name="save_directory" value="$(arg save_directory)"'
            ' if="$(eval arg(\'save_directory\') != \'\')"/>',
            '    </node>',
            '  </group>']
    return '\n'.join(lines + ['</launch>', ''])


def image_clients_host_launch(fleet, network='direct'):
    """The GCS's image clients of ``fleet`` in one process, as roslaunch XML (text)."""
    lines = _header(fleet, 'image_clients_host', network, [('save_directory', ''), ('output', 'screen')])
    clients = [node_parameters(fleet, 'image_subscriber', drone.name, network) for drone in fleet.drones]
    parameters = yaml.safe_dump({'clients': clients}, default_flow_style=True, width=1 << 16).strip()
    lines += [
        '  <node %s output="$(arg output)">' % _attributes(pkg='pegasus_ros', type='pegasus_image_clients.py',
                                                          name=IMAGE_CLIENTS_NODE),
        '    <rosparam>%s</rosparam>' % escape(parameters),
        '    <param name="save_directory" value="$(arg save_directory)"'
        ' if="$(eval arg(\'save_directory\') != \'\')"/>',
        '  </node>']
    return '\n'.join(lines + ['</launch>', ''])


def drones_launch(fleet, network='direct'):
    """``drone.launch`` of every drone of ``fleet`` as roslaunch XML (text)."""
    lines = _header(fleet, 'drones', network, [('sim', 'true'), ('output', 'log'), ('generated_dir', '$(dirname)'),
                                               ('insecure', 'false')])
    for drone in fleet.drones:
        lines += [
            '  <include file="$(find pegasus_uav_ros)/launch/drone.launch">',
            '    <arg %s/>' % _attributes(name='fleet_file', value=fleet.source),
            '    <arg %s/>' % _attributes(name='name', value=drone.name),
            '    <arg name="sim" value="$(arg sim)"/>',
            '    <arg name="output" value="$(arg output)"/>',
            '    <arg name="generated_dir" value="$(arg generated_dir)"/>',
            '    <arg name="insecure" value="$(arg insecure)"/>',
            '  </include>']
    return '\n'.join(lines + ['</launch>', ''])


def sim_host_launch(fleet, network='direct'):
    """Every drone of ``fleet`` simulated in one ``pegasus_sim_fleet`` process, as roslaunch XML (text)."""
    lines = _header(fleet, 'sim_host', network, [('output', 'log'), ('insecure', 'false')])
    parameters = yaml.safe_dump(node_parameters(fleet, 'sim_host', None, network), default_flow_style=True,
                                width=1 << 16).strip()
    lines += [
        '  <node %s output="$(arg output)">' % _attributes(pkg='pegasus_uav_ros', type='pegasus_sim_fleet.py',
                                                          name=SIM_FLEET_NODE),
        '    <rosparam>%s</rosparam>' % escape(parameters),
        '  </node>']
    return '\n'.join(lines + ['</launch>', ''])


WRITERS = {'image_clients': image_clients_launch, 'image_clients_host': image_clients_host_launch,
           'drones': drones_launch, 'sim_host': sim_host_launch}


def launch_file(fleet, kind, network='direct'):
    """The launch file of ``kind`` (one of :data:`KINDS`) for ``fleet``; ``ValueError`` for an unknown kind or a
    generated fleet (``drones`` includes drone.launch with the fleet's file)."""
    if kind not in WRITERS:
        raise ValueError('unknown kind %r (kinds: %s)' % (kind, ', '.join(KINDS)))
    if kind == 'drones' and not fleet.source:
        raise ValueError('drone.launch reads a fleet file: write the fleet to a file first')
    return WRITERS[kind](fleet, network)
