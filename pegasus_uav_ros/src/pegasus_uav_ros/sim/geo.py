"""Frames of the headless simulation and the GPS fixes they give (pyproj; no ROS).

- World frame (``world``): East-North-Up metres about the simulation origin (latitude, longitude, altitude
  above mean sea level), the exact local tangent plane (PROJ ``topocentric``) at the origin's ellipsoid point.
- A drone's local frame (mavros ``map``): origin at the drone's home on the ground, axes rotated about Up by
  the drone's heading error (the EKF/compass yaw offset), counter-clockwise positive like ENU yaw:
  ``world = home_world + Rz(heading_error) * local`` and ``yaw_world = yaw_local + heading_error``.
  The ground is flat at the home's altitude (local z = 0).
- GPS altitude as mavros reports it (``global_position/global``): height above the WGS-84 ellipsoid. Heights
  given as altitude above mean sea level (the origin, the homes) are converted with the EGM96 geoid of the
  PROJ data (Debian's ``proj-data`` ships ``egm96_15.gtx``); if that grid is missing, a fixed geoid separation
  is used (``geoid_separation``; EGM96 gives -31.52 m at the thesis origin).
"""
import math

from pegasus_uav_ros.proj_data import use_system_proj_data

use_system_proj_data()

import numpy as np  # noqa: E402
from pyproj import Geod, Transformer  # noqa: E402
from pyproj.transformer import TransformerGroup  # noqa: E402

THESIS_ORIGIN = (14.081104, 100.612743, 7.0)  # latitude, longitude (deg), altitude AMSL (m)
THESIS_ORIGIN_GEOID_SEPARATION = -31.52  # EGM96 geoid height at the thesis origin, m (ellipsoid - AMSL)
_WGS84 = Geod(ellps='WGS84')


class GeoError(ValueError):
    pass


class Geoid:
    """Geoid separation N (ellipsoid height = AMSL altitude + N), from EGM96 through PROJ or a fixed value."""

    def __init__(self, fixed_separation=None):
        self.transformer = None
        self.fixed_separation = None if fixed_separation is None else float(fixed_separation)
        if self.fixed_separation is None:
            self.transformer = _egm96_transformer()
            if self.transformer is None:
                self.fixed_separation = THESIS_ORIGIN_GEOID_SEPARATION

    @property
    def source(self):
        if self.transformer is not None:
            return 'EGM96 (PROJ grid)'
        return 'fixed %.2f m' % self.fixed_separation

    def separation(self, lat, lon):
        if self.transformer is None:
            return self.fixed_separation
        _, _, h = self.transformer.transform(lon, lat, 0.0)
        if not math.isfinite(h):
            raise GeoError('no EGM96 geoid height at lat %r lon %r' % (lat, lon))
        return h

    def ellipsoid_height(self, lat, lon, amsl):
        return amsl + self.separation(lat, lon)


def _egm96_transformer():
    """A transformer (lon, lat, AMSL) -> (lon, lat, ellipsoid height) that really applies the EGM96 grid."""
    try:
        group = TransformerGroup('EPSG:4326+5773', 'EPSG:4979', always_xy=True)
    except Exception:  # pyproj raises several kinds here when its database is unusable
        return None
    for transformer in group.transformers:
        if 'vgridshift' in transformer.definition:
            return transformer
    return None


def check_latitude_longitude(lat, lon):
    for name, value, limit in (('latitude', lat, 90.0), ('longitude', lon, 180.0)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and abs(value) <= limit):
            raise GeoError('%s %r is not a number within +-%g degrees' % (name, value, limit))


class WorldFrame:
    """ENU metres about the simulation origin <-> WGS-84 latitude, longitude, ellipsoid height."""

    def __init__(self, lat=THESIS_ORIGIN[0], lon=THESIS_ORIGIN[1], alt=THESIS_ORIGIN[2], geoid=None):
        check_latitude_longitude(lat, lon)
        self.geoid = geoid if geoid is not None else Geoid()
        self.lat, self.lon, self.alt = float(lat), float(lon), float(alt)
        self.ellipsoid_height = self.geoid.ellipsoid_height(self.lat, self.lon, self.alt)
        pipeline = ('+proj=pipeline +step +proj=axisswap +order=2,1 +step +proj=unitconvert +xy_in=deg +xy_out=rad'
                    ' +step +proj=cart +ellps=WGS84 +step +proj=topocentric +ellps=WGS84'
                    ' +lat_0=%.12f +lon_0=%.12f +h_0=%.6f' % (self.lat, self.lon, self.ellipsoid_height))
        self._topocentric = Transformer.from_pipeline(pipeline)

    def enu_from_geodetic(self, lat, lon, ellipsoid_height):
        e, n, u = self._topocentric.transform(lat, lon, ellipsoid_height)
        return np.array([e, n, u])

    def geodetic_from_enu(self, enu):
        lat, lon, h = self._topocentric.transform(float(enu[0]), float(enu[1]), float(enu[2]), direction='INVERSE')
        return lat, lon, h

    def enu_from_amsl(self, lat, lon, amsl):
        check_latitude_longitude(lat, lon)
        return self.enu_from_geodetic(lat, lon, self.geoid.ellipsoid_height(lat, lon, amsl))


def rotation_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotate_quaternion_about_z(quaternion, angle):
    """The quaternion (x, y, z, w) of an orientation turned by ``angle`` (rad) about the frame's z axis."""
    x, y, z, w = quaternion
    c, s = math.cos(angle / 2.0), math.sin(angle / 2.0)
    # (0, 0, s, c) * (x, y, z, w)
    return (c * x - s * y, c * y + s * x, c * z + s * w, c * w - s * z)


def wrap_angle(angle):
    return math.atan2(math.sin(angle), math.cos(angle))


class DroneFrame:
    """A drone's local frame (its home, rotated by its heading error) inside the world frame."""

    def __init__(self, world, home_lat, home_lon, home_alt, heading_error_deg=0.0):
        if not math.isfinite(heading_error_deg):
            raise GeoError('heading error %r is not finite' % (heading_error_deg,))
        self.world = world
        self.home_lat, self.home_lon, self.home_alt = float(home_lat), float(home_lon), float(home_alt)
        self.home_world = world.enu_from_amsl(self.home_lat, self.home_lon, self.home_alt)
        self.heading_error = math.radians(heading_error_deg)
        self._rotation = rotation_z(self.heading_error)

    def world_from_local(self, local):
        return self.home_world + self._rotation @ np.asarray(local, dtype=float)

    def local_from_world(self, world):
        return self._rotation.T @ (np.asarray(world, dtype=float) - self.home_world)

    def world_yaw(self, local_yaw):
        return wrap_angle(local_yaw + self.heading_error)

    def local_yaw(self, world_yaw):
        return wrap_angle(world_yaw - self.heading_error)

    def geodetic_from_local(self, local):
        """(latitude, longitude, ellipsoid height) of a point given in the drone's local frame."""
        return self.world.geodetic_from_enu(self.world_from_local(local))


def offset_geodetic(lat, lon, east, north):
    """Latitude and longitude at a horizontal east/north offset (m): the WGS-84 geodesic of that length and
    azimuth (for small offsets the same as the ENU plane to a millimetre per hundred metres)."""
    lon2, lat2, _ = _WGS84.fwd(lon, lat, math.degrees(math.atan2(east, north)), math.hypot(east, north))
    return lat2, lon2


class GpsModel:
    """GPS fixes from true world positions: seeded white noise (std, m) plus a fixed bias (ENU, m)."""

    def __init__(self, world, rng, horizontal_std=0.0, vertical_std=0.0, bias=(0.0, 0.0, 0.0)):
        if horizontal_std < 0 or vertical_std < 0:
            raise GeoError('GPS noise standard deviations must not be negative')
        self.world, self.rng = world, rng
        self.horizontal_std, self.vertical_std = float(horizontal_std), float(vertical_std)
        self.bias = np.asarray(bias, dtype=float).reshape(3)

    def fix(self, world_position):
        noise = self.rng.normal(0.0, 1.0, 3) * np.array([self.horizontal_std, self.horizontal_std, self.vertical_std])
        return self.world.geodetic_from_enu(np.asarray(world_position, dtype=float) + self.bias + noise)
