"""The levelled robust similarity that georeferences a reconstruction, and the choice of image pairs."""
import math

import numpy as np
import pytest

from pegasus_ros.mapping import alignment
from pegasus_ros.mapping.pairs import gps_near_pairs


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def survey_centres(rng, n=30, height=30.0):
    """Camera centres of a survey (ENU, m): a grid at nearly constant height."""
    xs, ys = np.meshgrid(np.linspace(-25, 25, 6), np.linspace(-25, 25, 5))
    z = height + 2.0 * (np.arange(xs.size) % 3)
    return np.column_stack([xs.ravel(), ys.ravel(), z])[:n]


def to_model(true_enu, rng):
    """The same centres in an arbitrary SfM frame: unknown scale, rotation and shift."""
    R = random_rotation(rng)
    scale = 0.137
    shift = rng.normal(size=3) * 5
    return (true_enu - shift) @ R * scale, R, scale, shift


def test_rotation_between_takes_a_onto_b():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        R = alignment.rotation_between(a, b)
        assert np.allclose(R @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), atol=1e-9)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(R), 1.0)
    R = alignment.rotation_between([0, 0, 1], [0, 0, -1])
    assert np.allclose(R @ [0, 0, 1], [0, 0, -1]) and np.isclose(np.linalg.det(R), 1.0)


def test_exact_positions_and_up_give_the_true_transform_back():
    rng = np.random.default_rng(1)
    true = survey_centres(rng)
    model, R, scale, shift = to_model(true, rng)
    up_model = R.T @ [0.0, 0.0, 1.0]        # model coordinates = R^T (world - shift) * scale
    fit = alignment.levelled_similarity(model, true, up_model, threshold=1.0)
    assert np.allclose(fit.transform.apply(model), true, atol=1e-6)
    assert fit.transform.scale == pytest.approx(1.0 / scale, rel=1e-9)
    assert fit.inliers.all()


def test_noisy_gps_heights_do_not_tilt_the_levelled_model():
    """A free 7-parameter fit to noisy GPS tilts the model; the levelled fit keeps up up."""
    rng = np.random.default_rng(7)
    true = survey_centres(rng)
    model, R, scale, shift = to_model(true, rng)
    up_model = R.T @ [0.0, 0.0, 1.0]
    gps = true + rng.normal(size=true.shape) * [1.0, 1.0, 1.5]
    fit = alignment.levelled_similarity(model, gps, up_model, threshold=4.0)
    up_world = fit.transform.apply_direction(up_model)[0]
    assert math.degrees(math.acos(up_world[2] / np.linalg.norm(up_world))) < 1e-6
    aligned = fit.transform.apply(model)
    error = np.sqrt(np.mean(np.sum((aligned - true) ** 2, axis=1)))
    gps_error = np.sqrt(np.mean(np.sum((gps - true) ** 2, axis=1)))
    assert error < 0.35 * gps_error
    # the free fit (Umeyama in 3-D) on the same data is tilted
    mu_m, mu_g = model.mean(0), gps.mean(0)
    u, _, vt = np.linalg.svd((gps - mu_g).T @ (model - mu_m))
    free = u @ np.diag([1, 1, np.sign(np.linalg.det(u @ vt))]) @ vt
    free_up = free @ up_model
    assert math.degrees(math.acos(free_up[2] / np.linalg.norm(free_up))) > 0.3


def test_gps_outliers_are_rejected():
    rng = np.random.default_rng(11)
    true = survey_centres(rng)
    model, R, scale, shift = to_model(true, rng)
    gps = true + rng.normal(size=true.shape) * 0.3
    gps[4] += [25.0, -10.0, 0.0]
    gps[17] += [-15.0, 30.0, 40.0]
    fit = alignment.levelled_similarity(model, gps, R.T @ [0.0, 0.0, 1.0], threshold=3.0)
    assert not fit.inliers[4] and not fit.inliers[17]
    assert fit.inliers.sum() == len(true) - 2
    aligned = fit.transform.apply(model)
    assert np.max(np.linalg.norm(aligned - true, axis=1)) < 0.5
    assert fit.summary()['rms_horizontal_m'] < 0.6


def test_ground_plane_gives_up_among_roof_points():
    rng = np.random.default_rng(5)
    ground = np.column_stack([rng.uniform(-40, 40, 3000), rng.uniform(-40, 40, 3000), rng.normal(0, 0.05, 3000)])
    roofs = np.column_stack([rng.uniform(0, 10, 600), rng.uniform(0, 10, 600), np.full(600, 8.0)])
    walls = np.column_stack([np.full(300, 10.0), rng.uniform(0, 10, 300), rng.uniform(0, 8, 300)])
    points = np.vstack([ground, roofs, walls])
    tilt = alignment.rotation_between([0, 0, 1], [0.1, -0.05, 1.0])
    cameras = np.array([[0.0, 0.0, 30.0], [10.0, 5.0, 31.0]])
    up, inliers = alignment.up_from_ground(points @ tilt.T, cameras @ tilt.T, threshold=0.3)
    expected = tilt @ [0.0, 0.0, 1.0]
    assert math.degrees(math.acos(np.clip(up @ expected, -1, 1))) < 0.2
    assert inliers[:3000].mean() > 0.95 and inliers[3000:3600].mean() < 0.05
    # pointing towards the cameras even if the plane's normal came out downwards
    up2, _ = alignment.up_from_ground(points @ tilt.T, cameras @ tilt.T, threshold=0.3, seed=99)
    assert up2 @ expected > 0.99


def test_viewing_directions_give_up_for_nadir_cameras():
    rng = np.random.default_rng(2)
    down = np.array([0.0, 0.0, -1.0]) + rng.normal(0, 0.02, (30, 3))
    down /= np.linalg.norm(down, axis=1, keepdims=True)
    up = alignment.up_from_viewing_directions(down)
    assert up[2] > 0.999
    with pytest.raises(alignment.AlignmentError):
        alignment.up_from_viewing_directions([[1, 0, 0], [-1, 0, 0]])


def test_bad_correspondences_raise():
    with pytest.raises(alignment.AlignmentError):
        alignment.levelled_similarity(np.zeros((1, 3)), np.zeros((1, 3)), [0, 0, 1])
    with pytest.raises(alignment.AlignmentError):
        alignment.levelled_similarity(np.zeros((3, 3)), np.zeros((4, 3)), [0, 0, 1])
    with pytest.raises(alignment.AlignmentError):
        alignment.levelled_similarity(np.full((3, 3), np.nan), np.zeros((3, 3)), [0, 0, 1])
    with pytest.raises(alignment.AlignmentError):
        alignment.levelled_similarity(np.zeros((5, 3)), np.arange(15.0).reshape(5, 3), [0, 0, 1])


def test_composed_similarity():
    rng = np.random.default_rng(4)
    a = alignment.Similarity(2.0, random_rotation(rng), rng.normal(size=3))
    b = alignment.Similarity(0.5, random_rotation(rng), rng.normal(size=3))
    x = rng.normal(size=(10, 3))
    assert np.allclose(b.after(a).apply(x), b.apply(a.apply(x)))


def test_gps_near_pairs_keep_neighbours_only():
    xs, ys = np.meshgrid(np.arange(6) * 10.0, np.arange(5) * 12.0)
    positions = np.column_stack([xs.ravel(), ys.ravel()])
    pairs = gps_near_pairs(positions, neighbours=8)
    assert pairs == sorted(set(pairs)) and all(i < j for i, j in pairs)
    n = len(positions)
    assert len(pairs) < n * (n - 1) // 2
    capped = gps_near_pairs(positions, neighbours=8, max_distance=15.0)
    assert set(capped) < set(pairs)
    assert max(np.linalg.norm(positions[i] - positions[j]) for i, j in capped) <= 15.0
    # every image is paired with its nearest neighbours
    for i in range(n):
        nearest = np.argsort(np.linalg.norm(positions - positions[i], axis=1))[1:4]
        for j in nearest:
            assert (min(i, j), max(i, j)) in pairs
    far = gps_near_pairs(np.array([[0.0, 0.0], [5.0, 0.0], [500.0, 0.0]]), neighbours=5, max_distance=20.0)
    assert far == [(0, 1)]
    # a folder of two missions over the same grid: each viewpoint has a twin, and still its neighbours
    twins = np.vstack([positions, positions + 0.3])
    paired = gps_near_pairs(twins, neighbours=8)
    assert (0, n) in paired and (0, 1) in paired and (0, 6) in paired
    assert gps_near_pairs(np.zeros((1, 2))) == []
