"""Headless flight simulation: the simulated drone (mavros-compatible) and the simulated downward camera."""
