"""pegasus_fov: field of view and ground footprint of a camera at a flight height (thesis section 3.3.6).

Logs theta_x, theta_y (degrees), the ground footprint x * y (metres) and the ground sampling distance
(cm/pixel), stores them as private parameters for scripts, and exits; a bad input ends with an error
message and exit status 1.

:ROS Parameters:
    ``~camera_file`` (str, required): camera_calibration YAML file.
    ``~height`` (float, required): flight height above ground in metres; ``~dist`` is accepted as an
    alias (the original's name).
    ``~front_overlap``, ``~side_overlap`` (float, %, optional): also log the viewpoint spacing for these
    overlaps (QGroundControl's formula), as the planner would use it.
:Results (private parameters set on success):
    ``~theta_x_deg``, ``~theta_y_deg``, ``~footprint_x_m``, ``~footprint_y_m``, ``~gsd_cm_per_px``,
    and ``~spacing_along_m``, ``~spacing_across_m`` when overlaps are given.
"""
import sys

import rospy

from pegasus_uav_ros.camera import CalibrationError, fov_report, load_calibration, viewpoint_spacing


class FovError(ValueError):
    pass


def compute(camera_file, height, front_overlap=None, side_overlap=None):
    """The report and the log lines for one calibration file and height (no ROS involved)."""
    if height is None:
        raise FovError('no height given: set _height:=<metres> (or _dist)')
    try:
        height = float(height)
    except (TypeError, ValueError):
        raise FovError('height %r is not a number' % (height,))
    if not height > 0 or height != height or height == float('inf'):
        raise FovError('height must be a positive number of metres, got %r' % height)
    calibration = load_calibration(camera_file)
    report = fov_report(calibration, height)
    results = {
        'theta_x_deg': report.theta_x_deg, 'theta_y_deg': report.theta_y_deg,
        'footprint_x_m': report.footprint_x_m, 'footprint_y_m': report.footprint_y_m,
        'gsd_cm_per_px': max(report.gsd_x_cm, report.gsd_y_cm),
    }
    lines = [
        'camera %s (%d x %d, fx %.3f, fy %.3f) at %.2f m:' % (calibration.camera_name, calibration.width,
                                                              calibration.height, calibration.fx, calibration.fy,
                                                              height),
        'field of view: theta_x %.2f deg, theta_y %.2f deg' % (report.theta_x_deg, report.theta_y_deg),
        'ground footprint: x %.2f m x y %.2f m' % (report.footprint_x_m, report.footprint_y_m),
        'ground sampling distance: %.2f cm/px across, %.2f cm/px along' % (report.gsd_x_cm, report.gsd_y_cm),
    ]
    if front_overlap is not None or side_overlap is not None:
        along, across = viewpoint_spacing(calibration, height, front_overlap or 0.0, side_overlap or 0.0)
        results.update(spacing_along_m=along, spacing_across_m=across)
        lines.append('viewpoint spacing for %.0f%% front / %.0f%% side overlap: %.2f m along, %.2f m across'
                     % (front_overlap or 0.0, side_overlap or 0.0, along, across))
    return results, lines


def main():
    rospy.init_node('pegasus_fov')
    camera_file = rospy.get_param('~camera_file', None)
    height = rospy.get_param('~height', rospy.get_param('~dist', None))
    front = rospy.get_param('~front_overlap', None)
    side = rospy.get_param('~side_overlap', None)
    try:
        results, lines = compute(camera_file, height, front, side)
    except (FovError, CalibrationError, ValueError) as exc:
        rospy.logfatal('pegasus_fov: %s', exc)
        sys.exit(1)
    for line in lines:
        rospy.loginfo(line)
    for key, value in results.items():
        rospy.set_param('~' + key, float(value))


if __name__ == '__main__':
    main()
