"""Procedural textures of the simulated scene, deterministic from a seed (numpy + OpenCV, no ROS).

The ground is an endless plane cut into square tiles. Every texel's value depends only on its world position
and the seed (lattice noise hashed from global lattice indices, features drawn by the tile that owns them into
its neighbours too), so tiles generated in any order meet without seams and the ground never repeats.
Texture layers, coarse to fine: land cover (tens of metres), brightness octaves from 6 m down to 3 texels,
and random spots and paths with sharp edges (what SIFT keys on). Roof and wall textures belong to one
building each and need no continuity.
"""
import math

import cv2
import numpy as np

_MASK64 = np.uint64(0xFFFFFFFFFFFFFFFF)

# Land-cover palette (BGR, 0..1): a 3 x 3 grid blended by two low-frequency noise fields.
_LAND_PALETTE = np.array([
    [[0.20, 0.45, 0.30], [0.25, 0.55, 0.45], [0.35, 0.60, 0.60]],   # dark grass, grass, dry grass
    [[0.22, 0.38, 0.48], [0.40, 0.50, 0.55], [0.45, 0.55, 0.65]],   # soil, dust, sand
    [[0.38, 0.38, 0.38], [0.30, 0.50, 0.42], [0.18, 0.32, 0.28]],   # gravel, meadow, scrub
], dtype=np.float32)

_SPOT_COLOURS = np.array([
    [0.10, 0.12, 0.12], [0.85, 0.85, 0.85], [0.15, 0.30, 0.60], [0.10, 0.35, 0.15], [0.55, 0.60, 0.70],
    [0.20, 0.20, 0.55], [0.50, 0.35, 0.20], [0.30, 0.55, 0.75], [0.65, 0.70, 0.40], [0.25, 0.45, 0.65],
], dtype=np.float32)


def _zigzag(value):
    value = int(value)
    return 2 * value if value >= 0 else -2 * value - 1


def tile_rng(seed, tag, i, j):
    """A numpy Generator for the item ``tag`` of tile (i, j) (any integers) under ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([_zigzag(seed), _zigzag(tag), _zigzag(i), _zigzag(j)]))


def lattice_hash(seed, tag, ix, iy):
    """Uniform values in [0, 1) for integer lattice points (arrays ``ix``, ``iy`` broadcast together)."""
    with np.errstate(over='ignore'):
        ix = np.asarray(ix, dtype=np.int64).astype(np.uint64)
        iy = np.asarray(iy, dtype=np.int64).astype(np.uint64)
        key = np.uint64((_zigzag(seed) * 0x9E3779B97F4A7C15 + _zigzag(tag) * 0xD1B54A32D192ED03) & 0xFFFFFFFFFFFFFFFF)
        h = (ix * np.uint64(0xC2B2AE3D27D4EB4F)) ^ (iy * np.uint64(0x165667B19E3779F9)) ^ key
        # splitmix64 finaliser
        h = (h ^ (h >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        h = (h ^ (h >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        h = (h ^ (h >> np.uint64(31))) & _MASK64
    return ((h >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)).astype(np.float32)


def value_noise(seed, tag, x_left, y_top, texel, shape, spacing):
    """Bicubic value noise with lattice ``spacing`` metres on a texel grid.

    Texel (c, r) has its centre at world (x_left + (c + 0.5) texel, y_top - (r + 0.5) texel): columns run
    east, rows south. The value at a world point depends only on the point, ``seed`` and ``tag``.
    """
    rows, cols = shape
    step = texel / spacing
    gx0 = (x_left + 0.5 * texel) / spacing          # lattice coordinate of the first column (x / spacing)
    gy0 = (-y_top + 0.5 * texel) / spacing          # lattice coordinate of the first row (-y / spacing)
    kx0 = int(math.floor(gx0)) - 2
    ky0 = int(math.floor(gy0)) - 2
    nx = int(math.floor(gx0 + step * (cols - 1))) + 3 - kx0 + 1
    ny = int(math.floor(gy0 + step * (rows - 1))) + 3 - ky0 + 1
    lattice = lattice_hash(seed, tag, np.arange(kx0, kx0 + nx)[None, :], np.arange(ky0, ky0 + ny)[:, None])
    to_lattice = np.array([[step, 0.0, gx0 - kx0], [0.0, step, gy0 - ky0]])
    return cv2.warpAffine(lattice, to_lattice, (cols, rows), flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_REPLICATE)


def _fbm(seed, tag, x_left, y_top, texel, shape, octaves):
    """Sum of value-noise octaves ``[(spacing_m, amplitude), ...]``, centred on 0."""
    total = np.zeros(shape, np.float32)
    for k, (spacing, amplitude) in enumerate(octaves):
        if spacing < 2.5 * texel:       # finer than the grid can show
            continue
        total += amplitude * (value_noise(seed, tag * 16 + k, x_left, y_top, texel, shape, spacing) - 0.5)
    return total


def _land_colour(f1, f2):
    """Bilinear blend of the 3 x 3 land palette at (f1, f2) in [0, 1]."""
    a = np.clip(f1, 0.0, 0.9999) * 2.0
    b = np.clip(f2, 0.0, 0.9999) * 2.0
    ia, ib = a.astype(np.int32), b.astype(np.int32)
    fa, fb = (a - ia)[..., None], (b - ib)[..., None]
    p = _LAND_PALETTE
    return ((1 - fa) * (1 - fb) * p[ia, ib] + fa * (1 - fb) * p[ia + 1, ib]
            + (1 - fa) * fb * p[ia, ib + 1] + fa * fb * p[ia + 1, ib + 1])


def _draw_ground_features(image, seed, ti, tj, tile_m, x_left, y_top, texel):
    """Spots and paths owned by tile (ti, tj), drawn into ``image`` (whose top-left corner is at world
    (x_left, y_top)); features never reach further than one tile from their owner."""
    shift = 4
    scale = float(1 << shift) / texel
    offset = 0.5 * (1 << shift)
    rows, cols = image.shape[:2]
    x_right, y_bottom = x_left + cols * texel, y_top - rows * texel

    def to_px(x, y):
        return int(round((x - x_left) * scale - offset)), int(round((y_top - y) * scale - offset))

    rng = tile_rng(seed, 101, ti, tj)
    x0, y0 = ti * tile_m, tj * tile_m
    for _ in range(int(rng.integers(0, 4))):          # paths: long thin strokes
        x, y = x0 + rng.uniform(0, tile_m), y0 + rng.uniform(0, tile_m)
        heading = rng.uniform(0, 2 * math.pi)
        length = rng.uniform(0.3, 0.9) * tile_m
        width = rng.uniform(0.3, 1.2)
        colour = (0.35 + 0.3 * rng.uniform(size=3)) * np.array([0.8, 0.9, 1.0])
        end = (x + length * math.cos(heading), y + length * math.sin(heading))
        cv2.line(image, to_px(x, y), to_px(*end), [float(v) for v in colour],
                 max(1, int(round(width / texel))), cv2.LINE_AA, shift)
    count = int(rng.poisson(0.12 * tile_m * tile_m))
    kinds = rng.integers(0, 3, count)
    xs, ys = x0 + rng.uniform(0, tile_m, count), y0 + rng.uniform(0, tile_m, count)
    sizes = np.exp(rng.uniform(math.log(0.12), math.log(2.0), count))
    aspects = rng.uniform(0.3, 1.0, count)
    angles = rng.uniform(0, 180, count)
    colours = np.clip(_SPOT_COLOURS[rng.integers(0, len(_SPOT_COLOURS), count)]
                      * rng.uniform(0.7, 1.2, (count, 1)), 0, 1).tolist()
    reach = sizes + texel
    near = np.nonzero((xs + reach > x_left) & (xs - reach < x_right)
                      & (ys + reach > y_bottom) & (ys - reach < y_top))[0]
    centres_x = np.round((xs - x_left) * scale - offset).astype(int)
    centres_y = np.round((y_top - ys) * scale - offset).astype(int)
    for k in near:
        kind, size, colour = kinds[k], sizes[k], colours[k]
        centre = (int(centres_x[k]), int(centres_y[k]))
        axes = (max(1, int(size * scale)), max(1, int(size * aspects[k] * scale)))
        if kind == 0:
            cv2.ellipse(image, centre, axes, float(angles[k]), 0, 360, colour, -1, cv2.LINE_AA, shift)
        elif kind == 1:
            box = cv2.boxPoints(((xs[k], ys[k]), (2 * size, 2 * size * aspects[k]), float(angles[k])))
            corners = np.round(np.column_stack([(box[:, 0] - x_left) * scale - offset,
                                                (y_top - box[:, 1]) * scale - offset])).astype(np.int32)
            cv2.fillConvexPoly(image, corners, colour, cv2.LINE_AA, shift)
        else:                                             # ring
            cv2.ellipse(image, centre, axes, float(angles[k]), 0, 360, colour,
                        max(1, int(round(0.25 * size / texel))), cv2.LINE_AA, shift)


def _coarse_field(make, x_left, y_top, texel, shape, finest_m):
    """``make(x_left, y_top, texel, shape)`` of a smooth field (no detail finer than ``finest_m``) evaluated
    on a coarser grid (with a margin of one coarse texel) and interpolated back: exact sampling positions,
    so tiles still meet seamlessly."""
    rows, cols = shape
    factor = 1
    while factor < 16 and 2 * factor * texel * 3.0 <= finest_m:
        factor *= 2
    coarse = factor * texel
    small = make(x_left - coarse, y_top + coarse, coarse, (rows // factor + 3, cols // factor + 3))
    offset = 0.5 / factor + 0.5
    to_coarse = np.array([[1.0 / factor, 0.0, offset], [0.0, 1.0 / factor, offset]])
    return cv2.warpAffine(small, to_coarse, (cols, rows), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_REPLICATE)


def ground_tile(seed, ti, tj, tile_px, texel):
    """BGR uint8 image (tile_px x tile_px) of ground tile (ti, tj): x in [ti T, (ti + 1) T), y in
    [tj T, (tj + 1) T) with T = tile_px * texel; row 0 is the tile's north edge."""
    tile_m = tile_px * texel
    x_left, y_top = ti * tile_m, (tj + 1) * tile_m
    shape = (tile_px, tile_px)

    def land(x, y, t, s):
        f1 = 0.5 + _fbm(seed, 1, x, y, t, s, [(60.0, 1.3), (21.0, 0.6)])
        f2 = 0.5 + _fbm(seed, 2, x, y, t, s, [(45.0, 1.3), (17.0, 0.6)])
        return _land_colour(f1, f2).astype(np.float32)

    def broad_light(x, y, t, s):
        return 1.0 + _fbm(seed, 3, x, y, t, s, [(6.0, 0.45), (2.3, 0.4), (0.9, 0.45)])

    def tint(x, y, t, s):
        return _fbm(seed, 4, x, y, t, s, [(1.5, 0.12), (0.5, 0.08)])

    colour = _coarse_field(land, x_left, y_top, texel, shape, 17.0)
    _draw_ground_features_around(colour, seed, ti, tj, tile_m, x_left, y_top, texel)
    light = _coarse_field(broad_light, x_left, y_top, texel, shape, 0.9)
    light += _fbm(seed, 5, x_left, y_top, texel, shape, [(0.35, 0.45), (3 * texel, 0.35)])
    shade = _coarse_field(tint, x_left, y_top, texel, shape, 0.5)
    colour *= light[..., None]
    colour[..., 0] += shade
    colour[..., 2] -= shade
    return np.clip(colour * 255.0, 0, 255).astype(np.uint8)


def _draw_ground_features_around(image, seed, ti, tj, tile_m, x_left, y_top, texel):
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            _draw_ground_features(image, seed, ti + di, tj + dj, tile_m, x_left, y_top, texel)


def _blob_noise(rng, shape, scales_px, amplitudes):
    """Multi-scale smooth noise for building textures (no continuity needed): random grids upsampled."""
    rows, cols = shape
    total = np.zeros(shape, np.float32)
    for scale, amplitude in zip(scales_px, amplitudes):
        gw, gh = max(2, int(cols / scale) + 2), max(2, int(rows / scale) + 2)
        grid = rng.uniform(-0.5, 0.5, (gh, gw)).astype(np.float32)
        total += amplitude * cv2.resize(grid, (cols, rows), interpolation=cv2.INTER_CUBIC)
    return total


_ROOF_COLOURS = np.array([[0.45, 0.45, 0.47], [0.20, 0.25, 0.60], [0.25, 0.30, 0.35], [0.55, 0.50, 0.45],
                          [0.35, 0.45, 0.35], [0.60, 0.62, 0.65], [0.15, 0.18, 0.45]], np.float32)
_WALL_COLOURS = np.array([[0.70, 0.75, 0.80], [0.55, 0.62, 0.70], [0.45, 0.50, 0.60], [0.75, 0.72, 0.65],
                          [0.40, 0.45, 0.55]], np.float32)


def roof_texture(rng, length_m, width_m, texel):
    """Flat roof seen from above: columns along the building's length, rows across it."""
    cols, rows = max(4, int(round(length_m / texel))), max(4, int(round(width_m / texel)))
    base = _ROOF_COLOURS[rng.integers(0, len(_ROOF_COLOURS))] * rng.uniform(0.8, 1.15)
    light = 1.0 + _blob_noise(rng, (rows, cols), [60, 15, 4, 1.5], [0.25, 0.25, 0.25, 0.2])
    image = np.empty((rows, cols, 3), np.float32)
    image[:] = base
    image *= light[..., None]
    edge = max(2, int(0.35 / texel))                        # parapet
    cv2.rectangle(image, (0, 0), (cols - 1, rows - 1), [float(v) for v in base * 0.6], edge)
    for _ in range(int(rng.integers(2, 9))):               # vents, AC units, skylights, panels
        w, h = rng.uniform(0.4, 3.5) / texel, rng.uniform(0.4, 2.5) / texel
        x, y = rng.uniform(edge, max(edge + 1, cols - edge - w)), rng.uniform(edge, max(edge + 1, rows - edge - h))
        colour = [float(v) for v in rng.uniform(0.1, 0.9, 3)]
        cv2.rectangle(image, (int(x), int(y)), (int(x + w), int(y + h)), colour, -1)
        cv2.rectangle(image, (int(x), int(y)), (int(x + w), int(y + h)), [c * 0.5 for c in colour], 1)
    return np.clip(image * 255, 0, 255).astype(np.uint8)


def wall_texture(rng, length_m, height_m, texel):
    """A facade: columns along the wall, rows from the roof edge down to the ground; windows by storey."""
    texel = max(texel, 0.08)                               # walls are seen obliquely: coarser is enough
    cols, rows = max(4, int(round(length_m / texel))), max(4, int(round(height_m / texel)))
    base = _WALL_COLOURS[rng.integers(0, len(_WALL_COLOURS))] * rng.uniform(0.75, 1.1)
    image = np.empty((rows, cols, 3), np.float32)
    image[:] = base
    image *= (1.0 + _blob_noise(rng, (rows, cols), [30, 6, 2], [0.2, 0.15, 0.1]))[..., None]
    storey, bay = 3.0 / texel, rng.uniform(2.0, 4.0) / texel
    win_w, win_h = bay * rng.uniform(0.35, 0.7), storey * rng.uniform(0.35, 0.55)
    y = storey * 0.3
    while y + win_h < rows - 0.2 * storey:
        x = (cols % bay) / 2.0 + (bay - win_w) / 2.0
        while x + win_w < cols:
            shade = float(rng.uniform(0.05, 0.35))
            cv2.rectangle(image, (int(x), int(y)), (int(x + win_w), int(y + win_h)), (shade * 1.2, shade, shade), -1)
            x += bay
        y += storey
    return np.clip(image * 255, 0, 255).astype(np.uint8)
