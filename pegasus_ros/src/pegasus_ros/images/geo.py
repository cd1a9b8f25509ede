"""Where an image was taken in the global map frame: UTM of the fix minus UTM of the map origin.

The global map ``pegasus_map`` is the controller's (:class:`pegasus_ros.motion.geo.MapFrame`): the UTM zone of
the map origin (``/local_xy_origin``) shifted to the origin; x east, y north, z up (altitudes above mean sea
level).
"""
from pegasus_ros.motion.geo import MapFrame


class MapProjection(object):
    """Latitude/longitude/altitude -> (x, y, z) metres in the map frame of an origin."""

    def __init__(self, origin_latitude, origin_longitude, origin_altitude=0.0):
        self.frame = MapFrame(origin_latitude, origin_longitude, origin_altitude)
        self.epsg = self.frame.epsg
        self.origin_altitude = float(origin_altitude)

    def to_map(self, latitude, longitude, altitude=None):
        """(x, y, z) in the map frame; z is ``altitude`` minus the origin's altitude (0 if ``None``)."""
        x, y = self.frame.to_map(latitude, longitude)
        z = 0.0 if altitude is None else float(altitude) - self.origin_altitude
        return x, y, z
