"""The live map node's pure parts (no roscore): the image clients' records it takes, the end of a mission it
finishes on, its latency figures, its parameters."""
import json

import pytest

from pegasus_ros.live_map.config import LiveMapConfig
from pegasus_ros.nodes.live_map_node import PARAMETERS, mission_ended, parse_record, summary_of


@pytest.mark.parametrize('text, expected', [
    (json.dumps({'success': True, 'path': '/images/uav0-3.jpeg', 'index': 3}), ('/images/uav0-3.jpeg', None)),
    (json.dumps({'success': False, 'reason': 'timeout'}), (None, 'transfer failed')),
    (json.dumps({'success': True}), (None, 'no path')),
    (json.dumps({'success': True, 'path': ''}), (None, 'no path')),
    (json.dumps({'success': True, 'path': 7}), (None, 'no path')),
    (json.dumps(['success', True]), (None, 'not a JSON object')),
    ('{success', (None, 'not JSON')),
])
def test_a_record_gives_the_saved_image_or_why_not(text, expected):
    assert parse_record(text) == expected


def test_the_mission_ends_at_complete_or_at_idle_with_the_report_of_the_mission_seen_running():
    running = None
    ended, running = mission_ended({'state': 'IDLE', 'report': {'mission': 1}}, running)
    assert not ended and running is None  # an old report at start: not this mission's
    ended, running = mission_ended({'state': 'RUN', 'mission': 2}, running)
    assert not ended and running == 2
    ended, running = mission_ended({'state': 'IDLE', 'report': {'mission': 1}}, running)
    assert not ended and running == 2
    assert mission_ended({'state': 'IDLE', 'report': {'mission': 2, 'result': 'aborted'}}, running) == (True, None)
    assert mission_ended({'state': 'COMPLETE', 'mission': 2}, running)[0]
    assert not mission_ended({'state': 'IDLE', 'report': 'garbage'}, running)[0]


def test_the_figures_of_a_list_of_seconds():
    assert summary_of([]) == {'count': 0, 'median': None, 'p95': None, 'max': None}
    figures = summary_of([float(v) for v in range(1, 101)])
    assert (figures['count'], figures['max']) == (100, 100.0)
    assert 50.0 <= figures['median'] <= 51.0 and 94.0 <= figures['p95'] <= 96.0


def test_the_engine_settings_are_parameters_with_the_engine_defaults():
    node, engine = PARAMETERS
    assert engine.defaults() == {name: getattr(LiveMapConfig(), name) for name in engine.parameter_names()}
    assert not set(node.parameter_names()) & set(engine.parameter_names())
