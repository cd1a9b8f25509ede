"""The emulator's signal/noise trace text (pure logic)."""
import math

import pytest

from pegasus_ros.network.snr import TraceFormatError, format_trace, parse_trace, snr_db


def test_round_trip():
    text = format_trace('uav1', -61.234, -93.97)
    assert text == '/uav1/-61.23/-93.97'
    node, signal, noise = parse_trace(text.encode())
    assert node == 'uav1' and signal == pytest.approx(-61.23) and noise == pytest.approx(-93.97)
    assert snr_db(signal, noise) == pytest.approx(32.74)


def test_nothing_heard_is_nan_not_a_value():
    assert format_trace('control_station', math.nan, math.nan) == '/control_station/nan/nan'
    node, signal, noise = parse_trace(b'/control_station/nan/nan')
    assert node == 'control_station' and math.isnan(snr_db(signal, noise))


def test_integers_are_accepted():
    assert parse_trace(b'/uav0/-60/-90') == ('uav0', -60.0, -90.0)


@pytest.mark.parametrize('data', [
    b'', b'garbage', b'uav0/-60/-90', b'/uav0/-60', b'/uav0/-60/-90/1', b'//-60/-90', b'/uav 0/-60/-90',
    b'/uav0/abc/-90', b'/uav0/-60/nan', b'/uav0/inf/-90', b'\xff\xfe/x', b'/' + b'a' * 300 + b'/1/2',
])
def test_malformed_datagrams_raise(data):
    with pytest.raises(TraceFormatError):
        parse_trace(data)
