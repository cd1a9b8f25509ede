"""The pieces of the live mosaic without images: the ground projection of a nadir camera, the tiled canvas, and
the alignment's least squares (known corrections recovered, the block's scale held, wrong ties dropped)."""
import numpy as np
import pytest

from pegasus_ros.live_map import align, mosaic
from pegasus_ros.mapping.images import Intrinsics

CAMERA = Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480, (), 'test')


def test_ground_homography_of_a_nadir_camera():
    # heading 90 (east): the image top points east, its right edge south; 30 m up -> 6 cm per pixel
    H = mosaic.ground_homography(CAMERA, (10.0, 20.0, 30.0), mosaic.nadir_rotation(90.0))
    centre, top, right = mosaic.apply_homography(H, [(319.5, 239.5), (319.5, 0.0), (639.0, 239.5)])
    assert centre == pytest.approx([10.0, 20.0])
    assert top - centre == pytest.approx([239.5 * 0.06, 0.0])
    assert right - centre == pytest.approx([0.0, -319.5 * 0.06])
    assert mosaic.ground_homography(CAMERA, (0.0, 0.0, 0.5), mosaic.nadir_rotation(0.0)) is None


def test_canvas_grows_by_tiles_and_refuses_beyond_its_bounds():
    canvas = mosaic.TiledCanvas(np.array([[1.0, 0, 500000.0], [0, 1.0, 1500000.0]]), 500000.0, 1500000.0, 0.1,
                                tile=64, max_tiles=200)
    H = mosaic.ground_homography(CAMERA, (0.0, 0.0, 10.0), mosaic.nadir_rotation(0.0))   # 12.8 x 9.6 m
    image = np.full((480, 640, 3), 200, np.uint8)
    canvas.draw(image, mosaic.blend_weights(CAMERA), H)
    assert 4 <= len(canvas.tiles) <= 9               # 128 x 96 pixels on tiles of 64
    grid, bgr, covered = canvas.compose()
    assert grid.gsd == 0.1 and abs(covered.sum() * 0.01 - 12.8 * 9.6) < 3.0
    assert np.all(bgr[covered] == 200)
    assert canvas.covered_at(500000.0, 1500000.0) and not canvas.covered_at(500020.0, 1500000.0)
    far = mosaic.ground_homography(CAMERA, (100.0, 0.0, 10.0), mosaic.nadir_rotation(0.0))
    small = mosaic.TiledCanvas(canvas.utm_from_enu[:2], canvas.e0, canvas.n0, 0.1, tile=64, max_tiles=len(canvas.tiles))
    small.draw(image, mosaic.blend_weights(CAMERA), H)
    with pytest.raises(mosaic.MosaicFull):
        small.draw(image, mosaic.blend_weights(CAMERA), far)


def synthetic_block(seed=0, n=9, wrong=False):
    """A 3 x 3 block of footprints 10 m apart with known corrections; ties are the same ground points seen by
    neighbours, with 5 cm noise."""
    rng = np.random.default_rng(seed)
    centres = np.array([(10.0 * (k % 3), 10.0 * (k // 3)) for k in range(n)])
    truth = np.column_stack([1 + rng.normal(0, 0.03, n), rng.normal(0, 0.02, n), rng.normal(0, 2.0, (n, 2))])
    truth[:, 0] -= truth[:, 0].mean() - 1.0          # the block's mean scale is the GPS heights'
    ties = []
    for i in range(n):
        for j in range(i + 1, n):
            if np.linalg.norm(centres[i] - centres[j]) > 15:
                continue
            ground = (centres[i] + centres[j]) / 2 + rng.uniform(-4, 4, (30, 2))
            # the GPS-projected points: the true ground point seen through the inverse correction
            gi = mosaic.apply_homography(np.linalg.inv(align.similarity_matrix(truth[i], centres[i])), ground)
            gj = mosaic.apply_homography(np.linalg.inv(align.similarity_matrix(truth[j], centres[j])), ground)
            gi += rng.normal(0, 0.05, gi.shape)
            if wrong and (i, j) == (0, 1):
                gj = gj[::-1].copy()                       # wrong matches
            ties.append((i, j, gi, gj))
    return centres, truth, ties


def placement(params, centres, truth, ties):
    errors = []
    for i, _, gi, _ in ties:
        errors.extend(np.linalg.norm(mosaic.apply_homography(align.similarity_matrix(params[i], centres[i]), gi)
                                     - mosaic.apply_homography(align.similarity_matrix(truth[i], centres[i]), gi),
                                     axis=1))
    return np.median(errors)


def test_solve_all_recovers_the_relative_corrections():
    centres, truth, ties = synthetic_block()
    params = align.solve_all(centres, ties, gps_sigma=2.0)
    misfit = [np.linalg.norm(mosaic.apply_homography(align.similarity_matrix(params[i], centres[i]), gi)
                             - mosaic.apply_homography(align.similarity_matrix(params[j], centres[j]), gj), axis=1)
              for i, j, gi, gj in ties]
    assert np.median(np.concatenate(misfit)) < 0.1           # the images agree with each other
    assert np.mean(params[:, 0]) == pytest.approx(1.0, abs=1e-3)   # no shrinking of the block
    assert params[:, 0] == pytest.approx(truth[:, 0], abs=0.01)
    # the block's absolute shift is the mean of the GPS errors: better than any single GPS
    identity = np.tile(align.IDENTITY, (len(centres), 1))
    assert placement(params, centres, truth, ties) < 0.5 * placement(identity, centres, truth, ties)


def test_wrong_ties_are_dropped():
    centres, truth, ties = synthetic_block(wrong=True)
    robust = align.solve_all(centres, ties, gps_sigma=2.0)
    clean = align.solve_all(centres, [t for t in ties if t[:2] != (0, 1)], gps_sigma=2.0)
    assert robust == pytest.approx(clean, abs=0.05)


def test_solve_one_places_a_new_image_onto_its_fixed_neighbour():
    centre = np.array([5.0, 5.0])
    own = np.random.default_rng(1).uniform(0, 10, (40, 2))
    target = own + [1.5, -0.7]
    params = align.solve_one(centre, [(own, target)], gps_sigma=2.0, tie_sigma=0.1)
    assert params == pytest.approx([1.0, 0.0, 1.5, -0.7], abs=0.02)
