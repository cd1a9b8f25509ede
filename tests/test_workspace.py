"""The workspace's conventions, checked on the sources (no roscore)."""
import ast
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = ['pegasus_ros', 'pegasus_uav_ros']
# The test fixtures' catkin package (tests/pegasus_testing): tests and benchmarks only.
TESTING = 'pegasus_testing'
# The simulators, and the only production modules that may import each (besides the simulator's own modules):
# the headless drone simulation is a shipped feature behind its nodes, the mesh emulator behind its node.
SIMULATORS = {
    'pegasus_uav_ros.sim': ['pegasus_uav_ros.nodes.sim_uav_node', 'pegasus_uav_ros.nodes.sim_camera_node',
                            'pegasus_uav_ros.nodes.sim_fleet_node'],
    # ./pegasus mission's argument check asks ns3_available() (which imports no ns-3) to choose the network
    'pegasus_ros.network.emulator': ['pegasus_ros.nodes.net_sim_node', 'pegasus_ros.console.cli',
                                     'pegasus_ros.console.launch_args'],
}
# GCS layers that work without flying: they must not import the motion layer.
GROUND_LAYERS = ['pegasus_ros.planning', 'pegasus_ros.images', 'pegasus_ros.mapping', 'pegasus_ros.live_map']
# Layers that are pure logic: they must not import rospy (they are unit-tested without a roscore).
PURE = [
    'pegasus_uav_ros/src/pegasus_uav_ros/protocol',
    'pegasus_uav_ros/src/pegasus_uav_ros/camera',
    'pegasus_uav_ros/src/pegasus_uav_ros/commander',
    'pegasus_uav_ros/src/pegasus_uav_ros/sim',
    'pegasus_ros/src/pegasus_ros/planning',
    'pegasus_ros/src/pegasus_ros/motion',
    'pegasus_uav_ros/src/pegasus_uav_ros/images',
    'pegasus_ros/src/pegasus_ros/images',
    'pegasus_ros/src/pegasus_ros/mapping',
    'pegasus_ros/src/pegasus_ros/live_map',
    'pegasus_ros/src/pegasus_ros/network',
    'pegasus_uav_ros/src/pegasus_uav_ros/fleet',
    'pegasus_ros/src/pegasus_ros/px4',
    'pegasus_ros/src/pegasus_ros/station',
    'pegasus_ros/src/pegasus_ros/console',
    'pegasus_ros/src/pegasus_ros/report',
]


def python_files(directory):
    for root, _, files in os.walk(os.path.join(ROOT, directory)):
        for name in files:
            if name.endswith('.py'):
                yield os.path.join(root, name)


def module_name(path):
    """The dotted name of a module under a package's ``src/`` (``<pkg>/src/a/b.py`` -> ``a.b``), else None."""
    parts = os.path.relpath(path, ROOT).split(os.sep)
    if 'src' not in parts:
        return None
    parts = parts[parts.index('src') + 1:]
    parts[-1] = parts[-1][:-len('.py')]
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def imported_modules(path):
    """Every module ``path`` imports, as absolute names, relative imports resolved; ``from a import b`` gives
    ``a`` and ``a.b`` (``b`` may be a module)."""
    tree = ast.parse(open(path).read(), path)
    name = module_name(path) or ''
    package = name if path.endswith('__init__.py') else name.rpartition('.')[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split('.') if package else []
                parts = parts[:len(parts) - node.level + 1] + ([node.module] if node.module else [])
                base = '.'.join(parts)
            else:
                base = node.module
            yield base
            for alias in node.names:
                yield base + '.' + alias.name


def within(module, package):
    return module == package or module.startswith(package + '.')


def production_packages():
    """The catkin packages a drone or a GCS installs: every package of the checkout outside tests/."""
    found = []
    for root, dirs, files in os.walk(ROOT):
        dirs[:] = sorted(d for d in dirs if d not in ('.ws', '.git', 'tests'))
        if 'package.xml' in files:
            found.append(os.path.relpath(root, ROOT))
    return found


def production_files():
    """(path, module name or None for a script) of every Python file a production package installs or runs."""
    for package in production_packages():
        for directory in ('src', 'scripts'):
            for path in python_files(os.path.join(package, directory)):
                yield path, module_name(path)


def test_catkin_lint_reports_no_problems():
    proc = subprocess.run(['catkin_lint', '-W2', '--offline', '--skip-path', '.ws', '.'], cwd=ROOT,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=120)
    output = proc.stdout.decode()
    assert proc.returncode == 0, output
    assert 'error:' not in output and 'warning:' not in output, output


def test_ruff_reports_no_problems():
    """The linter and its configuration (ruff.toml) over every Python file of the checkout."""
    proc = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache', '.'], cwd=ROOT,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=120)
    assert proc.returncode == 0, proc.stdout.decode()


def test_toplevel_cmakelists_is_a_real_file():
    path = os.path.join(ROOT, 'CMakeLists.txt')
    assert os.path.isfile(path) and not os.path.islink(path)
    assert 'catkin_workspace()' in open(path).read()


@pytest.mark.parametrize('directory', PURE)
def test_pure_layers_do_not_import_rospy(directory):
    files = list(python_files(directory))
    assert files, 'no Python files in %s' % directory
    for path in files:
        bad = [m for m in imported_modules(path) if m.split('.')[0] in ('rospy', 'rosgraph', 'tf2_ros')]
        assert not bad, '%s imports %s' % (os.path.relpath(path, ROOT), bad)


def test_drone_package_does_not_depend_on_the_gcs_package():
    assert 'pegasus_ros<' not in open(os.path.join(ROOT, 'pegasus_uav_ros', 'package.xml')).read()
    for path in python_files('pegasus_uav_ros'):
        assert not [m for m in imported_modules(path) if m.split('.')[0] == 'pegasus_ros'], path


@pytest.mark.parametrize('package', PACKAGES)
def test_node_scripts_are_two_line_entry_points_installed_by_catkin(package):
    scripts = os.path.join(ROOT, package, 'scripts')
    cmake = open(os.path.join(ROOT, package, 'CMakeLists.txt')).read()
    names = sorted(n for n in os.listdir(scripts) if n.endswith('.py')) if os.path.isdir(scripts) else []
    for name in names:
        path = os.path.join(scripts, name)
        lines = [line for line in open(path).read().splitlines() if line.strip()]
        assert lines[0] == '#!/usr/bin/env python3', path
        assert len(lines) == 3 and lines[1].startswith('from ') and lines[2] == 'main()', path
        assert os.access(path, os.X_OK), '%s is not executable' % path
        assert 'scripts/' + name in cmake, '%s is not in catkin_install_python()' % name


@pytest.mark.parametrize('package', PACKAGES)
def test_every_rostest_file_is_registered_and_time_limited(package):
    test_dir = os.path.join(ROOT, package, 'test')
    cmake = open(os.path.join(ROOT, package, 'CMakeLists.txt')).read()
    registered = set(re.findall(r'add_rostest\(\s*(test/[\w.]+\.test)', cmake))
    files = set('test/' + n for n in os.listdir(test_dir) if n.endswith('.test')) if os.path.isdir(test_dir) else set()
    assert files == registered
    for name in files:
        text = open(os.path.join(ROOT, package, name)).read()
        tests = re.findall(r'<test\b[^>]*>', text)
        assert tests, '%s has no <test>' % name
        for tag in tests:
            assert 'time-limit=' in tag, '%s: %s has no time-limit' % (name, tag)


def test_no_generated_protobuf_is_committed():
    proc = subprocess.run(['git', 'ls-files'], cwd=ROOT, stdout=subprocess.PIPE, timeout=30)
    if proc.returncode != 0:
        pytest.fail('not a git checkout')
    assert not [f for f in proc.stdout.decode().split() if f.endswith('_pb2.py')]


def test_production_packages_are_found():
    assert set(PACKAGES) <= set(production_packages())
    assert TESTING not in [os.path.basename(p) for p in production_packages()]


def test_production_code_never_imports_the_test_fixtures():
    bad = ['%s imports %s' % (os.path.relpath(path, ROOT), m)
           for path, _ in production_files() for m in imported_modules(path) if within(m, TESTING)]
    assert not bad, bad


@pytest.mark.parametrize('simulator', sorted(SIMULATORS))
def test_only_the_simulation_nodes_import_a_simulator(simulator):
    allowed = SIMULATORS[simulator]
    modules = {name for _, name in production_files() if name}
    assert simulator in modules or any(within(m, simulator) for m in modules), 'no simulator %s' % simulator
    assert set(allowed) <= modules, 'allowed importers that do not exist: %s' % sorted(set(allowed) - modules)
    bad = []
    for path, name in production_files():
        if name and (within(name, simulator) or name in allowed):
            continue
        bad += ['%s imports %s' % (os.path.relpath(path, ROOT), m)
                for m in imported_modules(path) if within(m, simulator)]
    assert not bad, bad


def ground_layer_motion_imports(layer):
    """(file, module) of every import of pegasus_ros.motion in the GCS layer ``layer``."""
    files = [(p, n) for p, n in production_files() if n and within(n, layer)]
    assert files, 'no modules in %s' % layer
    return [(os.path.relpath(path, ROOT), m) for path, _ in files for m in imported_modules(path)
            if within(m, 'pegasus_ros.motion')]


@pytest.mark.parametrize('layer', GROUND_LAYERS)
def test_planning_images_and_mapping_do_not_import_motion(layer):
    """Planning and map building must not depend on flying: the geodesy they share is pegasus_uav_ros.geodesy."""
    bad = ground_layer_motion_imports(layer)
    assert not bad, bad


def setup_py_packages(package):
    """The ``packages`` list of a package's setup.py (read from its source, not run)."""
    tree = ast.parse(open(os.path.join(ROOT, package, 'setup.py')).read())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == 'packages':
            return ast.literal_eval(node.value)
    return []


@pytest.mark.parametrize('package', PACKAGES)
def test_installs_carry_no_test_code(package):
    """A drone installs pegasus_uav_ros, a GCS pegasus_ros: neither brings tests, benchmarks or fixtures."""
    python_packages = setup_py_packages(package)
    assert python_packages, '%s/setup.py lists no packages' % package
    test_like = re.compile(r'(^|[._])(test|tests|testing|fixtures?|benchmarks?)($|[._])')
    assert not [p for p in python_packages if test_like.search(p)], python_packages
    for root, dirs, files in os.walk(os.path.join(ROOT, package, 'src')):
        names = dirs + [f for f in files if f.endswith('.py')]
        assert not [n for n in names if test_like.search(n)], 'test code in %s' % os.path.relpath(root, ROOT)
    cmake = open(os.path.join(ROOT, package, 'CMakeLists.txt')).read()
    for rule in re.findall(r'(?:^|\n)\s*(?:install|catkin_install_python)\s*\(([^)]*)\)', cmake):
        assert not re.search(r'(^|[\s/])(test|tests|benchmarks)\b', rule), 'installs test code: %s' % rule
    # the fixtures are a test dependency only, never one of the installed package
    root = ET.parse(os.path.join(ROOT, package, 'package.xml')).getroot()
    kinds = sorted({child.tag for child in root if (child.text or '').strip() == TESTING})
    assert kinds == ['test_depend'], kinds
