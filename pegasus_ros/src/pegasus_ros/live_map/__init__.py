"""The live map: a georeferenced mosaic, a refined structure-from-motion map and the final map, built while the
images arrive (no ROS). :class:`engine.LiveMap` is the engine, :mod:`cli` its ``--watch`` command."""
