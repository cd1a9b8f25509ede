"""PROJ's data for pyproj: Debian's pyproj run from a virtualenv looks for proj.db (and the geoid grids) under
the virtualenv's prefix, not where Debian's proj-data installed them. Call :func:`use_system_proj_data` before
the first ``import pyproj`` of a process (``./pegasus`` also exports PROJ_DATA)."""
import os

#: Where Debian (and most Unix builds) install PROJ's data.
SYSTEM_PROJ_DATA_DIRS = ('/usr/share/proj', '/usr/local/share/proj')


def use_system_proj_data():
    """Point PROJ_DATA at the system's PROJ data unless PROJ_DATA/PROJ_LIB is set; return the directory used."""
    current = os.environ.get('PROJ_DATA') or os.environ.get('PROJ_LIB')
    if current:
        return current
    for directory in SYSTEM_PROJ_DATA_DIRS:
        if os.path.isfile(os.path.join(directory, 'proj.db')):
            os.environ['PROJ_DATA'] = directory
            return directory
    return None
