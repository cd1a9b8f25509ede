"""``--watch``: images dropped into a folder (atomically, as the image client saves them) at a mission's pace
build the mosaic as they come; a DONE file or SIGINT finishes the final map."""
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time

import pytest
from live_map_helpers import SIM_CAMERA

from pegasus_ros.live_map.cli import lower_priority
from pegasus_testing.survey_sim import simulate_survey
from pegasus_testing.wait import wait_until
from pegasus_uav_ros.atomic_file import atomic_write
from pegasus_uav_ros.sim.frames import THESIS_ORIGIN

ORIGIN = '%.6f,%.6f,%.1f' % THESIS_ORIGIN


@pytest.fixture(scope='module')
def survey(tmp_path_factory):
    base = tmp_path_factory.mktemp('watch')
    truth = simulate_survey(str(base / 'images'), SIM_CAMERA, drones=1, columns=3, rows=2, width=20.0,
                            length=12.0, height=30.0, seed=6)
    return {'base': base, 'names': [t['name'] for t in truth]}


def start(watch, out, *extra):
    code = 'import sys; from pegasus_ros.live_map.cli import main; sys.exit(main())'
    return subprocess.Popen([sys.executable, '-c', code, '--watch', str(watch), '--out', str(out), '--camera-file',
                             SIM_CAMERA, '--origin', ORIGIN] + list(extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def drop(survey, watch, names, interval=0.5):
    for name in names:
        atomic_write(str(watch / name), open(str(survey['base'] / 'images' / name), 'rb').read())
        time.sleep(interval)


def test_done_file_finishes_the_final_map(survey, tmp_path):
    watch, out = tmp_path / 'incoming', tmp_path / 'map'
    watch.mkdir()
    viewpoints = tmp_path / 'viewpoints.json'
    viewpoints.write_text(json.dumps([[0.0, 6.0], [400.0, 0.0]]))
    proc = start(watch, out, '--viewpoints', str(viewpoints))
    try:
        drop(survey, watch, survey['names'][:3])
        wait_until(lambda: os.path.exists(str(out / 'mosaic.tif')), 20, 'mosaic.tif written while images arrive')
        (watch / 'notes.txt').write_text('not an image')
        drop(survey, watch, survey['names'][3:])
        (watch / 'DONE').write_text('')
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr.decode()
    assert 'final map: ' in stdout.decode() and '6 images accepted, 0 skipped' in stdout.decode()
    report = json.load(open(str(out / 'map_report.json')))
    assert report['images_total'] == 6 and report['images_registered'] >= 5
    assert [c['status'] for c in report['coverage']] == ['registered', 'uncovered']
    assert report['live_sfm']['feature_extractions'] == 6          # the final map came from the live state
    for name in ('mosaic.tif', 'orthophoto.tif', 'dsm.tif', 'point_cloud.ply', 'cameras.csv', 'cameras.geojson'):
        assert os.path.getsize(str(out / name)) > 0, name
    assert sorted(os.listdir(str(watch))) == sorted(survey['names'] + ['DONE', 'notes.txt'])   # input untouched


def test_sigint_finishes_with_what_has_arrived(survey, tmp_path):
    watch, out = tmp_path / 'incoming', tmp_path / 'map'
    watch.mkdir()
    proc = start(watch, out, '--no-refine')
    try:
        drop(survey, watch, survey['names'][:4], interval=0.3)
        wait_until(lambda: os.path.exists(str(out / 'mosaic.tif')), 20, 'mosaic.tif written')
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, stderr.decode()
    report = json.load(open(str(out / 'map_report.json')))
    assert report['images_total'] == 4 and report['live_map']['images_received'] == 4


def test_bad_arguments_are_refused(survey, tmp_path):
    proc = start(tmp_path / 'missing', tmp_path / 'map', '--no-refine')
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 2 and 'does not exist' in stderr.decode()
    watch = tmp_path / 'w'
    watch.mkdir()
    proc = start(watch, watch / 'map', '--no-refine')
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 2 and 'never modified' in stderr.decode()
    few = tmp_path / 'few'
    few.mkdir()
    shutil.copy(str(survey['base'] / 'images' / survey['names'][0]), str(few))
    (few / 'DONE').write_text('')
    proc = start(few, tmp_path / 'few_map', '--no-refine')
    stdout, _ = proc.communicate(timeout=60)
    assert proc.returncode == 1 and 'no final map: only 1 images accepted' in stdout.decode()
    assert os.path.exists(str(tmp_path / 'few_map' / 'mosaic.tif'))


def test_lower_priority_nices_the_calling_thread_only_and_says_why_it_cannot():
    base = os.getpriority(os.PRIO_PROCESS, 0)
    seen = {}

    def worker():
        seen['problem'] = lower_priority(3)
        seen['niceness'] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
        seen['bad'] = lower_priority('not a number')

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join(10)
    assert seen['problem'] is None and seen['niceness'] == base + 3
    assert os.getpriority(os.PRIO_PROCESS, 0) == base  # the process (its main thread) is unchanged
    assert 'not a number' in seen['bad']
