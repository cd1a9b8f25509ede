"""Refining the mosaic beyond the GPS: image-to-image alignment on the ground plane (numpy, OpenCV, scipy).

Each image gets a correction ``S_i`` of its GPS projection, a similarity of the ground plane about the point
under its camera (``g -> c + [a -b; b a] (g - c) + t``: shift, rotation and scale absorb the GPS position,
heading, tilt and height errors). Overlapping images are matched by ORB features on downscaled copies, with a
RANSAC homography; the inlier pairs are tie points that must land on the same ground point. The corrections
minimise the tie-point misfit (``tie_sigma``) plus a prior pulling each image to its GPS projection
(``gps_sigma`` for the shift, ``shape_sigma`` for rotation and scale), with the block's mean scale held at the
GPS heights' (misfits in metres shrink with the whole block): a small linear least-squares problem.
Tied together, the images' independent GPS errors average out over the block, so the mosaic's
georeferencing is better than any single image's GPS, and the seams match.

- :func:`solve_one`: the new image's correction with its neighbours' fixed (quick, at every image);
- :func:`solve_all`: every correction at once (sparse least squares; the periodic re-adjustment).
"""
import cv2
import numpy as np

#: Ties kept per image pair (evenly spread over the inliers).
MAX_TIES_PER_PAIR = 40
#: Weight of the block's mean-scale condition in :func:`solve_all`.
GAUGE_WEIGHT = 1e4


class Features(object):
    """ORB keypoints (full-resolution pixels) and descriptors of one image."""

    def __init__(self, points, descriptors):
        self.points = points
        self.descriptors = descriptors


def extract_features(image_bgr, width_px=320, count=1500):
    """:class:`Features` of an image, found on a copy downscaled to ``width_px`` wide."""
    scale = min(1.0, float(width_px) / image_bgr.shape[1])
    small = cv2.resize(image_bgr, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA) if scale < 1 else image_bgr
    grey = cv2.cvtColor(small, cv2.COLOR_BGR2GRAY)
    orb = cv2.ORB_create(nfeatures=int(count), fastThreshold=10)
    keypoints, descriptors = orb.detectAndCompute(grey, None)
    if descriptors is None or len(keypoints) == 0:
        return Features(np.zeros((0, 2)), None)
    points = np.array([k.pt for k in keypoints], float)
    # downscaled pixel centres -> full-resolution pixel centres
    points = (points + 0.5) / scale - 0.5
    return Features(points, descriptors)


def match_pair(a, b, ransac_px=3.0, scale=0.5, min_inliers=25):
    """(points_a, points_b) of the RANSAC-homography inliers between two images' features (full-resolution
    pixels), or ``None`` when fewer than ``min_inliers`` agree. ``scale``: downscale factor of the features
    (the RANSAC threshold is in downscaled pixels)."""
    if a.descriptors is None or b.descriptors is None or len(a.points) < 8 or len(b.points) < 8:
        return None
    matcher = cv2.BFMatcher(cv2.NORM_HAMMING)
    pairs = matcher.knnMatch(a.descriptors, b.descriptors, k=2)
    good = [m[0] for m in pairs if len(m) == 2 and m[0].distance < 0.8 * m[1].distance]
    if len(good) < min_inliers:
        return None
    pa = a.points[[m.queryIdx for m in good]]
    pb = b.points[[m.trainIdx for m in good]]
    H, mask = cv2.findHomography(pa, pb, cv2.RANSAC, ransac_px / scale, maxIters=2000, confidence=0.995)
    if H is None or mask is None or int(mask.sum()) < min_inliers:
        return None
    keep = mask.ravel().astype(bool)
    pa, pb = pa[keep], pb[keep]
    if len(pa) > MAX_TIES_PER_PAIR:
        pick = np.linspace(0, len(pa) - 1, MAX_TIES_PER_PAIR).round().astype(int)
        pa, pb = pa[pick], pb[pick]
    return pa, pb


def similarity_matrix(params, centre):
    """3 x 3 matrix of the correction ``(a, b, tx, ty)`` about ``centre`` (x, y)."""
    a, b, tx, ty = params
    cx, cy = centre
    return np.array([[a, -b, cx - a * cx + b * cy + tx], [b, a, cy - b * cx - a * cy + ty], [0.0, 0.0, 1.0]])


def _design(g, centre):
    """Rows (2 per point) of S(g) = J @ (a, b, tx, ty) + centre for the points g (N, 2)."""
    d = np.asarray(g, float) - centre
    n = len(d)
    J = np.zeros((2 * n, 4))
    J[0::2, 0], J[0::2, 1], J[0::2, 2] = d[:, 0], -d[:, 1], 1.0
    J[1::2, 0], J[1::2, 1], J[1::2, 3] = d[:, 1], d[:, 0], 1.0
    return J


IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def _prior_rows(gps_sigma, shape_sigma):
    """(rows, rhs) of the prior (a, b, tx, ty) ~ (1, 0, 0, 0), whitened."""
    weights = np.array([1.0 / shape_sigma, 1.0 / shape_sigma, 1.0 / gps_sigma, 1.0 / gps_sigma])
    return np.diag(weights), weights * IDENTITY


def mosaic_apply(M, points):
    p = np.column_stack([np.asarray(points, float).reshape(-1, 2), np.ones(len(points))]) @ M.T
    return p[:, :2] / p[:, 2:3]


def _inliers(residuals, outlier_m):
    """Tie points to keep: residual below ``outlier_m`` and below 3 x the median."""
    limit = max(float(outlier_m), 3.0 * float(np.median(residuals))) if len(residuals) else outlier_m
    return residuals < limit


def solve_one(centre, ties, gps_sigma=2.0, shape_sigma=0.05, tie_sigma=0.1, outlier_m=0.5, rounds=3):
    """Parameters (a, b, tx, ty) of one image's correction. ``ties``: list of (g_own (N, 2) GPS-projected
    ground points of the image, target (N, 2) where the neighbours (already corrected) put them); tie points
    that disagree (wrong matches, relief) are dropped in up to ``rounds`` rounds."""
    centre = np.asarray(centre, float)
    own = np.vstack([np.asarray(t[0], float) for t in ties]) if ties else np.zeros((0, 2))
    target = np.vstack([np.asarray(t[1], float) for t in ties]) if ties else np.zeros((0, 2))
    keep = np.ones(len(own), bool)
    P, p = _prior_rows(gps_sigma, shape_sigma)
    solution = IDENTITY.copy()
    for _ in range(rounds):
        J = _design(own[keep], centre) / tie_sigma
        rhs = (target[keep] - centre).reshape(-1) / tie_sigma
        solution, _, _, _ = np.linalg.lstsq(np.vstack([P, J]), np.concatenate([p, rhs]), rcond=None)
        residuals = np.linalg.norm(mosaic_apply(similarity_matrix(solution, centre), own) - target, axis=1)
        refined = _inliers(residuals, outlier_m)
        if np.array_equal(refined, keep) or refined.sum() < 4:
            break
        keep = refined
    return solution


def solve_all(centres, ties, gps_sigma=2.0, shape_sigma=0.05, tie_sigma=0.1, outlier_m=0.5, rounds=3,
              initial=None):
    """(n, 4) parameters of every image's correction at once. ``centres``: (n, 2); ``ties``: list of
    (i, j, g_i (N, 2), g_j (N, 2)): GPS-projected ground points of the same features in images i and j.
    Tie points that disagree are dropped in up to ``rounds`` rounds, first those that disagree under the
    ``initial`` parameters (n, 4) when given (the images' current corrections)."""
    centres = np.asarray(centres, float).reshape(-1, 2)
    n = len(centres)
    keep = [np.ones(len(t[2]), bool) for t in ties]
    params = np.tile(IDENTITY, (n, 1)) if initial is None else np.asarray(initial, float).reshape(n, 4)
    for k in range(rounds + 1):
        if k > 0 or initial is not None:
            changed = _update_inliers(centres, ties, params, keep, outlier_m)
            if k > 0 and not changed:
                break
        params = _solve_all_once(centres, [(i, j, gi[m], gj[m]) for (i, j, gi, gj), m in zip(ties, keep)],
                                 gps_sigma, shape_sigma, tie_sigma)
    return params


def _update_inliers(centres, ties, params, keep, outlier_m):
    """Recompute the kept tie points under ``params`` (one limit for all: a pair of wrong matches is wrong
    as a whole); True if any changed."""
    residuals = []
    for i, j, gi, gj in ties:
        ri = mosaic_apply(similarity_matrix(params[i], centres[i]), gi)
        rj = mosaic_apply(similarity_matrix(params[j], centres[j]), gj)
        residuals.append(np.linalg.norm(ri - rj, axis=1))
    every = np.concatenate(residuals) if residuals else np.zeros(0)
    limit = max(float(outlier_m), 3.0 * float(np.median(every))) if len(every) else outlier_m
    changed = False
    for m, r in enumerate(residuals):
        refined = r < limit
        if refined.sum() < 4:
            refined[:] = False
        if not np.array_equal(refined, keep[m]):
            keep[m], changed = refined, True
    return changed


def _solve_all_once(centres, ties, gps_sigma, shape_sigma, tie_sigma):
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import lsqr
    n = len(centres)
    P, p = _prior_rows(gps_sigma, shape_sigma)
    data, row_ix, col_ix, rhs = [], [], [], []
    row = 0
    for i in range(n):
        for k in range(4):
            data.append(P[k, k])
            row_ix.append(row + k)
            col_ix.append(4 * i + k)
        rhs.extend(p)
        row += 4
    for i, j, gi, gj in ties:
        if len(gi) == 0:
            continue
        Ji = _design(gi, centres[i]) / tie_sigma
        Jj = _design(gj, centres[j]) / tie_sigma
        m = Ji.shape[0]
        rr = np.repeat(np.arange(row, row + m), 4)
        for J, base, sign in ((Ji, 4 * i, 1.0), (Jj, 4 * j, -1.0)):
            data.extend((sign * J).ravel())
            row_ix.extend(rr)
            col_ix.extend(np.tile(np.arange(base, base + 4), m))
        # S_i(g_i) - S_j(g_j) = 0  ->  Ji x_i - Jj x_j = c_j - c_i
        rhs.extend(np.tile(centres[j] - centres[i], m // 2) / tie_sigma)
        row += m
    # gauge: the block's mean scale is the GPS heights' (tie residuals in metres shrink with the whole block,
    # so without this row shrinking it would always look better)
    data.extend([GAUGE_WEIGHT / n] * n)
    row_ix.extend([row] * n)
    col_ix.extend(range(0, 4 * n, 4))
    rhs.append(GAUGE_WEIGHT)
    row += 1
    A = coo_matrix((data, (row_ix, col_ix)), shape=(row, 4 * n)).tocsr()
    x0 = np.tile(IDENTITY, n)
    result = lsqr(A, np.asarray(rhs) - A @ x0, atol=1e-10, btol=1e-10, iter_lim=2000)
    return (x0 + result[0]).reshape(n, 4)
