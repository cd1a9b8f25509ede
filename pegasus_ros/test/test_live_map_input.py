"""Bad images are skipped with a reason and counted, the live map goes on, and its bounds are refused up front."""
import json
import os

import cv2
import numpy as np
import pytest
from live_map_helpers import SIM_CAMERA

from pegasus_ros.live_map.config import LiveMapConfig
from pegasus_ros.live_map.engine import SKIP_REASONS, LiveMap
from pegasus_testing.survey_sim import simulate_survey
from pegasus_uav_ros.images.exif import CameraTags, GeoTag, insert_exif, read_geotag
from pegasus_uav_ros.sim.frames import THESIS_ORIGIN


@pytest.fixture(scope='module')
def survey(tmp_path_factory):
    """6 good images (3 x 2 grid over 20 x 12 m at 30 m) and one of every kind of bad one."""
    base = tmp_path_factory.mktemp('input')
    good = str(base / 'good')
    truth = simulate_survey(good, SIM_CAMERA, drones=1, columns=3, rows=2, width=20.0, length=12.0, height=30.0,
                            seed=2)
    bad = base / 'bad'
    bad.mkdir()
    first = open(os.path.join(good, truth[0]['name']), 'rb').read()
    tag = read_geotag(first)
    camera = CameraTags('Pegasus', 'sim_camera', 500.0, 640, 480, 0.0)
    pixels = cv2.imdecode(np.frombuffer(first, np.uint8), cv2.IMREAD_COLOR)

    def jpeg(image):
        return cv2.imencode('.jpg', image)[1].tobytes()
    (bad / 'uav9-0.jpeg').write_bytes(insert_exif(jpeg(pixels), None, camera, tag.fix_time))
    (bad / 'uav9-1.jpeg').write_bytes(first[:len(first) // 2])
    far = GeoTag(tag.latitude + 0.1, tag.longitude, tag.altitude_msl, tag.fix_time, tag.heading_deg)
    (bad / 'uav9-2.jpeg').write_bytes(insert_exif(jpeg(pixels), far, camera, tag.fix_time))
    (bad / 'uav9-3.jpeg').write_bytes(insert_exif(jpeg(pixels[:400]), tag, camera, tag.fix_time))
    no_heading = GeoTag(tag.latitude, tag.longitude, tag.altitude_msl, tag.fix_time, None)
    (bad / 'uav9-4.jpeg').write_bytes(insert_exif(jpeg(pixels), no_heading, camera, tag.fix_time))
    (bad / 'uav9-5.jpeg').write_bytes(b'not a jpeg at all')
    broken_exif = bytearray(first)
    exif_at = first.index(b'Exif\x00\x00')
    broken_exif[exif_at + 6:exif_at + 14] = b'\xff' * 8
    (bad / 'uav9-6.jpeg').write_bytes(bytes(broken_exif))
    expected = {'uav9-0.jpeg': 'no_geotag', 'uav9-1.jpeg': 'corrupt_jpeg', 'uav9-2.jpeg': 'outside_region',
                'uav9-3.jpeg': 'camera_mismatch', 'uav9-4.jpeg': 'no_heading', 'uav9-5.jpeg': 'corrupt_jpeg',
                'uav9-6.jpeg': 'bad_exif'}
    return {'base': base, 'good': [os.path.join(good, t['name']) for t in truth], 'bad': bad, 'expected': expected}


def test_bad_images_are_skipped_with_reasons_and_the_map_goes_on(survey):
    out = str(survey['base'] / 'map')
    live = LiveMap(out, SIM_CAMERA, LiveMapConfig(refine=False), origin=THESIS_ORIGIN)
    good = survey['good']
    outcomes = [live.add_image(good[0])]
    for name in sorted(survey['expected']):
        outcomes.append(live.add_image(str(survey['bad'] / name)))
    outcomes.append(live.add_image(good[0]))                    # the same image again
    outcomes += [live.add_image(p) for p in good[1:]]
    reasons = {o.name: o.reason.split(':')[0] for o in outcomes[1:8]}
    assert reasons == survey['expected']
    assert outcomes[8].reason.startswith('duplicate: ')
    assert all(o.accepted for o in [outcomes[0]] + outcomes[9:])
    assert all(len(o.reason) > len(o.reason.split(':')[0]) + 5 for o in outcomes if not o.accepted)  # explained
    status = live.status()
    assert status['images_received'] == 14 and status['images_accepted'] == 6
    assert status['images_skipped'] == {'no_geotag': 1, 'corrupt_jpeg': 2, 'outside_region': 1,
                                        'camera_mismatch': 1, 'no_heading': 1, 'bad_exif': 1, 'duplicate': 1}
    assert set(status['images_skipped']) <= set(SKIP_REASONS)
    report = live.finish()
    assert report['images_total'] == 6 and report['images_registered'] >= 5
    saved = json.load(open(os.path.join(out, 'map_report.json')))
    assert sorted((s['name'], s['reason']) for s in saved['skipped']) == sorted(
        list(survey['expected'].items()) + [(os.path.basename(good[0]), 'duplicate')])
    assert saved['live_map']['images_skipped'] == status['images_skipped']
    assert live.add_image(good[0]).reason.startswith('finished: ')


def test_a_region_skips_images_far_outside_it(survey):
    square = [(-30.0, -30.0), (30.0, -30.0), (30.0, 30.0), (-30.0, 30.0)]
    live = LiveMap(str(survey['base'] / 'region'), SIM_CAMERA, LiveMapConfig(refine=False, region_margin_m=50.0),
                   origin=THESIS_ORIGIN, region=square)
    assert live.add_image(survey['good'][0]).accepted
    outcome = live.add_image(str(survey['bad'] / 'uav9-2.jpeg'))      # 11 km north
    assert not outcome.accepted and 'outside the region' in outcome.reason
    far_square = [(x + 500.0, y) for x, y in square]
    live = LiveMap(str(survey['base'] / 'region2'), SIM_CAMERA, LiveMapConfig(refine=False, region_margin_m=50.0),
                   origin=THESIS_ORIGIN, region=far_square)
    assert live.add_image(survey['good'][0]).reason.startswith('outside_region: ')


def test_limits_are_refused_up_front(survey):
    live = LiveMap(str(survey['base'] / 'limits'), SIM_CAMERA, LiveMapConfig(refine=False, max_images=2),
                   origin=THESIS_ORIGIN)
    assert [live.add_image(p).accepted for p in survey['good'][:3]] == [True, True, False]
    assert live.status()['images_skipped'] == {'too_many_images': 1}
    live = LiveMap(str(survey['base'] / 'tiles'), SIM_CAMERA,
                   LiveMapConfig(refine=False, max_mosaic_tiles=30, tile_px=64), origin=THESIS_ORIGIN)
    outcome = live.add_image(survey['good'][0])     # 38 x 29 m at 0.1 m: ~30 tiles of 64 x 64 px
    assert not outcome.accepted and outcome.reason.startswith('mosaic_full: ')
    assert live.status()['mosaic_memory_mib'] == 0
    live = LiveMap(str(survey['base'] / 'pixels'), SIM_CAMERA, LiveMapConfig(refine=False, max_image_pixels=1000),
                   origin=THESIS_ORIGIN)
    assert live.add_image(survey['good'][0]).reason.startswith('too_large: ')


def test_without_an_origin_the_first_image_sets_it(survey):
    live = LiveMap(str(survey['base'] / 'no_origin'), SIM_CAMERA, LiveMapConfig(refine=False))
    assert live.add_image(survey['good'][0]).accepted
    tag = read_geotag(open(survey['good'][0], 'rb').read())
    lat, lon, alt = live.status()['origin']
    assert (lat, lon) == (tag.latitude, tag.longitude) and alt == pytest.approx(tag.altitude_msl - 30.0)
