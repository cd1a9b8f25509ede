"""The refined map grown during the flight and the final map finished from it: equal (within tolerance) to the
offline build of the same images, with every image's features extracted once."""
import csv
import os

import numpy as np
import pytest
from live_map_helpers import SIM_CAMERA, feed

from pegasus_ros.live_map.config import LiveMapConfig
from pegasus_ros.live_map.engine import LiveMap
from pegasus_ros.mapping import sfm
from pegasus_ros.mapping.images import parse_camera_files
from pegasus_testing.survey_sim import camera_errors, simulate_survey
from pegasus_uav_ros.geodesy import EnuFrame
from pegasus_uav_ros.sim.frames import THESIS_ORIGIN, world_frame


@pytest.fixture(scope='module')
def maps(tmp_path_factory):
    """12 images of two drones (4 x 3 grid over 30 x 24 m at 30/32 m), GPS noise 1 m / 1.5 m: the live map fed
    one image a second with a refine worker, and the offline build of the same folder."""
    base = tmp_path_factory.mktemp('incremental')
    image_dir = str(base / 'images')
    truth = simulate_survey(image_dir, SIM_CAMERA, drones=2, columns=4, rows=3, width=30.0, length=24.0,
                            height=30.0, centre=(35.0, -30.0), seed=3)
    live = LiveMap(str(base / 'live'), SIM_CAMERA, LiveMapConfig(refine_period_s=4.0), origin=THESIS_ORIGIN,
                   viewpoints=[t['position'][:2] for t in truth])
    feed(live, [os.path.join(image_dir, t['name']) for t in truth], interval=1.0)
    during = live.status()
    before_finish = dict(live.incremental.extractions)
    queued = [r.name for r in live.incremental.queue]
    report = live.finish()
    offline = sfm.build_map_sfm(image_dir, str(base / 'offline'), parse_camera_files([SIM_CAMERA]),
                                sfm.SfmOptions(origin=THESIS_ORIGIN, threads=2))
    return {'truth': truth, 'live': live, 'during': during, 'before_finish': before_finish, 'queued': queued,
            'report': report, 'offline': offline, 'base': base}


def test_the_refined_map_is_refreshed_during_the_flight(maps):
    refined = maps['during']['refined']
    assert refined['refreshes'] >= 1 and refined['error'] is None
    assert maps['during']['images_registered'] >= 3
    assert maps['during']['orthophoto_path'] and maps['during']['dsm_path']


def test_finish_reuses_the_features_extracted_as_the_images_arrived(maps):
    status = maps['report']['live_sfm']
    assert status['images_with_features'] == status['feature_extractions'] == 12    # once per image
    assert max(maps['live'].incremental.extractions.values()) == 1
    # finish extracted only what had not been extracted yet
    assert sorted(set(maps['live'].incremental.extractions) - set(maps['before_finish'])) == sorted(maps['queued'])
    assert not os.path.exists(os.path.join(maps['live'].out_dir, '.live-sfm'))


def test_the_final_map_equals_the_offline_build(maps):
    report, offline = maps['report'], maps['offline']
    assert report['images_total'] == offline['images_total'] == 12
    assert report['images_registered'] >= offline['images_registered'] - 1 and report['images_registered'] >= 11
    assert report['mean_reprojection_error_px'] < 1.0
    for name in report['files']:
        assert os.path.exists(os.path.join(maps['live'].out_dir, name.rstrip('/'))), name
    rows = {}
    for label in ('live', 'offline'):
        rows[label] = {r['name']: r for r in csv.DictReader(open(str(maps['base'] / label / 'cameras.csv')))}
    both = [n for n in rows['live'] if rows['live'][n]['registered'] == rows['offline'][n]['registered'] == 'true']
    assert len(both) >= 11
    diff = np.array([[float(rows['live'][n][k]) - float(rows['offline'][n][k])
                      for k in ('easting', 'northing', 'altitude')] for n in both])
    assert np.sqrt(np.mean((diff ** 2).sum(axis=1))) < 0.3
    world = world_frame(*THESIS_ORIGIN)
    live_error, gps_error = camera_errors(maps['live'].out_dir, maps['truth'], world, EnuFrame(*THESIS_ORIGIN))
    assert live_error['rms_3d_m'] < 1.0 and live_error['rms_3d_m'] < gps_error['rms_3d_m']
    a, b = report['orthophoto']['bounds'], offline['orthophoto']['bounds']
    assert np.max(np.abs(np.array(a) - np.array(b))) < 2.0


def test_the_report_carries_coverage_and_the_live_figures(maps):
    report = maps['report']
    assert [c['status'] for c in report['coverage']].count('registered') >= 11
    assert report['live_map']['images_accepted'] == 12 and report['skipped'] == []
    assert report['final_map_time_s'] > 0 and report['peak_rss_mib'] > 0
