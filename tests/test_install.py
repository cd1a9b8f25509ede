"""The workspace installed (`make install` into a temporary prefix) works on its own: with only the install
space's setup.bash sourced (the source space is not on ROS_PACKAGE_PATH), every installed launch file resolves
with roslaunch's own loader, every node it starts is an installed executable, the calibration files and the
generated protobuf module are installed, and a node runs from the install space.

The test stand-in of mavros_msgs (tests/mavros_msgs) is never installed with the Pegasus packages: when no real
mavros_msgs is on the machine it is installed on its own into an underlay workspace, which the Pegasus install
space is chained to, as a real mavros_msgs from the ROS distribution would be.
"""
import glob
import json
import math
import os
import shutil
import subprocess
import sys

import pytest

from pegasus_testing.measure import free_port

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = ['pegasus_ros', 'pegasus_uav_ros']
CHECK_SCRIPT = os.path.join(ROOT, 'tests', 'install_space_check.py')
REAL_MAVROS_MSGS = (glob.glob('/opt/ros/*/share/mavros_msgs/package.xml')
                    + glob.glob('/usr/share/mavros_msgs/package.xml'))
# Mobius camera of the real flight (pegasus_uav_ros/calibration/mobius.yaml)
MOBIUS_FX, MOBIUS_FY, MOBIUS_W, MOBIUS_H = 620.84342, 700.74483, 1280, 960


def clean_env():
    """A new login's environment: no workspace sourced (not even the one these tests run in)."""
    return {'HOME': os.environ.get('HOME', '/root'), 'PATH': '/usr/local/bin:/usr/bin:/bin'}


def run(command, cwd=None, timeout=300, env=None):
    proc = subprocess.run(command, cwd=cwd, env=env or clean_env(), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, timeout=timeout)
    output = proc.stdout.decode(errors='replace')
    assert proc.returncode == 0, '%s failed (%d):\n%s' % (' '.join(command), proc.returncode, output[-6000:])
    return output


def in_install_space(setup, script, timeout=120):
    """Run a bash script with only ``setup`` (an install space's setup.bash) sourced; its output."""
    return run(['/bin/bash', '-c', 'source %s && %s' % (setup, script)], timeout=timeout)


def cmake_install(source, build, prefix, *options):
    run(['cmake', '-S', source, '-B', build, '-DCMAKE_INSTALL_PREFIX=' + prefix,
         '-DCATKIN_DEVEL_PREFIX=' + os.path.join(build, 'devel'), '-DPYTHON_EXECUTABLE=/usr/bin/python3',
         '-DCATKIN_ENABLE_TESTING=OFF', '-DCMAKE_BUILD_TYPE=Release'] + list(options))
    run(['make', '-C', build, '-j2', '--no-print-directory', 'install'], timeout=600)


def venv_site():
    """The checkout's virtualenv site-packages ('' without one), as tools/setup.sh passes it."""
    python = os.path.join(ROOT, '.ws', 'venv', 'bin', 'python')
    if not os.path.exists(python):
        return ''
    return run([python, '-c', 'import sysconfig; print(sysconfig.get_paths()["purelib"])']).strip()


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    """(install prefix, its setup.bash, a scratch directory): the Pegasus packages installed once."""
    work = tmp_path_factory.mktemp('install')
    prefix_path = []
    if not REAL_MAVROS_MSGS:
        underlay_src = work / 'underlay_src'
        underlay_src.mkdir()
        shutil.copy(os.path.join(ROOT, 'CMakeLists.txt'), str(underlay_src / 'CMakeLists.txt'))
        shutil.copytree(os.path.join(ROOT, 'tests', 'mavros_msgs'), str(underlay_src / 'mavros_msgs'),
                        ignore=shutil.ignore_patterns('CATKIN_IGNORE'))
        cmake_install(str(underlay_src), str(work / 'underlay_build'), str(work / 'underlay'))
        prefix_path = [str(work / 'underlay')]
    prefix = str(work / 'install')
    cmake_install(ROOT, str(work / 'build'), prefix, '-DCATKIN_BLACKLIST_PACKAGES=mavros_msgs',
                  '-DCMAKE_PREFIX_PATH=' + ';'.join(prefix_path), '-Dpegasus_uav_ros_VENV_SITE=' + venv_site())
    scratch = work / 'scratch'
    scratch.mkdir()
    return prefix, os.path.join(prefix, 'setup.bash'), str(scratch)


@pytest.fixture(scope='module')
def report(install):
    _, setup, scratch = install
    output = in_install_space(setup, '/usr/bin/python3 %s %s %s' % (CHECK_SCRIPT, scratch, ' '.join(PACKAGES)))
    return json.loads(output.strip().splitlines()[-1])


def test_the_source_space_is_not_on_the_package_path(install, report):
    prefix = install[0]
    paths = [os.path.realpath(p) for p in report['ros_package_path'].split(':') if p]
    source = os.path.realpath(ROOT)
    assert paths and not [p for p in paths if p == source or p.startswith(source + os.sep)], paths
    for package in PACKAGES:
        assert report['packages'][package]['path'] == os.path.join(prefix, 'share', package)


def test_every_launch_file_is_installed(report):
    for package in PACKAGES:
        sources = sorted(os.path.basename(p) for p in glob.glob(os.path.join(ROOT, package, 'launch', '*.launch')))
        assert sources and report['packages'][package]['launch_files'] == sources


def test_every_installed_launch_file_resolves_and_its_nodes_are_installed(install, report):
    prefix, scratch = install[0], install[2]
    assert len(report['launch']) == sum(len(report['packages'][p]['launch_files']) for p in PACKAGES)
    for name, launch in report['launch'].items():
        assert 'error' not in launch, '%s: %s' % (name, launch['error'])
        assert launch['nodes'], '%s starts no node' % name
        included = [path for path in launch['files'] if path.endswith('.launch')]
        assert included, name
        for path in included:
            # the bring-up launch files include what they write from the fleet file at start (into scratch here)
            assert path.startswith(prefix + os.sep) or path.startswith(scratch + os.sep), \
                '%s includes %s, outside the install space' % (name, path)
        for node in launch['nodes']:
            executable = node['executable']
            assert executable and os.access(executable, os.X_OK), '%s: %s/%s not found' % (
                name, node['package'], node['type'])
            if node['package'] in PACKAGES:
                assert executable.startswith(prefix + os.sep), '%s: %s is not the installed one' % (name, executable)
        for param, path in launch['params'].items():
            assert path.startswith(prefix + os.sep) and os.path.isfile(path), '%s: %s = %s' % (name, param, path)


def test_calibration_files_are_installed_and_used_by_the_launch_files(report):
    sources = sorted(os.path.basename(p) for p in glob.glob(os.path.join(ROOT, 'pegasus_uav_ros', 'calibration',
                                                                         '*.yaml')))
    assert sources and report['packages']['pegasus_uav_ros']['calibration'] == sources
    used = {os.path.basename(p) for launch in report['launch'].values() for p in launch['params'].values()}
    assert {'mobius.yaml', 'sim_camera.yaml'} <= used, used


def test_python_modules_come_from_the_install_space(install, report):
    prefix = install[0]
    for module, path in report['modules'].items():
        assert path.startswith(os.path.join(prefix, 'lib')), '%s: %s' % (module, path)


def test_an_installed_node_runs_with_an_installed_calibration_file(install):
    prefix, setup, scratch = install
    port = free_port()
    script = (
        'export ROS_MASTER_URI=http://127.0.0.1:{port} ROS_HOME={scratch}; '
        'rosmaster --core -p {port} >/dev/null 2>&1 & master=$!; trap "kill $master" EXIT; '
        'for i in $(seq 50); do rosparam list >/dev/null 2>&1 && break; sleep 0.2; done; '
        'rosrun pegasus_uav_ros pegasus_fov.py _camera_file:=$(rospack find pegasus_uav_ros)/calibration/mobius.yaml '
        '_height:=20 && echo RESULT $(rosparam get /pegasus_fov/theta_x_deg) '
        'footprint_x $(rosparam get /pegasus_fov/footprint_x_m) && echo fov $(which pegasus_fov.py || true) '
        '$(rospack find pegasus_uav_ros)').format(port=port, scratch=scratch)
    output = in_install_space(setup, script, timeout=90)
    numbers = output.split('RESULT ', 1)[1].split()
    assert math.isclose(float(numbers[0]), math.degrees(2 * math.atan(MOBIUS_W / (2 * MOBIUS_FX))), rel_tol=1e-6)
    assert numbers[1] == 'footprint_x'
    assert math.isclose(float(numbers[2]), 20 * MOBIUS_W / MOBIUS_FX, rel_tol=1e-6)
    assert os.path.join(prefix, 'share', 'pegasus_uav_ros') in output


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-q']))
