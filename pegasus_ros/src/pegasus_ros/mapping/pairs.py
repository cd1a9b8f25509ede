"""Which images to match: pairs that are near each other by GPS (numpy only).

Matching every pair costs n^2 and matches images that cannot overlap; a survey's images overlap only with
their neighbours. Each image is paired with its ``neighbours`` nearest images (horizontal GPS distance), only
those within ``max_distance`` metres if given; the result is symmetric (a pair chosen by either image is kept
once). There is no default distance: the spacing of viewpoints says nothing reliable about the footprint (a
folder of two missions over the same grid has a twin for every viewpoint, a few decimetres away).
"""
import numpy as np


def gps_near_pairs(positions, neighbours=15, max_distance=None):
    """Sorted list of index pairs (i < j) of each image and its ``neighbours`` nearest (within
    ``max_distance`` metres when given)."""
    xy = np.asarray(positions, float)[:, :2]
    n = len(xy)
    if n < 2:
        return []
    if max_distance is None:
        max_distance = np.inf
    d = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    chosen = set()
    for i in range(n):
        order = np.argsort(d[i], kind='stable')[:max(0, int(neighbours))]
        for j in order:
            if d[i, j] <= max_distance:
                chosen.add((min(i, int(j)), max(i, int(j))))
    return sorted(chosen)
