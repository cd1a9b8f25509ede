"""Camera geometry: calibration files (camera_calibration YAML) and the field-of-view maths (pure Python)."""
from .calibration import CalibrationError, CameraCalibration, load_calibration  # noqa: F401
from .fov import (field_of_view, footprint, ground_sampling_distance, viewpoint_spacing,  # noqa: F401
                  FovReport, fov_report)
