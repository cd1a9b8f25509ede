"""Traffic statistics of the emulated mesh: summary, JSON and chart files (pure logic)."""
import json
import os

import pytest

from pegasus_ros.network import statistics

SNAPSHOT = {
    'simulation_time': 12.5,
    'endpoints': [{'node': 'uav0', 'port': 5444, 'from_app': 3, 'to_app': 3}],
    'air': {'by_kind': {'80211_control': {'packets': 6, 'bytes': 84}, 'olsr': {'packets': 2, 'bytes': 200},
                        'system': {'packets': 12, 'bytes': 1716}},
            'by_flow': {'uav0/control': {'packets': 12, 'bytes': 1716}}},
    'routes': {'control_station': [{'destination': 'uav0', 'next_hop': 'uav0', 'hops': 1}]},
}


def test_summary_shares_and_totals():
    summary = statistics.summarize(SNAPSHOT, extra={'nodes': ['control_station', 'uav0']})
    air = summary['air']
    assert air['total_packets'] == 20 and air['total_bytes'] == 2000
    assert air['by_kind']['system']['packet_share'] == pytest.approx(60.0)
    assert air['by_kind']['olsr']['byte_share'] == pytest.approx(10.0)
    assert sum(k['packet_share'] for k in air['by_kind'].values()) == pytest.approx(100.0)
    assert summary['nodes'] == ['control_station', 'uav0'] and summary['routes'] == SNAPSHOT['routes']
    assert SNAPSHOT['air']['by_kind']['olsr'] == {'packets': 2, 'bytes': 200}  # input untouched


def test_empty_snapshot_has_zero_shares():
    summary = statistics.summarize({'air': {'by_kind': {}, 'by_flow': {}}})
    assert summary['air']['total_packets'] == 0 and summary['air']['by_kind'] == {}


def test_files_are_written_complete_and_nothing_else_is_left(tmp_path):
    summary = statistics.summarize(SNAPSHOT)
    statistics.write_json(str(tmp_path / 'stats.json'), summary)
    statistics.write_chart(str(tmp_path / 'stats.png'), summary)
    assert json.loads((tmp_path / 'stats.json').read_text()) == json.loads(json.dumps(summary))
    assert (tmp_path / 'stats.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert sorted(os.listdir(str(tmp_path))) == ['stats.json', 'stats.png']


def test_a_failed_write_leaves_no_file(tmp_path):
    with pytest.raises(TypeError):
        statistics.write_json(str(tmp_path / 'stats.json'), {'bad': object()})
    assert os.listdir(str(tmp_path)) == []
