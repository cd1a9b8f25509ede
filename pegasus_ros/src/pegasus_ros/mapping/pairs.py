"""Which images to match: pairs that are near each other by GPS (numpy only).

Matching every pair costs n^2 and matches images that cannot overlap; a survey's images overlap only with
their neighbours. Each image is paired with its ``neighbours`` nearest images (horizontal GPS distance) that
lie within ``max_distance`` metres; the result is symmetric (a pair chosen by either image is kept once).
"""
import numpy as np


def median_spacing(positions):
    """The median distance from each position (N, 2 or 3; horizontal part used) to its nearest other one."""
    xy = np.asarray(positions, float)[:, :2]
    if len(xy) < 2:
        return 0.0
    d = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    return float(np.median(d.min(axis=1)))


def gps_near_pairs(positions, neighbours=15, max_distance=None, spacing_factor=5.0):
    """Sorted list of index pairs (i < j).

    ``max_distance`` (m) defaults to ``spacing_factor`` times the median nearest-neighbour spacing, so images of
    a sparse survey still find their neighbours and those of a dense one are not matched across the field."""
    xy = np.asarray(positions, float)[:, :2]
    n = len(xy)
    if n < 2:
        return []
    if max_distance is None:
        max_distance = spacing_factor * max(median_spacing(xy), 1e-6)
    d = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    chosen = set()
    for i in range(n):
        order = np.argsort(d[i], kind='stable')[:max(0, int(neighbours))]
        for j in order:
            if d[i, j] <= max_distance:
                chosen.add((min(i, int(j)), max(i, int(j))))
    return sorted(chosen)
