"""The live mosaic (numpy, OpenCV): each image projected onto the ground plane and blended into tiles.

- :func:`nadir_rotation` and :func:`ground_homography`: the camera of a geotagged image looking straight down,
  its top edge towards the heading (the drone's forward, as the image publisher tags it), and the homography
  taking its pixels onto the ground plane ``z = ground_z`` of the ENU frame about the map origin.
- :class:`TiledCanvas`: a north-up raster on the UTM grid of the origin's zone (so the written GeoTIFF needs no
  resampling), grown by square tiles as images arrive; each tile accumulates weighted colours and weights
  (the builder's centre-favouring weights, :meth:`orthophoto.PosedCamera.weights`); a bounded number of tiles.
"""
import math

import cv2
import numpy as np

from pegasus_ros.mapping import orthophoto


class MosaicFull(ValueError):
    """The image would grow the mosaic beyond its configured bounds."""


def nadir_rotation(heading_deg):
    """R_wc (camera axes as columns, ENU) of a nadir camera whose image top points to ``heading_deg`` (compass)."""
    yaw = math.radians(90.0 - float(heading_deg))
    forward = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    return np.column_stack([right, -forward, [0.0, 0.0, -1.0]])


def camera_matrix(intrinsics):
    return np.array([[intrinsics.fx, 0.0, intrinsics.cx], [0.0, intrinsics.fy, intrinsics.cy], [0.0, 0.0, 1.0]])


def image_corners(width, height):
    return np.array([[0.0, 0.0], [width - 1.0, 0.0], [width - 1.0, height - 1.0], [0.0, height - 1.0]])


def ground_homography(intrinsics, centre, R_wc, ground_z=0.0):
    """3 x 3 homography: image pixel -> (x, y) on the plane ``z = ground_z`` (ENU), or ``None`` when the camera
    is not above the plane."""
    centre = np.asarray(centre, float)
    if centre[2] <= ground_z + 1.0:
        return None
    corners = image_corners(intrinsics.width, intrinsics.height)
    rays = (np.column_stack([corners, np.ones(4)]) @ np.linalg.inv(camera_matrix(intrinsics)).T) @ R_wc.T
    if np.any(rays[:, 2] >= -1e-6):
        return None
    t = (ground_z - centre[2]) / rays[:, 2]
    ground = centre[:2] + t[:, None] * rays[:, :2]
    return cv2.getPerspectiveTransform(corners.astype(np.float32), ground.astype(np.float32)).astype(float)


def apply_homography(H, points):
    points = np.asarray(points, float).reshape(-1, 2)
    p = np.column_stack([points, np.ones(len(points))]) @ np.asarray(H, float).T
    return p[:, :2] / p[:, 2:3]


def blend_weights(intrinsics):
    """float32 (height, width) blending weights of an image: the builder's, highest at the principal point."""
    camera = orthophoto.PosedCamera('', np.eye(3), np.zeros(3), intrinsics.fx, intrinsics.fy, intrinsics.cx,
                                    intrinsics.cy, intrinsics.width, intrinsics.height)
    u, v = np.meshgrid(np.arange(intrinsics.width, dtype=float), np.arange(intrinsics.height, dtype=float))
    w = camera.weights(np.column_stack([u.ravel(), v.ravel()]))
    return np.maximum(w, 1e-4).astype(np.float32).reshape(intrinsics.height, intrinsics.width)


class TiledCanvas(object):
    """Weighted colour sums on tiles of the UTM grid: global pixel (col, row) has its centre at
    ``(e0 + (col + 0.5) gsd, n0 - (row + 0.5) gsd)``; tiles are ``tile`` pixels square, keyed (col // tile,
    row // tile). ``utm_from_enu``: the 2 x 3 affine of the map's ENU frame onto UTM."""

    def __init__(self, utm_from_enu, e0, n0, gsd, tile=256, max_tiles=600, max_pixels=40_000_000):
        self.utm_from_enu = np.vstack([np.asarray(utm_from_enu, float), [0.0, 0.0, 1.0]])
        self.e0, self.n0, self.gsd = float(e0), float(n0), float(gsd)
        self.tile, self.max_tiles, self.max_pixels = int(tile), int(max_tiles), int(max_pixels)
        self.pixel_from_utm = np.array([[1.0 / gsd, 0.0, -self.e0 / gsd - 0.5],
                                        [0.0, -1.0 / gsd, self.n0 / gsd - 0.5], [0.0, 0.0, 1.0]])
        self.tiles = {}

    def copy_empty(self):
        return TiledCanvas(self.utm_from_enu[:2], self.e0, self.n0, self.gsd, self.tile, self.max_tiles,
                           self.max_pixels)

    def pixel_from_enu(self):
        return self.pixel_from_utm @ self.utm_from_enu

    def _span(self, H_enu, width, height):
        M = self.pixel_from_enu() @ H_enu
        corners = apply_homography(M, image_corners(width, height))
        c0, r0 = (int(math.floor(v)) - 1 for v in corners.min(axis=0))
        c1, r1 = (int(math.ceil(v)) + 2 for v in corners.max(axis=0))
        return M, c0, r0, c1, r1

    def tiles_of(self, c0, r0, c1, r1):
        t = self.tile
        return [(i, j) for j in range(r0 // t, (r1 - 1) // t + 1) for i in range(c0 // t, (c1 - 1) // t + 1)]

    def check(self, H_enu, width, height):
        """:class:`MosaicFull` if drawing an image with this homography would exceed the bounds."""
        _, c0, r0, c1, r1 = self._span(H_enu, width, height)
        if (c1 - c0) * (r1 - r0) > 16 * width * height:
            raise MosaicFull('the image would cover %d x %d mosaic pixels (a camera looking at the horizon?)'
                             % (c1 - c0, r1 - r0))
        new = [k for k in self.tiles_of(c0, r0, c1, r1) if k not in self.tiles]
        if len(self.tiles) + len(new) > self.max_tiles:
            raise MosaicFull('the mosaic would need %d tiles, more than max_mosaic_tiles %d'
                             % (len(self.tiles) + len(new), self.max_tiles))
        box = self.bounds_px(extra=(c0, r0, c1, r1))
        if box is not None and (box[2] - box[0]) * (box[3] - box[1]) > self.max_pixels:
            raise MosaicFull('the mosaic would exceed max_mosaic_pixels %d' % self.max_pixels)

    def draw(self, image, weights, H_enu):
        """Blend ``image`` (BGR uint8) with ``weights`` (float32, same size) through ``H_enu`` (image pixel ->
        ENU ground); returns the pixel box (c0, r0, c1, r1) drawn."""
        height, width = image.shape[:2]
        self.check(H_enu, width, height)
        M, c0, r0, c1, r1 = self._span(H_enu, width, height)
        shifted = np.array([[1.0, 0.0, -c0], [0.0, 1.0, -r0], [0.0, 0.0, 1.0]]) @ M
        size = (c1 - c0, r1 - r0)
        colour = cv2.warpPerspective(image, shifted, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        weight = cv2.warpPerspective(weights, shifted, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                                     borderValue=0)
        t = self.tile
        for (i, j) in self.tiles_of(c0, r0, c1, r1):
            acc = self.tiles.get((i, j))
            if acc is None:
                acc = self.tiles[(i, j)] = np.zeros((t, t, 4), np.float32)
            x0, y0 = max(c0, i * t), max(r0, j * t)
            x1, y1 = min(c1, (i + 1) * t), min(r1, (j + 1) * t)
            w = weight[y0 - r0:y1 - r0, x0 - c0:x1 - c0]
            block = acc[y0 - j * t:y1 - j * t, x0 - i * t:x1 - i * t]
            block[..., :3] += colour[y0 - r0:y1 - r0, x0 - c0:x1 - c0].astype(np.float32) * w[..., None]
            block[..., 3] += w
        return c0, r0, c1, r1

    def bounds_px(self, extra=None):
        """(c0, r0, c1, r1) of all tiles (and of ``extra``), or ``None`` when empty."""
        t = self.tile
        boxes = [(i * t, j * t, (i + 1) * t, (j + 1) * t) for (i, j) in self.tiles]
        if extra is not None:
            boxes.append(extra)
        if not boxes:
            return None
        b = np.array(boxes)
        return int(b[:, 0].min()), int(b[:, 1].min()), int(b[:, 2].max()), int(b[:, 3].max())

    def compose(self):
        """(grid, bgr uint8, coverage bool) of the whole mosaic on the UTM grid, or ``None`` when empty."""
        box = self.bounds_px()
        if box is None:
            return None
        c0, r0, c1, r1 = box
        t = self.tile
        bgr = np.zeros((r1 - r0, c1 - c0, 3), np.uint8)
        covered = np.zeros((r1 - r0, c1 - c0), bool)
        for (i, j), acc in self.tiles.items():
            w = acc[..., 3]
            ok = w > 1e-5
            out = np.zeros((t, t, 3), np.uint8)
            out[ok] = np.clip(acc[..., :3][ok] / w[ok, None] + 0.5, 0, 255).astype(np.uint8)
            y, x = j * t - r0, i * t - c0
            bgr[y:y + t, x:x + t] = out
            covered[y:y + t, x:x + t] = ok
        grid = orthophoto.Grid(self.e0 + c0 * self.gsd, self.n0 - r0 * self.gsd, self.gsd, c1 - c0, r1 - r0)
        return grid, bgr, covered

    def covered_at(self, easting, northing):
        """True where the mosaic has colour at the UTM point."""
        col, row = apply_homography(self.pixel_from_utm, [(easting, northing)])[0]
        col, row = int(round(col)), int(round(row))
        acc = self.tiles.get((col // self.tile, row // self.tile))
        return bool(acc is not None and acc[row % self.tile, col % self.tile, 3] > 1e-5)

    @property
    def nbytes(self):
        return sum(a.nbytes for a in self.tiles.values())
