"""Where an image was taken in the global map frame: UTM of the fix minus UTM of the map origin (pyproj).

The global map ``pegasus_map`` is the UTM zone of the map origin (``/local_xy_origin``) shifted to the origin,
as in the original controller; x east, y north, z up (altitudes above mean sea level).
"""
import math

from pegasus_uav_ros.images.geoid import ensure_proj_data


def utm_epsg(latitude, longitude):
    """EPSG code of the WGS 84 UTM zone of a point (326zz north, 327zz south)."""
    zone = int(math.floor((float(longitude) + 180.0) / 6.0)) % 60 + 1
    return (32600 if latitude >= 0 else 32700) + zone


class MapProjection(object):
    """Latitude/longitude -> (x, y) metres in the map frame of an origin."""

    def __init__(self, origin_latitude, origin_longitude, origin_altitude=0.0):
        import pyproj
        ensure_proj_data()
        self.epsg = utm_epsg(origin_latitude, origin_longitude)
        self._to_utm = pyproj.Transformer.from_crs('EPSG:4326', 'EPSG:%d' % self.epsg, always_xy=True)
        self._origin = self._to_utm.transform(float(origin_longitude), float(origin_latitude))
        self.origin_altitude = float(origin_altitude)

    def to_map(self, latitude, longitude, altitude=None):
        """(x, y, z) in the map frame; z is ``altitude`` minus the origin's altitude (0 if ``None``)."""
        x, y = self._to_utm.transform(float(longitude), float(latitude))
        z = 0.0 if altitude is None else float(altitude) - self.origin_altitude
        return x - self._origin[0], y - self._origin[1], z
