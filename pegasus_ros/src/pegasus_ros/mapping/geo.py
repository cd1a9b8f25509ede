"""The map's frames (pyproj; no ROS): ENU metres about the map origin, UTM for the outputs, WGS 84 for GeoJSON.

- ``LocalFrame``: East-North-Up metres on the tangent plane at the map origin (PROJ ``topocentric``). Heights
  are altitudes above mean sea level as the images' EXIF gives them; they are used as if they were ellipsoid
  heights, which shifts every point by the same geoid separation (constant to millimetres over a survey) and
  leaves the local geometry unchanged. Up is the local vertical: what a levelled fit keeps vertical.
- ``utm_epsg``: the WGS 84 / UTM zone of a longitude and latitude (EPSG 326zz north, 327zz south), the zone
  the controller's ``pegasus_map`` uses. The ENU frame is not ``pegasus_map`` (UTM minus the origin, turned by
  the meridian convergence from true north): the levelled fit needs the true local vertical and north.
- ``enu_to_utm_affine``: the affine map ENU (x, y) -> UTM (E, N) of a survey-sized area (fitted to PROJ on a
  grid; its residual, micrometres over a kilometre, is returned) so rasters can be laid out on the UTM grid.
"""
import math

from pegasus_uav_ros.proj_data import use_system_proj_data

use_system_proj_data()

import numpy as np  # noqa: E402
from pyproj import CRS, Transformer  # noqa: E402

from pegasus_ros.motion.geo import utm_zone  # noqa: E402


class GeoError(ValueError):
    """A coordinate that cannot be used (out of range, not finite)."""


def check_geodetic(lat, lon, alt=0.0):
    for name, value, limit in (('latitude', lat, 90.0), ('longitude', lon, 180.0), ('altitude', alt, 1e5)):
        if value is None or not math.isfinite(float(value)) or abs(float(value)) > limit:
            raise GeoError('%s %r is not a finite number within +-%g' % (name, value, limit))


def utm_epsg(lat, lon):
    """EPSG code of the WGS 84 / UTM zone containing (lat, lon): the zone of ``pegasus_map`` (the
    controller's :class:`pegasus_ros.motion.geo.MapFrame`), so the map's UTM is the mission's."""
    check_geodetic(lat, lon)
    return (32600 if lat >= 0 else 32700) + utm_zone(float(lon))


class LocalFrame(object):
    """ENU metres about ``(lat, lon, alt)``, altitudes above mean sea level; UTM of the origin's zone."""

    def __init__(self, lat, lon, alt):
        check_geodetic(lat, lon, alt)
        self.lat, self.lon, self.alt = float(lat), float(lon), float(alt)
        pipeline = ('+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad +step +proj=cart +ellps=WGS84'
                    ' +step +proj=topocentric +ellps=WGS84 +lon_0=%.12f +lat_0=%.12f +h_0=%.6f'
                    % (self.lon, self.lat, self.alt))
        self._topocentric = Transformer.from_pipeline(pipeline)
        self.epsg = utm_epsg(self.lat, self.lon)
        self.crs = CRS.from_epsg(self.epsg)
        self._to_utm = Transformer.from_crs('EPSG:4326', 'EPSG:%d' % self.epsg, always_xy=True)

    def enu_from_geodetic(self, lat, lon, alt):
        """(N, 3) ENU of arrays of latitude, longitude (degrees) and altitude (m)."""
        lat, lon, alt = (np.asarray(v, float).reshape(-1) for v in (lat, lon, alt))
        e, n, u = self._topocentric.transform(lon, lat, alt)
        return np.column_stack([e, n, u])

    def geodetic_from_enu(self, enu):
        """(lat, lon, alt) arrays of (N, 3) ENU points."""
        enu = np.asarray(enu, float).reshape(-1, 3)
        lon, lat, alt = self._topocentric.transform(enu[:, 0], enu[:, 1], enu[:, 2], direction='INVERSE')
        return np.asarray(lat), np.asarray(lon), np.asarray(alt)

    def utm_from_geodetic(self, lat, lon):
        e, n = self._to_utm.transform(np.asarray(lon, float), np.asarray(lat, float))
        return np.asarray(e), np.asarray(n)

    def utm_from_enu(self, enu):
        """(N, 3): UTM easting, northing and the altitude above mean sea level of ENU points."""
        lat, lon, alt = self.geodetic_from_enu(enu)
        e, n = self.utm_from_geodetic(lat, lon)
        return np.column_stack([e, n, alt])

    def enu_to_utm_affine(self, x_min, y_min, x_max, y_max, samples=5):
        """(A, residual): the 2 x 3 affine ``[E, N] = A @ [x, y, 1]`` over the rectangle, and its largest
        error against PROJ in metres at the sample points."""
        xs, ys = np.meshgrid(np.linspace(x_min, x_max, samples), np.linspace(y_min, y_max, samples))
        enu = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)])
        utm = self.utm_from_enu(enu)[:, :2]
        design = np.column_stack([enu[:, :2], np.ones(len(enu))])
        solution, _, _, _ = np.linalg.lstsq(design, utm, rcond=None)
        affine = solution.T
        residual = float(np.max(np.linalg.norm(design @ solution - utm, axis=1)))
        return affine, residual
