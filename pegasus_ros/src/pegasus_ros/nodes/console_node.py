"""pegasus_console: a mission followed in a terminal, as a person running a long job expects it.

The stages as they start (set-up, emulator loading, planning with the plan's figures, take-off, calibration,
survey, return), events worth a line (a drone lost or sent home, a failed image, each drone's calibration),
one live line per drone while the fleet flies (path index of length with a progress bar, images, battery, link
SNR, height, mode, status: redrawn in place on a terminal, plain lines every ``~plain_interval`` otherwise)
and the mission's result. ``./pegasus mission`` runs it in the foreground while roslaunch's own output goes
to the log folder; on a real GCS run it in a terminal of its own (``rosrun pegasus_ros pegasus_console.py
_exit_at_end:=false``). Formatting: :mod:`pegasus_ros.console` (pure).

:ROS Parameters:
    ``~network`` (str, ``direct``): ``ns3`` shows the emulator's loading stage until ``~ready_topic``.
    ``~ready_topic`` (str, ``/pegasus_net_sim/ready``, std_msgs/Bool).
    ``~launch_pid`` (int, 0): the roslaunch process of the mission; the console waits for the ROS master while
    it runs and ends when it ends (0: no such process).
    ``~started`` (float, 0: now): the run's start (seconds since the epoch), for the elapsed times.
    ``~plain_interval`` (float, 30 s): how often the live block is printed when stdout is not a terminal.
    ``~exit_at_end`` (bool, true): end once the first mission it follows is over. Exit status 0 when that
    mission completed, 130 when stopped by Ctrl-C (tools/mission.sh then shuts the launch down), 1 otherwise.
    ``~snr_topic_prefix`` (str, ``pegasus/network/snr``).
:ROS Subscribers:
    ``pegasus/mission/state`` and ``pegasus/plan/stats`` (std_msgs/String, JSON), ``~ready_topic``,
    ``<snr_topic_prefix>/<ns>`` (std_msgs/Float64) for every drone the mission state names.
"""
import dataclasses
import json
import sys
import threading
import time

import rosgraph
import rospy
from std_msgs.msg import Bool, Float64, String

from pegasus_ros.console.display import Display
from pegasus_ros.console.monitor import MissionMonitor, process_alive
from pegasus_uav_ros.params import ParameterSet


@dataclasses.dataclass
class ConsoleOptions:
    network: str = 'direct'
    ready_topic: str = '/pegasus_net_sim/ready'
    launch_pid: int = 0
    started: float = 0.0
    plain_interval: float = 30.0
    exit_at_end: bool = True
    snr_topic_prefix: str = 'pegasus/network/snr'


PARAMETERS = (ParameterSet(ConsoleOptions),)
INTERRUPTED = 130  #: the exit status of a console stopped by Ctrl-C (SIGINT), as a shell reports one


class ConsoleNode(object):
    def __init__(self, monitor, options):
        self.monitor, self.options = monitor, options
        self.lock = threading.Lock()
        self.prefix = options.snr_topic_prefix.rstrip('/')
        self.known = set()
        self.subscribers = [
            rospy.Subscriber('pegasus/mission/state', String, self.on_state, queue_size=20),
            rospy.Subscriber('pegasus/plan/stats', String, self.on_stats, queue_size=2)]
        if options.network == 'ns3':
            self.subscribers.append(rospy.Subscriber(options.ready_topic, Bool, self.on_ready, queue_size=1))
        self.master = rosgraph.Master(rospy.get_name())

    def call(self, function, *args):
        with self.lock:
            function(*args)

    def on_state(self, msg):
        try:
            state = json.loads(msg.data)
        except ValueError:
            return
        for entry in state.get('agents') or []:
            name = entry.get('name')
            if name and name not in self.known:
                self.known.add(name)
                self.subscribers.append(rospy.Subscriber('%s/%s' % (self.prefix, name), Float64, self.on_snr,
                                                         callback_args=name, queue_size=20))
        self.call(self.monitor.on_state, state)

    def on_stats(self, msg):
        try:
            self.call(self.monitor.on_stats, json.loads(msg.data))
        except ValueError:
            pass

    def on_ready(self, msg):
        self.call(self.monitor.on_ready, bool(msg.data))

    def on_snr(self, msg, name):
        self.call(self.monitor.on_snr, name, msg.data)

    def count_nodes(self):
        try:
            publishers, subscribers, services = self.master.getSystemState()
        except Exception:  # the master is going away: nothing to count
            return None
        nodes = {n for _, names in publishers + subscribers + services for n in names}
        return len(nodes - {rospy.get_name(), '/rosout'})

    def run(self):
        """Tick once a second until the mission is over (with ``exit_at_end``), the launch ends or ROS shuts
        down; returns the exit status: 0 the mission completed, 130 interrupted (Ctrl-C), 1 otherwise."""
        while True:
            if rospy.is_shutdown():
                self.call(self.monitor.on_interrupted)
                return INTERRUPTED
            if self.monitor.stage == 'set-up':
                count = self.count_nodes()
                if count is not None:
                    self.call(self.monitor.on_nodes, count)
                    if count and self.options.network == 'ns3':
                        self.call(self.monitor.on_emulator_started)
            self.call(self.monitor.tick)
            if self.monitor.finished and self.options.exit_at_end:
                break
            if not process_alive(self.options.launch_pid):
                self.call(self.monitor.on_launch_ended)
                break
            time.sleep(1.0)
        report = self.monitor.report or {}
        return 0 if report.get('result') == 'completed' else 1


def launch_pid(argv):
    """The ``_launch_pid:=N`` of a command line (0 without one). Read by hand: rosgraph's load_mappings skips
    private parameter assignments (``_name:=value``), so it never gives it."""
    for arg in argv:
        if arg.startswith('_launch_pid:='):
            try:
                return int(arg.split(':=', 1)[1])
            except ValueError:
                return 0
    return 0


def wait_for_master(pid):
    """Wait for the ROS master while the launch process ``pid`` (0: any) runs; False if it ended first."""
    while not rosgraph.is_master_online():
        if not process_alive(pid):
            return False
        time.sleep(0.3)
    return True


def main():
    # the master is not up yet when ./pegasus mission starts the console: wait for it (while the launch runs)
    # before rospy, which needs it; ~launch_pid is read from the command line's _launch_pid:= for that
    pid = launch_pid(sys.argv)
    display = Display(sys.stdout)
    try:
        master_up = wait_for_master(pid)
    except KeyboardInterrupt:
        sys.exit(INTERRUPTED)
    if not master_up:
        display.line('pegasus_console: the launch ended before the ROS master was up (see the logs)')
        sys.exit(1)
    rospy.init_node('pegasus_console', anonymous=True)
    try:
        options = PARAMETERS[0].read(rospy)
    except (TypeError, ValueError) as exc:
        rospy.logfatal('pegasus_console: bad parameter: %s', exc)
        sys.exit(1)
    display.plain_interval = float(options.plain_interval)
    monitor = MissionMonitor(display, clock=time.time, network=options.network, started=options.started or None)
    status = ConsoleNode(monitor, options).run()
    rospy.signal_shutdown('mission over')
    sys.exit(status)
