"""One source of truth per default: every node reads its parameters through ParameterSets of config dataclasses
(``PARAMETERS`` of its module), the planner and the controller agree on the parameters they share, the launch
files pass only what differs from a node's default on purpose, and each package README's Parameters tables name
every parameter of each node with the node's default (no roscore; the node modules are imported)."""
import glob
import importlib
import math
import os
import re
import xml.etree.ElementTree as ET

import pytest
import yaml
from roslaunch.loader import convert_value

from pegasus_uav_ros.params import ParameterSet

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = ['pegasus_ros', 'pegasus_uav_ros']
ARG_REFERENCE = re.compile(r'^\$\(arg (\w+)\)$')
# (launch file, parameter): why a launch file sets a parameter to the node's default value
ON_PURPOSE = {
    ('sim_uav.launch', 'origin_lat'): 'each drone home is computed from the origin in the launch file',
    ('sim_uav.launch', 'origin_lon'): 'each drone home is computed from the origin in the launch file',
    ('sim_uav.launch', 'origin_alt'): 'each drone home is computed from the origin in the launch file',
    ('sim_fleet.launch', 'origin_lat'): 'passed to sim_uav.launch, which computes the homes from it',
    ('sim_fleet.launch', 'origin_lon'): 'passed to sim_uav.launch, which computes the homes from it',
    ('sim_fleet.launch', 'origin_alt'): 'passed to sim_uav.launch, which computes the homes from it',
    ('rectify_mission.launch', 'camera_namespace'): 'the namespace the launch file starts image_proc in',
}


def node_modules():
    """{(package, executable): module name} of every node script (``from <module> import main``)."""
    modules = {}
    for package in PACKAGES:
        for path in sorted(glob.glob(os.path.join(ROOT, package, 'scripts', '*.py'))):
            match = re.search(r'^from (\S+) import main$', open(path).read(), re.M)
            if match and '.nodes.' in match.group(1):
                modules[(package, os.path.basename(path))] = match.group(1)
    return modules


def node_parameter_sets(package, executable):
    return importlib.import_module(node_modules()[(package, executable)]).PARAMETERS


def node_defaults(package, executable):
    defaults = {}
    for parameters in node_parameter_sets(package, executable):
        defaults.update(parameters.defaults())
    return defaults


def test_every_node_reads_its_parameters_through_parameter_sets_only():
    modules = node_modules()
    assert len(modules) >= 13, modules
    for (package, executable), module in modules.items():
        sets = node_parameter_sets(package, executable)
        assert sets and all(isinstance(s, ParameterSet) for s in sets), module
        names = [n for s in sets for n in s.parameter_names()]
        assert len(names) == len(set(names)), '%s: a parameter in two sets: %s' % (module, sorted(names))
        source = open(importlib.import_module(module).__file__).read()
        assert not re.search(r'\b(get_param|has_param)\(', source), '%s reads a parameter by hand' % module


def test_the_planner_and_the_controller_share_one_default_for_their_common_parameters():
    planner = node_defaults('pegasus_ros', 'pegasus_planner.py')
    controller = node_defaults('pegasus_ros', 'pegasus_controller.py')
    shared = set(planner) & set(controller)
    assert 'agents_hover_height' in shared
    for name in sorted(shared):
        assert same(planner[name], controller[name]), '%s: planner %r, controller %r' % (
            name, planner[name], controller[name])


def same(a, b):
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    numbers = (int, float)
    if isinstance(a, numbers) and isinstance(b, numbers) and not isinstance(a, bool) and not isinstance(b, bool):
        return math.isclose(a, b)
    return type(a) is type(b) and a == b


def launch_path(text):
    """The file of ``$(find pkg)/launch/x.launch`` in this checkout (None for another package)."""
    match = re.match(r'^\$\(find (\w+)\)/(.+)$', text.strip())
    if not match or match.group(1) not in PACKAGES:
        return None
    return os.path.join(ROOT, match.group(1), match.group(2))


def declared_args(root):
    """{name: default or value (None when required)} of the file's own <arg>s (not those passed to includes)."""
    passed = {id(a) for include in root.iter('include') for a in include.iter('arg')}
    return {a.get('name'): a.get('default', a.get('value')) for a in root.iter('arg') if id(a) not in passed}


def node_params(root):
    """[(package, executable, parameter, raw value, is a rosparam)] of every <node>'s private parameters."""
    params = []
    for node in root.iter('node'):
        for child in node:
            if child.tag == 'param' and child.get('value') is not None:
                params.append((node.get('pkg'), node.get('type'), child.get('name'), child.get('value'), False))
            elif child.tag == 'rosparam' and child.get('param'):
                params.append((node.get('pkg'), node.get('type'), child.get('param'), child.text or '', True))
    return params


def literal(raw, args):
    """The literal a value comes to with the file's argument defaults; None when it is computed, required or
    empty (the launch files' "leave it to the node")."""
    text = raw.strip()
    match = ARG_REFERENCE.match(text)
    if match:
        text = args.get(match.group(1))
        if text is None:
            return None
        text = text.strip()
    if not text or '$(' in text:
        return None
    return text


def restated_defaults(path):
    """[(parameter, node, value)] a launch file sets to the node's default, directly or through an include."""
    root = ET.parse(path).getroot()
    args = declared_args(root)
    settings = [(pkg, exe, name, literal(raw, args), rosparam) for pkg, exe, name, raw, rosparam in node_params(root)]
    for include in root.iter('include'):
        included = launch_path(include.get('file', ''))
        if included is None:
            continue
        passed = {a.get('name'): literal(a.get('value', ''), args) for a in include.findall('arg')}
        for pkg, exe, name, raw, rosparam in node_params(ET.parse(included).getroot()):
            match = ARG_REFERENCE.match(raw.strip())
            if match and passed.get(match.group(1)) is not None:
                settings.append((pkg, exe, name, passed[match.group(1)], rosparam))
    found = []
    for pkg, exe, name, text, rosparam in settings:
        if text is None or pkg not in PACKAGES:
            continue
        defaults = node_defaults(pkg, exe)
        assert name in defaults or name in [n for s in node_parameter_sets(pkg, exe) for n in s.parameter_names()], \
            '%s sets %s, not a parameter of %s' % (os.path.basename(path), name, exe)
        value = yaml.safe_load(text) if rosparam else convert_value(text, 'auto')
        if name in defaults and same(value, defaults[name]) and (os.path.basename(path), name) not in ON_PURPOSE:
            found.append((name, exe, text))
    return found


@pytest.mark.parametrize('path', sorted(glob.glob(os.path.join(ROOT, '*', 'launch', '*.launch'))),
                         ids=os.path.basename)
def test_launch_files_pass_only_what_differs_from_the_node_defaults(path):
    assert restated_defaults(path) == []


def test_the_check_finds_a_restated_default(tmp_path):
    path = tmp_path / 'restating.launch'
    path.write_text('<launch><arg name="grid_size" default="10"/><arg name="mesh" default=""/>'
                    '<node pkg="pegasus_ros" type="pegasus_planner.py" name="p">'
                    '<param name="grid_size" value="$(arg grid_size)"/>'
                    '<param name="mesh_distance" value="$(arg mesh)"/>'
                    '<param name="agents_hover_height" value="20"/><param name="max_cells" value="$(eval 2 * 1000)"/>'
                    '<rosparam param="agents">[uav0, uav1, uav2]</rosparam></node>'
                    '<include file="$(find pegasus_uav_ros)/launch/commander.launch">'
                    '<arg name="heartbeat_timeout" value="15"/></include></launch>')
    assert sorted(restated_defaults(str(path))) == [
        ('agents', 'pegasus_planner.py', '[uav0, uav1, uav2]'), ('agents_hover_height', 'pegasus_planner.py', '20'),
        ('grid_size', 'pegasus_planner.py', '10'), ('heartbeat_timeout', 'pegasus_commander.py', '15')]


SET_BY_THE_NODE = re.compile(r'set by the node|set at the end')


def readme_parameter_rows(text, executable):
    """[(names, the row's other cells)] of the rows of the Parameters tables in ``executable``'s section
    (``### name``) of a package README, names as ``~name`` in the first cell; None when it has no section."""
    section = re.search(r'^### %s\n(.*?)(?=^##? |^### |\Z)' % re.escape(executable), text, re.M | re.S)
    if section is None:
        return None
    rows = []
    for table in re.findall(r'^#### Parameters\n(.*?)(?=^#### |\Z)', section.group(1), re.M | re.S):
        for line in table.splitlines():
            cells = [cell.strip() for cell in line.split('|')]
            if line.startswith('|') and len(cells) >= 3:
                rows.append((re.findall(r'`~([\w/]+)`', cells[1]), cells[2:-1]))
    return rows


def readme_parameters(text, executable):
    """(parameters, results) named in the Parameters tables of ``executable``'s README section; results are
    the rows the node sets itself (default "set by the node" or "set at the end"). None without a section."""
    rows = readme_parameter_rows(text, executable)
    if rows is None:
        return None
    parameters, results = set(), set()
    for names, cells in rows:
        (results if SET_BY_THE_NODE.search('|'.join(cells)) else parameters).update(names)
    return parameters, results


def split_outside_brackets(text):
    parts, depth, current = [], 0, ''
    for ch in text:
        depth += (ch in '[({') - (ch in '])}')
        if ch == ',' and depth == 0:
            parts.append(current.strip())
            current = ''
        else:
            current += ch
    return parts + [current.strip()]


def readme_default_mismatches(text, executable, defaults):
    """([(name, README default, code default)] that disagree, how many were compared): the default cell (the
    table's third column) of each row, one entry per name when they match in number; numbers (a leading
    number, units and remarks after it ignored), booleans and code-quoted strings are compared."""
    mismatches, compared = [], 0
    for names, cells in readme_parameter_rows(text, executable) or []:
        if len(cells) < 3 or not names:
            continue
        parts = split_outside_brackets(cells[1]) if len(names) > 1 else [cells[1]]
        if len(parts) != len(names):
            continue
        for name, part in zip(names, parts):
            if name not in defaults:
                continue
            code = defaults[name]
            number = re.match(r'^`?(-?[\d_]+(?:\.\d+)?)`?(?=\s|$)', part)
            word = re.match(r'^`?(true|false)`?(?=\s|$)', part)
            quoted = re.match(r'^`([^`]*)`$', part)
            if isinstance(code, bool) and word:
                same = (word.group(1) == 'true') == code
            elif isinstance(code, (int, float)) and not isinstance(code, bool) and number:
                same = math.isclose(float(number.group(1).replace('_', '')), float(code))
            elif isinstance(code, str) and code and quoted:
                same = quoted.group(1) == code
            else:
                continue
            compared += 1
            if not same:
                mismatches.append((name, part, code))
    return mismatches, compared


@pytest.mark.parametrize('package, executable', sorted(node_modules()), ids=lambda value: value)
def test_every_node_parameter_is_in_its_package_readme(package, executable):
    names = set()
    for parameters in node_parameter_sets(package, executable):
        names.update(parameters.parameter_names())
        names.update(f[1:] for fallbacks in parameters.fallbacks.values() for f in fallbacks if f.startswith('~'))
    found = readme_parameters(open(os.path.join(ROOT, package, 'README.md'), encoding='utf-8').read(), executable)
    assert found is not None, '%s/README.md has no section "### %s"' % (package, executable)
    documented, results = found
    assert sorted(names - documented) == [], 'read by %s, not in its README table' % executable
    assert sorted(documented - names) == [], 'in the README table of %s, not read by it' % executable
    assert sorted(results & names) == [], 'read by %s, yet documented as set by it' % executable


def test_the_readme_check_reads_only_the_nodes_own_parameter_tables():
    text = '\n'.join([
        '### first.py', 'Prose with `~not_a_row`.', '#### Parameters',
        '| name | type | default | meaning |', '| --- | --- | --- | --- |',
        '| `~rate`, `~size` [`size`] | float | 1 | what |', '| `~count` | int | set by the node | a result |',
        '#### Services', '| `~other` | x | y | z |',
        'The flight model:', '#### Parameters', '| `~speed` | float | 5 | a second table |',
        '### second.py', '#### Parameters', '| `~elsewhere` | int | 2 | another node |'])
    assert readme_parameters(text, 'first.py') == ({'rate', 'size', 'speed'}, {'count'})
    assert readme_parameters(text, 'second.py') == ({'elsewhere'}, set())
    assert readme_parameters(text, 'third.py') is None


def test_the_readme_defaults_are_the_nodes_defaults():
    mismatches, compared = [], 0
    for package, executable in sorted(node_modules()):
        text = open(os.path.join(ROOT, package, 'README.md'), encoding='utf-8').read()
        found, count = readme_default_mismatches(text, executable, node_defaults(package, executable))
        mismatches += [(executable,) + m for m in found]
        compared += count
    assert mismatches == []
    assert compared >= 300  # most of the defaults are compared (the rest: lists, prose, "unset")


def test_the_default_check_finds_a_wrong_default():
    text = '\n'.join([
        '### node.py', '#### Parameters', '| name | type | default | meaning |', '| --- | --- | --- | --- |',
        '| `~rate`, `~size` | float, int | 2.5 Hz, [1, 2] | two |', '| `~enabled` | bool | true | on |',
        '| `~frame` | str | `map` | frame |', '| `~count` | int | 3 (the original: 4) | count |',
        '| `~note` | str | unset | not compared |'])
    defaults = {'rate': 2.5, 'size': [1, 2], 'enabled': False, 'frame': 'map', 'count': 4, 'note': None}
    assert readme_default_mismatches(text, 'node.py', defaults) == (
        [('enabled', 'true', False), ('count', '3 (the original: 4)', 4)], 4)
