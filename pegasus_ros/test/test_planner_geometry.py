"""Polygon validation and the thesis' viewpoint grid (no roscore)."""
import math
import random

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from pegasus_ros.planning import PlanningError, generate_viewpoints, points_inside, validate_polygon
from pegasus_ros.planning.geometry import segments_conflict


def square(w, h):
    return [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]


L_SHAPE = [(0, 0), (60, 0), (60, 20), (20, 20), (20, 60), (0, 60)]


def random_star_polygon(rng, n):
    """A simple polygon, usually concave: random radii at sorted random angles."""
    angles = sorted(rng.uniform(0, 2 * math.pi) for _ in range(n))
    return [(50 + r * math.cos(a), 50 + r * math.sin(a))
            for a, r in zip(angles, (rng.uniform(5, 50) for _ in range(n)))]


@pytest.mark.parametrize('seed', range(12))
def test_ray_test_agrees_with_shapely_on_random_concave_polygons(seed):
    rng = random.Random(seed)
    polygon = random_star_polygon(rng, rng.randint(5, 14))
    shape = Polygon(polygon)
    assert shape.is_valid
    points = [(rng.uniform(-5, 105), rng.uniform(-5, 105)) for _ in range(600)]
    away = [p for p in points if shape.exterior.distance(Point(p)) > 1e-6]
    assert len(away) > 500
    ours = points_inside(polygon, away)
    theirs = np.array([shape.contains(Point(p)) for p in away])
    assert ours.any() and (~ours).any()
    assert np.array_equal(ours, theirs)


def test_ray_test_agrees_with_shapely_on_a_comb_and_an_l_shape():
    comb = [(0, 0), (70, 0), (70, 50), (60, 50), (60, 10), (50, 10), (50, 50), (40, 50), (40, 10), (30, 10),
            (30, 50), (20, 50), (20, 10), (10, 10), (10, 50), (0, 50)]
    for polygon in (comb, L_SHAPE):
        shape = Polygon(polygon)
        xs, ys = np.meshgrid(np.arange(-2.5, 75, 1.7), np.arange(-2.5, 65, 1.3))
        points = [p for p in zip(xs.ravel(), ys.ravel()) if shape.exterior.distance(Point(p)) > 1e-6]
        assert np.array_equal(points_inside(polygon, points), [shape.contains(Point(p)) for p in points])


def test_grid_follows_the_thesis_formulas_and_order():
    grid = generate_viewpoints(square(50, 50), 10)
    assert grid.shape == (5, 5) and grid.origin == (0.0, 0.0)
    assert len(grid.viewpoints) == 25
    # k = j * i_max + i: row by row from the bottom
    assert grid.viewpoint_cells[:6] == [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0), (0, 1)]
    assert grid.viewpoints[0] == (5.0, 5.0) and grid.viewpoints[-1] == (45.0, 45.0)


def test_centres_on_right_and_top_edges_count_as_inside_like_the_original():
    grid = generate_viewpoints(square(35, 40), 10)
    assert grid.shape == (4, 4) and len(grid.viewpoints) == 16  # x = 35 lies on the right edge
    assert (35.0, 35.0) in grid.viewpoints
    assert len(generate_viewpoints(square(50, 55), 10).viewpoints) == 30  # y = 55 lies on the top edge
    # left and bottom edges: outside
    shifted = [(x + 5, y + 5) for x, y in square(30, 30)]
    assert points_inside(shifted, [(5.0, 20.0), (20.0, 5.0)]).tolist() == [False, False]
    assert points_inside(shifted, [(35.0, 20.0), (20.0, 35.0)]).tolist() == [True, True]


def test_concave_region_keeps_only_cells_inside():
    grid = generate_viewpoints(L_SHAPE, 10)
    assert grid.shape == (6, 6)
    assert len(grid.viewpoints) == 6 * 2 + 4 * 2  # bottom strip + left strip
    assert (45.0, 45.0) not in grid.viewpoints and (15.0, 45.0) in grid.viewpoints


def test_grid_larger_than_max_cells_is_refused():
    with pytest.raises(PlanningError, match='max_cells'):
        generate_viewpoints(square(1000, 1000), 10, max_cells=2000)
    assert len(generate_viewpoints(square(400, 500), 10, max_cells=2000).viewpoints) == 2000


@pytest.mark.parametrize('size', [0, -5, float('nan'), float('inf')])
def test_bad_grid_size_is_refused(size):
    with pytest.raises(PlanningError, match='grid size'):
        generate_viewpoints(square(50, 50), size)


def test_validate_polygon_cleans_closing_and_repeated_vertices():
    assert validate_polygon([(0, 0), (0, 0), (10, 0), (10, 10), (0, 0)]) == [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)]


@pytest.mark.parametrize('points, reason', [
    ([(0, 0), (10, 0)], 'distinct vertices'),
    ([(0, 0), (10, 0), (10, 0), (0, 0)], 'distinct vertices'),
    ([(0, 0), (10, 0), (20, 0)], 'zero area'),
    ([(0, 0), (10, 10), (10, 0), (0, 10)], 'self-intersecting'),
    ([(0, 0), (10, 0), (10, 10), (5, -5), (0, 10)], 'self-intersecting'),
    ([(0, 0), (10, 0), (10, 10), (10, 0), (0, 10)], 'self-intersecting'),
    ([(0, 0), (float('nan'), 0), (10, 10)], 'non-finite'),
    ([(0, 0), (10, float('inf')), (10, 10)], 'non-finite'),
    ([(0, 0), ('a', 0), (10, 10)], 'pairs of numbers'),
    ([(0, 0), (1,), (10, 10)], 'pairs of numbers'),
])
def test_invalid_polygons_are_refused_with_the_reason(points, reason):
    with pytest.raises(PlanningError, match=reason):
        validate_polygon(points)


def test_segment_conflicts():
    # the two diagonals of one unit square cross
    assert segments_conflict((0, 0), (1, 1), (1, 0), (0, 1))
    # a swap and a collision
    assert segments_conflict((0, 0), (1, 0), (1, 0), (0, 0))
    assert segments_conflict((0, 0), (1, 0), (2, 0), (1, 0))
    # following into the cell another agent leaves is allowed, so are parallel moves
    assert not segments_conflict((0, 0), (1, 0), (1, 0), (2, 0))
    assert not segments_conflict((0, 0), (1, 1), (1, 0), (2, 1))
    # flying through a hovering agent is a conflict
    assert segments_conflict((0, 0), (2, 0), (1, 0), (1, 0))
    assert not segments_conflict((0, 0), (1, 0), (0, 1), (0, 1))
