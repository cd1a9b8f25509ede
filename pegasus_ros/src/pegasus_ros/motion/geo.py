"""The global map ``pegasus_map``: UTM coordinates (pyproj) relative to the map origin, zone from the origin.

As in the thesis (algorithm 1), a GPS fix becomes ``UTM(fix) - UTM(origin)``: x east and y north along the
UTM grid of the origin's zone, which is turned by the meridian convergence (a fraction of a degree) from
true east/north.
"""
import math

from pegasus_uav_ros.proj_data import use_system_proj_data

use_system_proj_data()

import pyproj  # noqa: E402


class GeoError(ValueError):
    """A latitude/longitude that cannot be used (not finite, out of range)."""


def utm_zone(longitude):
    """The UTM zone number (1..60) of a longitude in degrees (the regular 6-degree zones)."""
    return min(60, max(1, int(math.floor((longitude + 180.0) / 6.0)) + 1))


def _check_lat_lon(latitude, longitude):
    try:
        latitude, longitude = float(latitude), float(longitude)
    except (TypeError, ValueError):
        raise GeoError('latitude/longitude %r, %r are not numbers' % (latitude, longitude))
    if not (math.isfinite(latitude) and math.isfinite(longitude)):
        raise GeoError('latitude/longitude %r, %r are not finite' % (latitude, longitude))
    if not (-80.0 <= latitude <= 84.0) or not (-180.0 <= longitude <= 180.0):
        raise GeoError('latitude %.6f, longitude %.6f is outside the UTM domain' % (latitude, longitude))
    return latitude, longitude


class MapFrame(object):
    """Converts between WGS-84 latitude/longitude and ``pegasus_map`` (x, y) metres."""

    def __init__(self, latitude, longitude, altitude=0.0):
        latitude, longitude = _check_lat_lon(latitude, longitude)
        self.latitude, self.longitude, self.altitude = latitude, longitude, float(altitude)
        self.zone = utm_zone(longitude)
        self.south = latitude < 0.0
        self.epsg = (32700 if self.south else 32600) + self.zone
        self._forward = pyproj.Transformer.from_crs('EPSG:4326', 'EPSG:%d' % self.epsg, always_xy=True)
        self._inverse = pyproj.Transformer.from_crs('EPSG:%d' % self.epsg, 'EPSG:4326', always_xy=True)
        self.origin_easting, self.origin_northing = self._forward.transform(longitude, latitude)

    def __repr__(self):
        return 'MapFrame(lat %.7f, lon %.7f, UTM %d%s)' % (self.latitude, self.longitude, self.zone,
                                                           'S' if self.south else 'N')

    def to_map(self, latitude, longitude):
        """(x, y) in metres of a fix, relative to the origin on the origin zone's UTM grid."""
        latitude, longitude = _check_lat_lon(latitude, longitude)
        easting, northing = self._forward.transform(longitude, latitude)
        return easting - self.origin_easting, northing - self.origin_northing

    def to_lat_lon(self, x, y):
        """The inverse of :meth:`to_map`: (latitude, longitude) in degrees."""
        longitude, latitude = self._inverse.transform(x + self.origin_easting, y + self.origin_northing)
        return latitude, longitude
