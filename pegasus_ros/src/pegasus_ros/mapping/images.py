"""The input of the map builder: a folder of geotagged JPEG images, and their cameras (no ROS).

Images are read, never written. Each image needs a GPS position in its EXIF; its camera comes from a
camera_calibration file (per drone namespace ``<ns>-<i>.jpeg`` or one for all) or, without one, from the
EXIF focal length (FocalLength with the focal plane resolution, else FocalLengthIn35mmFilm). The map builder
never lets structure from motion guess the focal length: an image without either gets a clear error.
"""
import collections
import os
import re

import numpy as np
import piexif

from pegasus_uav_ros.camera import CalibrationError, load_calibration
from pegasus_uav_ros.images.exif import FILM_35MM_WIDTH_MM, ExifError, read_geotag

JPEG_SUFFIXES = ('.jpg', '.jpeg', '.JPG', '.JPEG')
NAME_PATTERN = re.compile(r'^(?P<ns>.+)-(?P<index>\d+)\.jpe?g$', re.IGNORECASE)
#: Focal-plane resolution units of EXIF: 2 inch, 3 centimetre, 4 millimetre (value: millimetres per unit).
_RESOLUTION_UNIT_MM = {2: 25.4, 3: 10.0, 4: 1.0}


class MapInputError(ValueError):
    """Input the map builder cannot use: the message says which file and why."""


def parse_origin(text):
    """(latitude, longitude, altitude) of a command line's ``LAT,LON,ALT``; None for None."""
    if text is None:
        return None
    try:
        lat, lon, alt = [float(v) for v in text.split(',')]
    except ValueError:
        raise MapInputError('--origin must be LAT,LON,ALT, got %r' % text)
    return (lat, lon, alt)


#: One pinhole camera: focal lengths and principal point in pixels (OpenCV's convention, as in calibration files:
#: the centre of the first pixel is (0, 0)), image size, distortion (OpenCV order, empty for rectified images)
#: and where it came from.
Intrinsics = collections.namedtuple('Intrinsics', 'fx fy cx cy width height distortion source')


def namespace_of(name):
    """The drone namespace of ``<ns>-<i>.jpeg`` (``None`` for other names)."""
    match = NAME_PATTERN.match(os.path.basename(name))
    return match.group('ns') if match else None


def _rational(value):
    n, d = value
    return float(n) / float(d) if d else float('nan')


def exif_intrinsics(exif, width, height):
    """The pinhole camera an image's EXIF describes (principal point at the centre), or ``None``."""
    ifd = exif.get('Exif') or {}
    source = None
    fx = None
    focal = ifd.get(piexif.ExifIFD.FocalLength)
    resolution = ifd.get(piexif.ExifIFD.FocalPlaneXResolution)
    unit = _RESOLUTION_UNIT_MM.get(ifd.get(piexif.ExifIFD.FocalPlaneResolutionUnit, 2))
    exif_width = ifd.get(piexif.ExifIFD.PixelXDimension) or width
    if focal and resolution and unit:
        focal_mm, pixels_per_unit = _rational(focal), _rational(resolution)
        if focal_mm > 0 and pixels_per_unit > 0:
            fx = focal_mm * pixels_per_unit / unit * float(width) / float(exif_width)
            source = 'EXIF FocalLength'
    if fx is None:
        f35 = ifd.get(piexif.ExifIFD.FocalLengthIn35mmFilm)
        if f35:
            fx = float(f35) * float(width) / FILM_35MM_WIDTH_MM
            source = 'EXIF FocalLengthIn35mmFilm'
    if fx is None or not np.isfinite(fx) or fx <= 0:
        return None
    return Intrinsics(fx, fx, 0.5 * (width - 1), 0.5 * (height - 1), int(width), int(height), (), source)


def calibration_intrinsics(calibration, width, height, rectified=True, source=''):
    """The camera of an image of ``width`` x ``height`` taken with ``calibration``.

    Rectified images (image_proc's image_rect, the rectifier's output) are pinhole images of the projection
    matrix P with no distortion; raw images are the camera matrix K with the file's distortion. A different
    image size of the same aspect ratio scales the intrinsics (a resized image); any other size is an error.
    """
    if rectified and calibration.P is not None and calibration.P[0, 0] > 0 and calibration.P[1, 1] > 0:
        fx, fy, cx, cy = calibration.P[0, 0], calibration.P[1, 1], calibration.P[0, 2], calibration.P[1, 2]
        distortion = ()
    else:
        fx, fy, cx, cy = calibration.fx, calibration.fy, calibration.cx, calibration.cy
        distortion = tuple(float(v) for v in calibration.D) if np.any(calibration.D != 0) else ()
    sx, sy = float(width) / calibration.width, float(height) / calibration.height
    if abs(sx - sy) > 1e-3 * max(sx, sy):
        raise MapInputError('%s: calibration for %d x %d images, but the images are %d x %d'
                            % (source or calibration.camera_name, calibration.width, calibration.height, width,
                               height))
    return Intrinsics(fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5, int(width), int(height),
                      distortion, 'calibration %s' % (source or calibration.camera_name))


ImageRecord = collections.namedtuple('ImageRecord', 'name path latitude longitude altitude heading width height '
                                                    'intrinsics')


def _jpeg_size(data, path):
    """(width, height) from the JPEG's frame header (SOFn marker), without decoding the image."""
    if not data.startswith(b'\xff\xd8'):
        raise MapInputError('%s is not a JPEG image' % path)
    size = None
    i = 2
    while i + 9 < len(data):
        if data[i] != 0xFF:
            break
        marker = data[i + 1]
        length = (data[i + 2] << 8) + data[i + 3]
        if marker in (0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF):
            size = ((data[i + 7] << 8) + data[i + 8], (data[i + 5] << 8) + data[i + 6])
            break
        i += 2 + length
    if size is None or size[0] <= 0 or size[1] <= 0:
        raise MapInputError('%s: no JPEG frame header (truncated or not a JPEG)' % path)
    return size


def parse_camera_files(specs):
    """``['path', 'uav1=path', ...]`` -> {namespace or None: CameraCalibration}; None is the default."""
    cameras = {}
    for spec in specs or ():
        key, path = (spec.split('=', 1) if '=' in spec and not os.path.exists(spec) else (None, spec))
        try:
            cameras[key] = (load_calibration(path), path)
        except CalibrationError as exc:
            raise MapInputError(str(exc))
    return cameras


class ImageRejected(MapInputError):
    """One image the map cannot use; ``reason`` is a short key (:data:`REJECT_REASONS`), the message says why."""

    def __init__(self, reason, message):
        MapInputError.__init__(self, message)
        self.reason = reason


#: The reasons :func:`read_image_record` rejects an image for.
REJECT_REASONS = ('unreadable', 'corrupt_jpeg', 'bad_exif', 'no_geotag', 'camera_mismatch', 'no_focal_length')


def read_image_record(path, camera_files=None, rectified=True, data=None):
    """The :class:`ImageRecord` of one JPEG (``data``: its bytes, if already read); :class:`ImageRejected`
    with the reason otherwise. ``camera_files``: as :func:`parse_camera_files` returns."""
    name = os.path.basename(path)
    if data is None:
        try:
            with open(path, 'rb') as stream:
                data = stream.read()
        except OSError as exc:
            raise ImageRejected('unreadable', 'cannot read %s: %s' % (path, exc))
    try:
        width, height = _jpeg_size(data, path)
    except MapInputError as exc:
        raise ImageRejected('corrupt_jpeg', str(exc))
    try:
        tag = read_geotag(data)
        exif = piexif.load(data)
    except (ExifError, ValueError) as exc:
        raise ImageRejected('bad_exif', '%s: %s' % (path, exc))
    if tag is None or tag.altitude_msl is None:
        raise ImageRejected('no_geotag', '%s has no GPS position (latitude, longitude, altitude) in its EXIF'
                            % path)
    cameras = camera_files or {}
    calibration = cameras.get(namespace_of(name), cameras.get(None))
    if calibration is not None:
        try:
            intrinsics = calibration_intrinsics(calibration[0], width, height, rectified, calibration[1])
        except MapInputError as exc:
            raise ImageRejected('camera_mismatch', str(exc))
    else:
        intrinsics = exif_intrinsics(exif, width, height)
    if intrinsics is None:
        raise ImageRejected('no_focal_length', '%s: no focal length (no camera file, no EXIF focal length)' % path)
    return ImageRecord(name, path, tag.latitude, tag.longitude, tag.altitude_msl, tag.heading_deg, width, height,
                       intrinsics)


def scan_images(folder, camera_files=None, rectified=True, require_gps=True):
    """The :class:`ImageRecord` of every JPEG in ``folder`` (sorted by name).

    ``camera_files``: as :func:`parse_camera_files` returns. :class:`MapInputError` for a missing or empty
    folder, unreadable images, images without a GPS position (listed), or without any focal length."""
    if not folder or not os.path.isdir(folder):
        raise MapInputError('image folder %r does not exist' % (folder,))
    names = sorted(n for n in os.listdir(folder) if n.endswith(JPEG_SUFFIXES) and not n.startswith('.'))
    if not names:
        raise MapInputError('image folder %s holds no JPEG images (*.jpg, *.jpeg)' % folder)
    records, without_gps, without_focal = [], [], []
    for name in names:
        try:
            records.append(read_image_record(os.path.join(folder, name), camera_files, rectified))
        except ImageRejected as exc:
            if exc.reason == 'no_geotag':
                without_gps.append(name)
            elif exc.reason == 'no_focal_length':
                without_focal.append(name)
            else:
                raise
    if without_gps and require_gps:
        raise MapInputError('%d of %d images have no GPS position (latitude, longitude, altitude) in their EXIF: %s'
                            % (len(without_gps), len(names), ', '.join(without_gps[:10])
                               + (' ...' if len(without_gps) > 10 else '')))
    if without_focal:
        raise MapInputError('no focal length for %d images (%s): pass --camera-file with the camera_calibration '
                            'YAML, or write FocalLength/FocalLengthIn35mmFilm into the EXIF'
                            % (len(without_focal), ', '.join(without_focal[:5])))
    if not records:
        raise MapInputError('no usable images in %s' % folder)
    return records
