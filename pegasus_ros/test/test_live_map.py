"""The live mosaic on a small simulated survey with noisy GPS, fed at a mission's pace: georeferenced against
the scene's truth, better than the GPS alone once aligned to the neighbours, and bounded."""
import os

import numpy as np
import pytest
from live_map_helpers import SIM_CAMERA, feed, placement_errors

from pegasus_ros.live_map.config import LiveMapConfig
from pegasus_ros.live_map.engine import LiveMap
from pegasus_testing.survey_sim import orthophoto_errors, simulate_survey
from pegasus_uav_ros.geodesy import EnuFrame
from pegasus_uav_ros.sim.frames import THESIS_ORIGIN, world_frame
from pegasus_uav_ros.sim.scene import scene_from_config

CENTRE = (35.0, -30.0)


@pytest.fixture(scope='module')
def survey(tmp_path_factory):
    """12 images of two drones (4 x 3 grid over 30 x 24 m at 30/32 m), GPS noise 2 m horizontal, 2 m vertical."""
    base = tmp_path_factory.mktemp('live')
    image_dir = str(base / 'images')
    truth = simulate_survey(image_dir, SIM_CAMERA, drones=2, columns=4, rows=3, width=30.0, length=24.0,
                            height=30.0, centre=CENTRE, gps_horizontal_std=2.0, gps_vertical_std=2.0, seed=4)
    paths = [os.path.join(image_dir, t['name']) for t in truth]
    return {'base': base, 'truth': truth, 'paths': paths}


@pytest.fixture(scope='module')
def aligned(survey):
    out = str(survey['base'] / 'aligned')
    live = LiveMap(out, SIM_CAMERA, LiveMapConfig(refine=False), origin=THESIS_ORIGIN,
                   viewpoints=[(t['position'][0], t['position'][1]) for t in survey['truth']] + [(300.0, 300.0)])
    outcomes = feed(live, survey['paths'], interval=0.3)
    live.adjust_mosaic()
    return live, outcomes


@pytest.fixture(scope='module')
def gps_only(survey):
    live = LiveMap(str(survey['base'] / 'gps_only'), SIM_CAMERA, LiveMapConfig(align=False, refine=False),
                   origin=THESIS_ORIGIN)
    for path in survey['paths']:
        assert live.add_image(path).accepted
    live.write_mosaic()
    return live


def test_every_image_is_in_the_mosaic_and_the_file_is_written(aligned):
    live, outcomes = aligned
    assert [o.accepted for o in outcomes] == [True] * 12
    status = live.status()
    assert status['images_received'] == status['images_accepted'] == 12 and status['images_skipped'] == {}
    assert status['images_aligned'] >= 10              # all but the first found overlapping neighbours
    assert status['mosaic_path'] == os.path.join(live.out_dir, 'mosaic.tif') and status['mosaic_updates'] >= 2
    assert all(row['shown'] is not None and row['shown'] >= row['drawn'] >= row['received']
               for row in live.timeline())
    assert not [n for n in os.listdir(live.out_dir) if n.startswith('.')]     # no temporary left behind


def test_mosaic_geotiff_is_georeferenced_against_the_scene_truth(aligned):
    rasterio = pytest.importorskip('rasterio')
    live, _ = aligned
    with rasterio.open(live.mosaic_path) as src:
        assert src.crs.to_epsg() == 32647 and src.count == 4
        assert src.transform.a == pytest.approx(0.1) and src.transform.e == pytest.approx(-0.1)
    world = world_frame(*THESIS_ORIGIN)
    frame = EnuFrame(*THESIS_ORIGIN)
    bounds = (CENTRE[0] - 15.0, CENTRE[1] - 12.0, CENTRE[0] + 15.0, CENTRE[1] + 12.0)
    errors = orthophoto_errors(live.out_dir, scene_from_config({}), world, frame, bounds, count=20,
                               name='mosaic.tif')
    assert errors['matched'] >= 15, errors
    assert errors['median_m'] < 0.5, errors


def test_alignment_to_the_neighbours_beats_the_gps_alone(aligned, gps_only, survey):
    aligned_errors = placement_errors(aligned[0], survey['truth'])
    gps_errors = placement_errors(gps_only, survey['truth'])
    assert len(aligned_errors) == len(gps_errors) == 12 * 25
    assert np.median(gps_errors) > 1.0                  # 2 m GPS noise, 2 degree heading noise
    assert np.median(aligned_errors) < 0.5 * np.median(gps_errors)
    assert np.median(aligned_errors) < 0.6


def test_coverage_marks_the_planned_viewpoints(aligned):
    live, _ = aligned
    coverage = live.coverage()
    assert [c['index'] for c in coverage] == list(range(13))
    assert all(c['status'] == 'imaged' for c in coverage[:12])    # in the mosaic, no structure from motion yet
    assert coverage[12] == {'index': 12, 'x': 300.0, 'y': 300.0, 'status': 'uncovered'}


def test_snapshot_for_display_is_in_pegasus_map(aligned):
    live, _ = aligned
    snapshot = live.mosaic_snapshot()
    x0, y0, x1, y1 = snapshot['bounds_map']
    rows, cols = snapshot['alpha'].shape
    assert snapshot['bgr'].shape == (rows, cols, 3)
    assert (x1 - x0) == pytest.approx(cols * 0.1) and (y1 - y0) == pytest.approx(rows * 0.1)
    # the flown area (30 x 24 m of camera positions, 38 x 29 m footprints) lies inside
    assert x0 < CENTRE[0] - 30 and x1 > CENTRE[0] + 30 and y0 < CENTRE[1] - 25 and y1 > CENTRE[1] + 25
    assert 0.3 < (snapshot['alpha'] > 0).mean() <= 1.0
    assert live.status()['mosaic_memory_mib'] <= LiveMapConfig().max_mosaic_tiles
