"""Ellipsoid height <-> height above mean sea level (pure Python).

mavros ``global_position/global`` reports the WGS 84 ellipsoid height h; EXIF ``GPSAltitude`` is the height
above mean sea level H = h - N, N being the geoid separation (tens of metres: N = -31.5 m at the thesis' AIT
site). N comes from pyproj with the EGM96 grid that Debian's ``proj-data`` ships (``egm96_15.gtx``); where no
grid is available, a fixed, documented separation (a node parameter, 0 by default) is used instead.
"""
import math
import os

from pegasus_uav_ros.proj_data import SYSTEM_PROJ_DATA_DIRS

#: The PROJ grid of each supported geoid model (its values are the separation N in metres).
GEOID_GRIDS = {'egm96': 'egm96_15.gtx', 'egm2008': 'us_nga_egm08_25.tif'}


class GeoidUnavailable(RuntimeError):
    """pyproj, its data directory or the model's grid is missing."""


def ensure_proj_data():
    """Make pyproj find PROJ's data (proj.db, grids); return the data directory.

    pyproj looks in ``sys.prefix/share/proj``, which in a virtualenv is not where Debian installed it.
    """
    import pyproj
    from pyproj.exceptions import DataDirError
    try:
        return pyproj.datadir.get_data_dir()
    except DataDirError:
        pass
    for directory in SYSTEM_PROJ_DATA_DIRS:
        if os.path.isfile(os.path.join(directory, 'proj.db')):
            pyproj.datadir.set_data_dir(directory)
            return directory
    raise GeoidUnavailable('no PROJ data directory (proj.db) found; install proj-data or set PROJ_DATA')


class GeoidModel(object):
    """Geoid separation N(lat, lon) from a pyproj geoid grid."""

    def __init__(self, name='egm96'):
        if name not in GEOID_GRIDS:
            raise GeoidUnavailable('unknown geoid model %r (known: %s)' % (name, ', '.join(sorted(GEOID_GRIDS))))
        try:
            import pyproj
        except ImportError as exc:
            raise GeoidUnavailable('pyproj is not installed: %s' % exc)
        data_dir = ensure_proj_data()
        grid = GEOID_GRIDS[name]
        if not any(os.path.isfile(os.path.join(d, grid)) for d in data_dir.split(os.pathsep)):
            raise GeoidUnavailable('geoid grid %s of %s is not in %s' % (grid, name, data_dir))
        # An explicit grid shift (z + N): PROJ fails here if the grid is unusable instead of silently
        # choosing a "ballpark" operation without the geoid, as a CRS-to-CRS transformer may.
        self._shift = pyproj.Transformer.from_pipeline(
            '+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad '
            '+step +proj=vgridshift +grids=%s +multiplier=1 +step +proj=unitconvert +xy_in=rad +xy_out=deg' % grid)
        self.name = name
        self.description = '%s geoid (PROJ grid %s)' % (name.upper(), grid)

    def separation(self, latitude, longitude):
        """N in metres: ellipsoid height minus height above mean sea level."""
        _, _, separation = self._shift.transform(float(longitude), float(latitude), 0.0)
        if not math.isfinite(separation):
            raise ValueError('no geoid separation at %.6f, %.6f' % (latitude, longitude))
        return separation


class ConstantSeparation(object):
    """A fixed geoid separation N (metres), used where no geoid grid is available."""

    def __init__(self, separation=0.0):
        self._separation = float(separation)
        if not math.isfinite(self._separation):
            raise ValueError('geoid separation must be finite, got %r' % separation)
        self.name = 'constant'
        self.description = 'constant geoid separation %.3f m' % self._separation

    def separation(self, latitude, longitude):
        return self._separation


class AltitudeConverter(object):
    """Converts between ellipsoid height and height above mean sea level with one geoid model."""

    def __init__(self, geoid):
        self.geoid = geoid

    @property
    def description(self):
        return self.geoid.description

    def above_sea_level(self, latitude, longitude, ellipsoid_height):
        return float(ellipsoid_height) - self.geoid.separation(latitude, longitude)

    def ellipsoid_height(self, latitude, longitude, above_sea_level):
        return float(above_sea_level) + self.geoid.separation(latitude, longitude)


def make_altitude_converter(model='egm96', fallback_separation=0.0):
    """(converter, warning): the geoid ``model`` if available ('none' to not use one), else the constant.

    ``warning`` is ``None`` or a sentence for the node's log explaining the fallback.
    """
    if model and model != 'none':
        try:
            return AltitudeConverter(GeoidModel(model)), None
        except (GeoidUnavailable, Exception) as exc:  # pyproj raises its own CRSError/ProjError types
            warning = ('geoid model %s unavailable (%s): using the constant geoid separation %.3f m'
                       % (model, exc, float(fallback_separation)))
            return AltitudeConverter(ConstantSeparation(fallback_separation)), warning
    return AltitudeConverter(ConstantSeparation(fallback_separation)), None
