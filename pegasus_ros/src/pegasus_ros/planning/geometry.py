"""Polygon validation and the thesis' viewpoint grid (section 3.3.2, "Viewpoint Generation").

The bounding box of the polygon is divided into square cells of size c starting at (x_min, y_min);
i_max = ceil((x_max - x_min) / c), j_max = ceil((y_max - y_min) / c). A ray from each cell centre to
x_max + 1 is intersected with every edge of the polygon; an odd count means the centre (and the cell) is inside.

Degenerate cases are resolved as the original implementation resolves them: an edge counts when
``min(y1, y2) < y <= max(y1, y2)`` and it meets the ray at ``x >= centre x``. So a centre lying exactly on a right
or top edge counts as inside and one on a left or bottom edge as outside (35 x 40 m with 10 m cells gives 16
viewpoints, 50 x 55 m gives 30), and a ray through a vertex counts once.
"""
import math

import numpy as np
from shapely.geometry import LinearRing, Polygon


class PlanningError(ValueError):
    """Invalid planner input; the message says why."""


def validate_polygon(points):
    """The polygon as a list of (x, y) floats, with repeated and closing vertices removed.

    Raises :class:`PlanningError` for non-numeric or non-finite coordinates, fewer than 3 distinct vertices,
    zero area, or a self-intersecting outline.
    """
    try:
        raw = [(float(p[0]), float(p[1])) for p in points]
    except (TypeError, ValueError, IndexError, KeyError):
        raise PlanningError('polygon vertices must be pairs of numbers (x, y)')
    for x, y in raw:
        if not (math.isfinite(x) and math.isfinite(y)):
            raise PlanningError('polygon has a non-finite coordinate (%r, %r)' % (x, y))
    vertices = []
    for p in raw:
        if not vertices or p != vertices[-1]:
            vertices.append(p)
    while len(vertices) > 1 and vertices[0] == vertices[-1]:
        vertices.pop()
    if len(set(vertices)) < 3:
        raise PlanningError('polygon has %d distinct vertices, needs at least 3' % len(set(vertices)))
    xs = [p[0] for p in vertices]
    ys = [p[1] for p in vertices]
    extent = max(max(xs) - min(xs), max(ys) - min(ys))
    x0, y0 = vertices[0]
    spread = max(abs((x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0))
                 for (x1, y1), (x2, y2) in zip(vertices[1:], vertices[2:])) if len(vertices) > 2 else 0.0
    if not spread > 1e-9 * extent * extent:
        raise PlanningError('polygon has zero area (its vertices are collinear)')
    if len(set(vertices)) != len(vertices) or not LinearRing(vertices).is_simple:
        raise PlanningError('polygon is self-intersecting (its edges cross or touch)')
    if not Polygon(vertices).area > 1e-9 * extent * extent:
        raise PlanningError('polygon has zero area')
    return vertices


class Grid(object):
    """The cells of the bounding box of a polygon and which of them are viewpoints.

    Cell (i, j) has its bottom-left corner at (x_min + i c, y_min + j c) and its centre c/2 further;
    ``inside[i, j]`` is the ray test's verdict. Viewpoints are numbered in the thesis' order k = j i_max + i
    (row by row from the bottom); ``viewpoint_cells[n]`` is the (i, j) of viewpoint n and ``viewpoints[n]``
    its centre (x, y).
    """

    def __init__(self, polygon, cell_size, origin, shape, inside):
        self.polygon = list(polygon)
        self.cell_size = float(cell_size)
        self.origin = (float(origin[0]), float(origin[1]))
        self.shape = (int(shape[0]), int(shape[1]))
        self.inside = np.asarray(inside, dtype=bool).reshape(self.shape)
        js, is_ = np.nonzero(self.inside.T)  # row-major over j then i: the thesis' k order
        self.viewpoint_cells = [(int(i), int(j)) for i, j in zip(is_, js)]
        self.viewpoints = [self.centre(i, j) for i, j in self.viewpoint_cells]
        self.index_of = {cell: n for n, cell in enumerate(self.viewpoint_cells)}

    @property
    def num_cells(self):
        return self.shape[0] * self.shape[1]

    def centre(self, i, j):
        return (self.origin[0] + (i + 0.5) * self.cell_size, self.origin[1] + (j + 0.5) * self.cell_size)

    def centres(self):
        """Array (i_max, j_max, 2) of every cell centre."""
        i = np.arange(self.shape[0])[:, None]
        j = np.arange(self.shape[1])[None, :]
        x = self.origin[0] + (i + 0.5) * self.cell_size + 0.0 * j
        y = self.origin[1] + (j + 0.5) * self.cell_size + 0.0 * i
        return np.stack([x, y], axis=-1)

    def cell_of(self, x, y):
        """(i, j) of the cell containing (x, y), which may lie outside the grid."""
        return (int(math.floor((x - self.origin[0]) / self.cell_size)),
                int(math.floor((y - self.origin[1]) / self.cell_size)))

    def contains_cell(self, i, j):
        return 0 <= i < self.shape[0] and 0 <= j < self.shape[1]


def points_inside(polygon, points):
    """Even-odd ray test of each point against the polygon's edges (the thesis' test, vectorised).

    A ray from each point towards +x (to x_max + 1: beyond every edge) is intersected with every edge.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    poly = np.asarray(polygon, dtype=float)
    x1, y1 = poly[:, 0], poly[:, 1]
    x2, y2 = np.roll(x1, -1), np.roll(y1, -1)
    px, py = pts[:, 0:1], pts[:, 1:2]
    spans = (np.minimum(y1, y2) < py) & (py <= np.maximum(y1, y2))
    with np.errstate(divide='ignore', invalid='ignore'):
        t = (py - y1) / (y2 - y1)
        x_cross = x1 + t * (x2 - x1)
    x_cross = np.where(x1 == x2, x1, x_cross)  # vertical edges: exact
    crossings = np.count_nonzero(spans & (x_cross >= px), axis=1)
    return crossings % 2 == 1


def grid_shape(polygon, cell_size):
    """(origin, (i_max, j_max)) of the bounding-box grid of ``polygon`` for cells of ``cell_size``."""
    cell_size = float(cell_size)
    if not (math.isfinite(cell_size) and cell_size > 0):
        raise PlanningError('grid size must be a positive number of metres, got %r' % cell_size)
    xs = [p[0] for p in polygon]
    ys = [p[1] for p in polygon]
    x_min, x_max, y_min, y_max = min(xs), max(xs), min(ys), max(ys)
    # A tiny tolerance keeps 50 m / 10 m at 5 cells despite rounding in the inputs.
    i_max = max(1, int(math.ceil((x_max - x_min) / cell_size - 1e-9)))
    j_max = max(1, int(math.ceil((y_max - y_min) / cell_size - 1e-9)))
    return (x_min, y_min), (i_max, j_max)


def generate_viewpoints(polygon, grid_size, max_cells=None):
    """The thesis' viewpoint grid for ``polygon`` (validated first) with square cells of ``grid_size`` metres.

    Raises :class:`PlanningError` for an invalid polygon, a non-positive grid size, or a bounding-box grid of
    more than ``max_cells`` cells.
    """
    polygon = validate_polygon(polygon)
    origin, shape = grid_shape(polygon, grid_size)
    cells = shape[0] * shape[1]
    if max_cells is not None and cells > max_cells:
        raise PlanningError('the grid has %d x %d = %d cells, more than max_cells %d: use a larger grid_size'
                            % (shape[0], shape[1], cells, max_cells))
    grid = Grid(polygon, grid_size, origin, shape, np.zeros(shape, dtype=bool))
    centres = grid.centres().reshape(-1, 2)
    inside = points_inside(polygon, centres).reshape(shape)
    return Grid(polygon, grid_size, origin, shape, inside)


def segments_conflict(p1, q1, p2, q2, eps=1e-9):
    """True if two simultaneous straight moves p1->q1 and p2->q2 cross, overlap, or pass through the other.

    Touching only where one move ends and the other starts (one drone following another into the cell it
    leaves) is not a conflict; equal end points (a collision) and swaps are reported by the caller's own checks
    but also count here.
    """
    p1, q1, p2, q2 = (np.asarray(v, dtype=float)[:2] for v in (p1, q1, p2, q2))

    def orient(a, b, c):
        value = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        return 0 if abs(value) <= eps else (1 if value > 0 else -1)

    def on_segment(a, b, c):  # c on the closed segment a-b, given collinear
        return (min(a[0], b[0]) - eps <= c[0] <= max(a[0], b[0]) + eps and
                min(a[1], b[1]) - eps <= c[1] <= max(a[1], b[1]) + eps)

    def same(a, b):
        return abs(a[0] - b[0]) <= eps and abs(a[1] - b[1]) <= eps

    if same(q1, q2):
        return True
    if same(p1, q2) and same(q1, p2):
        return True
    o1, o2, o3, o4 = orient(p1, q1, p2), orient(p1, q1, q2), orient(p2, q2, p1), orient(p2, q2, q1)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True  # proper crossing of the interiors
    # Touching or collinear cases: collect every shared point candidate among the end points.
    touches = []
    for point, a, b, o in ((p2, p1, q1, o1), (q2, p1, q1, o2), (p1, p2, q2, o3), (q1, p2, q2, o4)):
        if o == 0 and on_segment(a, b, point):
            touches.append(point)
    if not touches:
        return False
    # Allowed: the only contact is q1 == p2 or q2 == p1 (following), with no collinear overlap of length > 0.
    for point in touches:
        follow = (same(point, q1) and same(point, p2)) or (same(point, q2) and same(point, p1))
        if not follow:
            return True
    collinear = o1 == 0 and o2 == 0
    if collinear:
        d1 = np.asarray(q1) - np.asarray(p1)
        d2 = np.asarray(q2) - np.asarray(p2)
        if np.dot(d1, d1) > eps and np.dot(d2, d2) > eps:
            # both moving along one line and touching at a follow point: overlap only if they go opposite ways
            return float(np.dot(d1, d2)) < 0
    return False
