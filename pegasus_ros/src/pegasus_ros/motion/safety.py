"""Safety checks of the controller beyond the thesis: geofence and separation (pure geometry, shapely)."""
import itertools
import math

from shapely.geometry import MultiPoint, Point


class Geofence(object):
    """The planned region's bounding polygon (convex hull of the region, every path point and the map origin,
    where the drones wait before RUN) plus ``margin`` metres; a drone farther than that is outside."""

    def __init__(self, points, margin):
        points = [(float(x), float(y)) for x, y in points if math.isfinite(x) and math.isfinite(y)]
        if not points:
            raise ValueError('a geofence needs at least one point')
        self.hull = MultiPoint(points).convex_hull
        self.margin = float(margin)

    def outside_by(self, x, y):
        """How far (metres) beyond the fence (hull + margin) the point is; 0 or less means inside."""
        return self.hull.distance(Point(x, y)) - self.margin

    def polygon(self):
        """The fence (hull buffered by the margin) as a list of (x, y) vertices, for display."""
        return list(self.hull.buffer(self.margin).exterior.coords)


def close_pairs(positions, min_separation):
    """Pairs ``(a, b, distance)`` of named 3-D positions closer than ``min_separation`` (names sorted)."""
    pairs = []
    for (a, pa), (b, pb) in itertools.combinations(sorted(positions.items()), 2):
        distance = math.dist(pa, pb)
        if distance < min_separation:
            pairs.append((a, b, distance))
    return pairs
