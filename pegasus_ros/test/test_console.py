"""The mission console: its formatter, the terminal and log displays, the monitor following a mission, and the
arguments of ./pegasus mission checked before anything starts (no roscore)."""
import io
import os
import re
import subprocess
import sys

import pytest

from pegasus_ros.console import format as fmt
from pegasus_ros.console.cli import main as cli
from pegasus_ros.console.cli import progress_text
from pegasus_ros.console.display import Display
from pegasus_ros.console.launch_args import ArgumentError, check_args, launch_args
from pegasus_ros.console.monitor import MissionMonitor

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAUNCH = os.path.join(ROOT, 'pegasus_ros', 'launch', 'mission_sim.launch')
ANSI = re.compile(r'\x1b\[[0-9;]*[A-Za-z]')


class Clock(object):
    def __init__(self, now=0.0):
        self.now = now

    def __call__(self):
        return self.now


class Tty(io.StringIO):
    encoding = 'utf-8'

    def isatty(self):
        return True


def render(text):
    """The screen a terminal shows after ``text`` (carriage return, newline, cursor up, erase down)."""
    lines, row = [''], 0
    for token in re.split(r'(\x1b\[\d*[AJ]|\r|\n)', text):
        if token == '\n':
            row += 1
            if row == len(lines):
                lines.append('')
        elif token == '\r' or not token:
            continue
        elif token.startswith('\x1b['):
            if token.endswith('A'):
                row -= int(token[2:-1] or 1)
            else:
                del lines[row:]
                lines.append('')
        else:
            lines[row] += token
    return [line for line in lines if line]


def agent(name, **values):
    entry = dict(name=name, status='active', reason='', path_index=0, path_length=10, images=0, images_failed=0,
                 held=[], mode='OFFBOARD', armed=True, battery=0.9, height=30.0)
    entry.update(values)
    return entry


# -- formatter --------------------------------------------------------------------------------------------------
def test_clock_bar_and_stage_line():
    assert fmt.clock(0) == '00:00' and fmt.clock(75.9) == '01:15' and fmt.clock(3725) == '1:02:05'
    assert fmt.stage_line(75, 'survey', 'lockstep') == '[01:15] survey: lockstep'
    assert fmt.bar(0.5, 10, fancy=False) == '[#####-----]'
    assert fmt.bar(0.5, 10) == '█' * 5 + '░' * 5
    assert fmt.bar(None, 4, fancy=False) == '[----]' and fmt.bar(2.0, 4, fancy=False) == '[####]'


def test_a_drone_line_shows_progress_images_battery_snr_and_status():
    line = fmt.drone_line(agent('uav0', path_index=7, images=6, images_failed=1, battery=0.914), snr=31.46,
                          fancy=False, bar_width=10)
    assert '[#######---]' in line and '  7/10 ' in line and 'img  6 (1 failed)' in line
    assert 'bat  91 %' in line and 'SNR 31.5 dB' in line and 'alt  30 m' in line and line.endswith('active')
    line = fmt.drone_line(agent('uav1', status='lost', reason='no heartbeat reply', battery=None, height=None),
                          fancy=False)
    assert 'bat   - %' in line and 'SNR    - dB' in line and line.endswith('lost: no heartbeat reply')
    assert fmt.drone_line(agent('uav2', held=['uav0']), fancy=False).endswith('held for uav0')


def test_events_are_status_changes_holds_failed_images_and_calibrations():
    before = {'agents': [agent('uav0'), agent('uav1')]}
    after = {'agents': [agent('uav0', images_failed=1, transform=dict(yaw_deg=2.5, x=0.0, y=2.0, rms=0.12)),
                        agent('uav1', status='returned', reason='battery 19 %', held=['uav0'])]}
    assert fmt.event_lines(before, after) == [
        'uav0: an image failed (1 so far); the mission goes on',
        'uav0 calibrated: yaw 2.50 deg, offset (0.0, 2.0) m, residual 0.12 m',
        'uav1 returned: battery 19 %', 'uav1 held: too close to uav0']
    assert fmt.event_lines(after, after) == []


def test_result_lines():
    report = {'result': 'completed', 'reason': 'every drone flew its path', 'agents': {
        'uav0': dict(status='done', reason='', visited=10, path_length=10, images=8, images_failed=2,
                     unvisited_viewpoints=[]),
        'uav1': dict(status='lost', reason='no reply', visited=3, path_length=11, images=3, images_failed=0,
                     unvisited_viewpoints=[[1, 2], [3, 4]])}}
    assert fmt.result_lines(report, 300) == [
        '[05:00] mission completed: every drone flew its path',
        fmt.INDENT + 'uav0 done: 10/10 poses, 8 images, 2 failed',
        fmt.INDENT + 'uav1 lost (no reply): 3/11 poses, 3 images, 2 viewpoints unvisited']
    report['links'] = {'/uav0/pegasus_commander': dict(framing='signed', accepted=120, dropped=0),
                       '/pegasus_controller': dict(framing='signed', accepted=300, dropped={'replay': 2})}
    assert fmt.result_lines(report, 300)[-1] == (
        fmt.INDENT + 'links: 2 UDP endpoints, framing signed, 420 datagrams accepted, dropped: /pegasus_controller 2')


# -- display ----------------------------------------------------------------------------------------------------
def test_on_a_terminal_the_live_block_is_redrawn_in_place_under_the_stage_lines():
    stream = Tty()
    display = Display(stream, width=60)
    display.line('[00:01] set-up')
    display.live(['  uav0 1/10', '  uav1 2/10'])
    display.live(['  uav0 2/10', '  uav1 3/10'])
    display.line('[00:09] uav1 lost')
    display.live(['  uav0 3/10'])
    assert render(stream.getvalue()) == ['[00:01] set-up', '[00:09] uav1 lost', '  uav0 3/10']
    assert '\x1b[2A' in stream.getvalue()  # moved up over the two live lines
    display.live(['x' * 200])
    assert all(len(line) < 60 for line in render(stream.getvalue()))  # cut to the width: nothing wraps
    display.clear_live()
    assert render(stream.getvalue()) == ['[00:01] set-up', '[00:09] uav1 lost']


def test_off_a_terminal_the_live_block_is_printed_every_interval_without_escapes():
    stream, clock = io.StringIO(), Clock()
    display = Display(stream, clock=clock, plain_interval=30.0)
    assert not display.tty and not display.fancy
    display.live(['  uav0 1/10'])
    clock.now = 10.0
    display.live(['  uav0 2/10'])           # too soon: not printed
    clock.now = 31.0
    display.live(['  uav0 3/10'])
    display.line('[00:31] return')
    clock.now = 35.0
    display.live(['  uav0 10/10'])
    display.end_live()                       # the last state once more
    assert stream.getvalue().splitlines() == ['  uav0 1/10', '  uav0 3/10', '[00:31] return', '  uav0 10/10']
    assert '\x1b' not in stream.getvalue()


# -- monitor ----------------------------------------------------------------------------------------------------
def follow_a_mission(stream, tty):
    clock = Clock(1000.0)
    display = Display(stream, tty=tty, width=150, clock=clock, plain_interval=30.0)
    monitor = MissionMonitor(display, clock, network='ns3')
    states = []

    def state(name, t, step=None, **agents):
        clock.now = 1000.0 + t
        message = {'state': name, 'mission': 1, 'step': step, 'steps': 3,
                   'agents': [agents.get(n, agent(n, path_length=3)) for n in ('uav0', 'uav1')]}
        states.append(message)
        monitor.on_state(message)

    monitor.on_nodes(12)
    monitor.on_emulator_started()
    clock.now = 1030.0
    monitor.tick()
    monitor.on_ready(True)
    state('IDLE', 31)
    state('PLAN', 32)
    monitor.on_stats({'area_m2': 2500.0, 'viewpoints': 25, 'grid_size_m': 10.0, 'hover_height_m': 30.0,
                      'images_expected': 25, 'ground_sampling_distance_cm': None, 'mesh_constraint': 'connected',
                      'mesh_distance_m': 40.0, 'max_station_distance_m': 39.4, 'max_inter_agent_distance_m': 31.6,
                      'uncovered': 0, 'unreachable': 0, 'warnings': [],
                      'agents': {'uav0': {'poses': 3, 'images': 3, 'path_length_m': 154.0, 'flight_time_s': 146.0,
                                          'battery_fraction': 0.12}}})
    state('TAKE_OFF', 40)
    state('CALIBRATE', 55)
    for k in range(3):
        monitor.on_snr('uav0', 30.0)
        monitor.on_snr('uav0', float('nan'))
        state('RUN', 80 + 40 * k, step=k, uav0=agent('uav0', path_length=3, path_index=k + 1, images=k + 1),
              uav1=agent('uav1', path_length=3, path_index=1, status='lost' if k else 'active',
                         reason='no heartbeat reply' if k else ''))
    report = {'mission': 1, 'result': 'completed', 'reason': 'every drone still in the mission flew its path',
              'agents': {'uav0': dict(status='done', reason='', visited=3, path_length=3, images=3)}}
    clock.now = 1199.0
    monitor.on_snr('uav0', 30.0)
    state('COMPLETE', 200, uav0=agent('uav0', path_length=3, path_index=3, images=3, status='done'))
    clock.now = 1201.0
    monitor.on_state({'state': 'IDLE', 'mission': 1, 'agents': [], 'report': report})
    return monitor


def test_the_monitor_follows_a_mission_stage_by_stage_on_a_terminal():
    stream = Tty()
    monitor = follow_a_mission(stream, tty=True)
    screen = render(stream.getvalue())
    stages = [line for line in screen if re.match(r'^\[\d\d:\d\d\] ', line)]
    assert [line.split(' ', 1)[1].split(':')[0] for line in stages] == [
        'set-up', 'emulator', 'emulator ready', 'planning', 'take-off', 'calibration', 'survey', 'uav1 lost',
        'return', 'mission completed']
    assert stages[0].startswith('[00:00]') and stages[-1].startswith('[03:21]')
    assert fmt.INDENT + 'area 2500 m², 25 viewpoints on a 10 m grid at 30 m, 25 images expected' in screen
    # the fleet's last state stays above the result; the SNR is the mean of the finite values
    fleet = [line for line in screen if line.startswith('  uav0 ')]
    assert len(fleet) == 1 and '3/3' in fleet[0] and 'SNR 30.0 dB' in fleet[0]
    assert not [line for line in screen if 'loading ns-3 ...' in line]  # the emulator's live line went away
    assert monitor.finished and monitor.report['result'] == 'completed'


def test_the_monitor_in_a_log_prints_plain_lines():
    stream = io.StringIO()
    follow_a_mission(stream, tty=False)
    lines = stream.getvalue().splitlines()
    assert '\x1b' not in stream.getvalue()
    assert any(line.startswith('[03:21] mission completed') for line in lines)
    assert sum(1 for line in lines if line.startswith('  uav0 ')) >= 3  # periodic, not once a second


def test_an_interruption_says_where_the_mission_was():
    stream = io.StringIO()
    monitor = MissionMonitor(Display(stream, tty=False), Clock(5.0))
    monitor.on_state({'state': 'RUN', 'mission': 1, 'agents': [agent('uav0')]})
    monitor.on_interrupted()
    assert stream.getvalue().splitlines()[-1] == '[00:00] interrupted (Ctrl-C) in RUN'


def test_a_launch_that_ends_early_is_said_so():
    stream = io.StringIO()
    monitor = MissionMonitor(Display(stream, tty=False), Clock(5.0))
    monitor.on_launch_ended()
    assert 'the launch ended before the mission did' in stream.getvalue()
    assert not monitor.finished


def test_the_latest_progress_of_a_log_of_tqdm_bars():
    log = 'features:  10%|█         | 2/21 [00:01<00:09]\rfeatures:  14%|█▍        | 3/21 [00:01<00:08]\r' \
          'matching 217 image pairs near each other by GPS\nmatching:   4%|▍         | 8/179 [00:01<00:28]\rmat'
    assert progress_text(log) == 'matching 8/179 (4 %)'
    assert progress_text('reading images: 0it [00:00, ?it/s]\r') == 'reading images'
    assert progress_text('') == '' and progress_text('outputs in /tmp/map\n') == 'outputs in /tmp/map'


# -- arguments --------------------------------------------------------------------------------------------------
@pytest.fixture(scope='module')
def declared():
    return launch_args(LAUNCH)


def test_the_known_arguments_are_the_launch_files_own(declared):
    assert {'count', 'region_file', 'network', 'record', 'output_dir'} <= set(declared)
    assert not [name for name in declared if name.startswith('_')]  # computed in the file, not settable
    assert declared['count'].default == '3'
    assert check_args(['count:=12'], declared) == {'count': '12'}  # any number of drones


@pytest.mark.parametrize('argv, message', [
    (['count:=abc'], 'count:=abc must be a whole number of drones'),
    (['count:=0'], 'count:=0 must be from 1 to any'),  # mission_sim.launch takes any number of drones
    (['region_file:=/nonexistent.yaml'], 'region_file:=/nonexistent.yaml: no such file'),
    (['network:=wifi'], 'network:=wifi must be one of direct, ns3'),
    (['mesh_distance:=-4'], 'mesh_distance:=-4 must be positive'),
    (['origin_latitude:=91'], 'origin_latitude:=91 must be within -90..90'),
    (['record:=yes'], 'record:=yes must be true or false'),
    (['sim_host:=maybe'], 'sim_host:=maybe must be true or false'),
    (['insecure:=yes'], 'insecure:=yes must be true or false'),
    (['realtime_priority:=100'], 'realtime_priority:=100 must be a whole number from 0 (none) to 99'),
    (['fleet_file:=/nonexistent.yaml'], 'fleet_file:=/nonexistent.yaml: no such file'),
    (['colour:=red'], 'unknown argument colour (known: count, fleet_file, region_file'),
    (['count=3'], "'count=3' is not an argument: give name:=value"),
    (['count:=2', 'count:=3'], 'count is given twice'),
])
def test_a_wrong_argument_is_refused_with_its_name_and_why(declared, argv, message):
    with pytest.raises(ArgumentError) as error:
        check_args(argv, declared)
    assert str(error.value).startswith(message)


def test_gui_needs_a_display(declared, monkeypatch):
    monkeypatch.delenv('DISPLAY', raising=False)
    with pytest.raises(ArgumentError, match='gui:=true opens rviz, which needs a display: DISPLAY is not set'):
        check_args(['gui:=true'], declared)
    assert check_args(['gui:=false'], declared) == {'gui': 'false'}
    monkeypatch.setenv('DISPLAY', ':99')
    assert check_args(['gui:=true'], declared) == {'gui': 'true'}
    with pytest.raises(ArgumentError, match='gui:=yes must be true or false'):
        check_args(['gui:=yes'], declared)


def test_a_region_file_is_read_as_the_planner_reads_it(declared, tmp_path):
    bow_tie = tmp_path / 'bow_tie.yaml'
    bow_tie.write_text('polygon: [[0, 0], [20, 20], [20, 0], [0, 20]]\n')
    with pytest.raises(ArgumentError, match='self-intersecting'):
        check_args(['region_file:=%s' % bow_tie], declared)
    square = tmp_path / 'square.csv'
    square.write_text('0,0\n30,0\n30,30\n0,30\n')
    assert check_args(['region_file:=%s' % square, 'count:=2', 'verbose:=true'], declared) == {
        'region_file': str(square), 'count': '2', 'verbose': 'true'}


def run_check(tmp_path, *argv):
    shell = str(tmp_path / 'checked.sh')
    proc = subprocess.run([sys.executable, '-m', 'pegasus_ros.console.cli', 'check', LAUNCH, '--output',
                           str(tmp_path / 'out'), '--shell', shell, '--'] + list(argv),
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True, timeout=120)
    return proc, shell


def test_the_check_command_exits_2_with_one_line(tmp_path):
    proc, shell = run_check(tmp_path, 'count:=abc')
    assert proc.returncode == 2 and proc.stdout == ''
    assert proc.stderr.strip().splitlines() == ['pegasus mission: count:=abc must be a whole number of drones']
    assert not os.path.exists(shell)


def test_the_check_command_writes_the_arguments_for_the_shell_and_a_banner(tmp_path):
    region = tmp_path / 'field.csv'
    region.write_text('0,0\n35,0\n35,40\n0,40\n')
    proc, shell = run_check(tmp_path, 'count:=1', 'region_file:=%s' % region, 'network:=direct', 'verbose:=true',
                            'movement:=towards')
    assert proc.returncode == 0, proc.stderr
    banner = proc.stdout.splitlines()[0]
    assert banner.startswith('Pegasus mission: 1 simulated drone over %s (4 vertices, 35 x 40 m, 1400 m²)' % region)
    assert 'network direct' in banner and str(tmp_path / 'out') in banner
    values = subprocess.run(['bash', '-c', ' source "$1"; printf "%s\\n" "$PEGASUS_VERBOSE" "$PEGASUS_NETWORK" '
                             '"$PEGASUS_OUT" "${PEGASUS_ARGS[@]}"', 'check', shell],
                            stdout=subprocess.PIPE, universal_newlines=True, check=True).stdout.splitlines()
    assert values == ['true', 'direct', str(tmp_path / 'out'), 'count:=1', 'region_file:=%s' % region,
                      'network:=direct', 'movement:=towards']


def test_the_cli_refuses_an_unknown_command(capsys):
    assert cli(['colour']) == 2 and 'usage' in capsys.readouterr().err


def test_the_console_reads_the_launch_pid_that_mission_sh_gives_it():
    """A launch that fails at load must end the console (else ./pegasus mission waits forever): the console needs
    the pid, which rosgraph's remappings leave out (a private parameter assignment)."""
    import rosgraph.names

    from pegasus_ros.nodes.console_node import launch_pid
    argv = ['pegasus_console.py', '__name:=pegasus_console', '_network:=ns3', '_launch_pid:=4242', '_started:=1.5']
    assert '_launch_pid' not in rosgraph.names.load_mappings(argv)
    assert launch_pid(argv) == 4242
    assert launch_pid(['pegasus_console.py']) == launch_pid(['pegasus_console.py', '_launch_pid:=x']) == 0
