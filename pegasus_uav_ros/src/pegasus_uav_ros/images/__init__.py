"""The drone's image acquisition (thesis section 3.3.4), pure logic without rospy.

- :mod:`.server`: the REQUEST/REPLY/PKT/ERR image server, one buffer per request cycle, and its UDP loop;
- :mod:`.capture`: a camera frame paired with the nearest GPS fix and heading, JPEG-encoded with EXIF;
- :mod:`.exif`: EXIF geotag and camera tags (piexif);
- :mod:`.geoid`: ellipsoid height to height above mean sea level (pyproj's EGM96 grid, or a constant);
- :mod:`.history`, :mod:`.frames`: the short GPS/heading history and the frame latch.
"""
