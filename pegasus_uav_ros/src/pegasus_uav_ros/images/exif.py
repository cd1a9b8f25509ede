"""EXIF geotags and camera tags of the images the drone sends (piexif; pure Python, no rospy).

What photo tools and OpenDroneMap read: GPS latitude/longitude with their N/S and E/W references, GPSAltitude
above mean sea level with its reference (0 above, 1 below), GPS date and time stamp (UTC), GPSImgDirection
(the drone's heading, degrees clockwise from true north), DateTimeOriginal (UTC, with OffsetTimeOriginal
"+00:00" and SubSecTimeOriginal), Make, Model, FocalLength (mm, when the sensor width is known),
FocalLengthIn35mmFilm (36 mm x fx / image width) and the image size.
"""
import collections
import datetime
import math

import piexif

#: Denominators of the EXIF rationals: 1e-6 arc second, 1 mm of altitude, 1e-3 s and 1e-3 degree.
SECONDS_DENOMINATOR = 1000000
ALTITUDE_DENOMINATOR = 1000
TIME_DENOMINATOR = 1000
DIRECTION_DENOMINATOR = 1000
FOCAL_DENOMINATOR = 1000
#: The width of a 35 mm film frame, the reference of FocalLengthIn35mmFilm.
FILM_35MM_WIDTH_MM = 36.0

#: Where an image was taken: degrees (WGS 84), metres above mean sea level, UTC seconds since the epoch of the
#: fix, and the heading in degrees clockwise from true north (``None`` where unknown).
GeoTag = collections.namedtuple('GeoTag', 'latitude longitude altitude_msl fix_time heading_deg')
GeoTag.__new__.__defaults__ = (None, None)

#: What the EXIF says about the camera. ``fx`` in pixels, ``sensor_width_mm`` 0 or ``None`` if unknown.
CameraTags = collections.namedtuple('CameraTags', 'make model fx width height sensor_width_mm')
CameraTags.__new__.__defaults__ = (None,)


class ExifError(ValueError):
    """A geotag or camera description that cannot be written (NaN, out of range)."""


def _rational(value, denominator):
    return (int(round(abs(float(value)) * denominator)), denominator)


def degrees_to_dms(value):
    """((d, 1), (m, 1), (s * 1e6, 1e6)) of ``abs(value)``, carrying rounding into minutes and degrees."""
    micro_seconds = int(round(abs(float(value)) * 3600.0 * SECONDS_DENOMINATOR))
    degrees, rest = divmod(micro_seconds, 3600 * SECONDS_DENOMINATOR)
    minutes, seconds = divmod(rest, 60 * SECONDS_DENOMINATOR)
    return ((degrees, 1), (minutes, 1), (seconds, SECONDS_DENOMINATOR))


def dms_to_degrees(dms, ref):
    """The signed degrees of an EXIF (d, m, s) rational triple and its 'N'/'S'/'E'/'W' reference."""
    degrees, minutes, seconds = [float(n) / float(d) for n, d in dms]
    value = degrees + minutes / 60.0 + seconds / 3600.0
    if isinstance(ref, bytes):
        ref = ref.decode('ascii')
    return -value if ref.strip('\x00').upper() in ('S', 'W') else value


def focal_length_35mm(fx, width):
    """FocalLengthIn35mmFilm: the focal length giving the same horizontal field of view on 36 mm film."""
    return FILM_35MM_WIDTH_MM * float(fx) / float(width)


def _utc(seconds):
    return datetime.datetime.fromtimestamp(float(seconds), tz=datetime.timezone.utc)


def gps_ifd(tag):
    """The GPS IFD (piexif dict) for a :class:`GeoTag`."""
    lat, lon, alt = float(tag.latitude), float(tag.longitude), float(tag.altitude_msl)
    if not all(math.isfinite(v) for v in (lat, lon, alt)):
        raise ExifError('geotag with a non-finite value: %r' % (tag,))
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise ExifError('latitude %.9f / longitude %.9f out of range' % (lat, lon))
    ifd = {
        piexif.GPSIFD.GPSVersionID: (2, 3, 0, 0),
        piexif.GPSIFD.GPSLatitudeRef: b'N' if lat >= 0 else b'S',
        piexif.GPSIFD.GPSLatitude: degrees_to_dms(lat),
        piexif.GPSIFD.GPSLongitudeRef: b'E' if lon >= 0 else b'W',
        piexif.GPSIFD.GPSLongitude: degrees_to_dms(lon),
        piexif.GPSIFD.GPSAltitudeRef: 0 if alt >= 0 else 1,
        piexif.GPSIFD.GPSAltitude: _rational(alt, ALTITUDE_DENOMINATOR),
        piexif.GPSIFD.GPSMapDatum: b'WGS-84',
    }
    if tag.fix_time is not None and math.isfinite(float(tag.fix_time)):
        when = _utc(tag.fix_time)
        seconds = when.second + when.microsecond / 1e6
        ifd[piexif.GPSIFD.GPSTimeStamp] = ((when.hour, 1), (when.minute, 1), _rational(seconds, TIME_DENOMINATOR))
        ifd[piexif.GPSIFD.GPSDateStamp] = when.strftime('%Y:%m:%d').encode('ascii')
    if tag.heading_deg is not None and math.isfinite(float(tag.heading_deg)):
        heading = float(tag.heading_deg) % 360.0
        ifd[piexif.GPSIFD.GPSImgDirectionRef] = b'T'
        milli_degrees = int(round(heading * DIRECTION_DENOMINATOR)) % (360 * DIRECTION_DENOMINATOR)
        ifd[piexif.GPSIFD.GPSImgDirection] = (milli_degrees, DIRECTION_DENOMINATOR)
    return ifd


def build_exif(geotag, camera, taken_at):
    """The piexif dict for one image: ``taken_at`` is the frame's UTC time in seconds since the epoch."""
    if camera.width <= 0 or camera.height <= 0:
        raise ExifError('image size %r x %r is not positive' % (camera.width, camera.height))
    when = _utc(taken_at)
    stamp = when.strftime('%Y:%m:%d %H:%M:%S').encode('ascii')
    zeroth = {
        piexif.ImageIFD.Make: str(camera.make or '').encode('utf-8'),
        piexif.ImageIFD.Model: str(camera.model or '').encode('utf-8'),
        piexif.ImageIFD.ImageWidth: int(camera.width),
        piexif.ImageIFD.ImageLength: int(camera.height),
        piexif.ImageIFD.Orientation: 1,
        piexif.ImageIFD.DateTime: stamp,
        piexif.ImageIFD.Software: b'pegasus_image_publisher',
    }
    exif = {
        piexif.ExifIFD.DateTimeOriginal: stamp,
        piexif.ExifIFD.DateTimeDigitized: stamp,
        piexif.ExifIFD.OffsetTimeOriginal: b'+00:00',
        piexif.ExifIFD.SubSecTimeOriginal: ('%03d' % (when.microsecond // 1000)).encode('ascii'),
        piexif.ExifIFD.PixelXDimension: int(camera.width),
        piexif.ExifIFD.PixelYDimension: int(camera.height),
    }
    if camera.fx is not None:
        fx = float(camera.fx)
        if not (math.isfinite(fx) and fx > 0):
            raise ExifError('fx %r is not a positive focal length in pixels' % camera.fx)
        exif[piexif.ExifIFD.FocalLengthIn35mmFilm] = int(round(focal_length_35mm(fx, camera.width)))
        sensor = float(camera.sensor_width_mm or 0.0)
        if math.isfinite(sensor) and sensor > 0:
            exif[piexif.ExifIFD.FocalLength] = _rational(fx * sensor / camera.width, FOCAL_DENOMINATOR)
            # Focal plane resolution in pixels per centimetre (unit 3): the sensor width for tools that need it.
            exif[piexif.ExifIFD.FocalPlaneXResolution] = _rational(camera.width / (sensor / 10.0), 1000)
            exif[piexif.ExifIFD.FocalPlaneYResolution] = _rational(camera.width / (sensor / 10.0), 1000)
            exif[piexif.ExifIFD.FocalPlaneResolutionUnit] = 3
    ifds = {'0th': zeroth, 'Exif': exif, '1st': {}, 'thumbnail': None}
    if geotag is not None:
        ifds['GPS'] = gps_ifd(geotag)
    return ifds


def insert_exif(jpeg, geotag, camera, taken_at):
    """The JPEG ``jpeg`` (bytes) with the EXIF of :func:`build_exif` inserted."""
    if not jpeg.startswith(b'\xff\xd8'):
        raise ExifError('not a JPEG (no SOI marker)')
    import io
    out = io.BytesIO()
    piexif.insert(piexif.dump(build_exif(geotag, camera, taken_at)), bytes(jpeg), out)
    return out.getvalue()


def read_geotag(jpeg):
    """The :class:`GeoTag` in a JPEG's EXIF (piexif), or ``None`` if it has no GPS position."""
    try:
        gps = piexif.load(bytes(jpeg)).get('GPS') or {}
    except Exception as exc:  # piexif raises ValueError, struct.error, ... on broken EXIF
        raise ExifError('unreadable EXIF: %s' % exc)
    try:
        lat = dms_to_degrees(gps[piexif.GPSIFD.GPSLatitude], gps[piexif.GPSIFD.GPSLatitudeRef])
        lon = dms_to_degrees(gps[piexif.GPSIFD.GPSLongitude], gps[piexif.GPSIFD.GPSLongitudeRef])
    except KeyError:
        return None
    alt = None
    if piexif.GPSIFD.GPSAltitude in gps:
        n, d = gps[piexif.GPSIFD.GPSAltitude]
        alt = float(n) / float(d) * (-1.0 if gps.get(piexif.GPSIFD.GPSAltitudeRef, 0) == 1 else 1.0)
    heading = None
    if piexif.GPSIFD.GPSImgDirection in gps:
        n, d = gps[piexif.GPSIFD.GPSImgDirection]
        heading = float(n) / float(d)
    fix_time = None
    if piexif.GPSIFD.GPSDateStamp in gps and piexif.GPSIFD.GPSTimeStamp in gps:
        try:
            date = datetime.datetime.strptime(gps[piexif.GPSIFD.GPSDateStamp].decode('ascii'), '%Y:%m:%d')
            h, m, s = [float(n) / float(d) for n, d in gps[piexif.GPSIFD.GPSTimeStamp]]
            fix_time = date.replace(tzinfo=datetime.timezone.utc).timestamp() + h * 3600 + m * 60 + s
        except (ValueError, ZeroDivisionError):
            fix_time = None
    return GeoTag(lat, lon, alt, fix_time, heading)
