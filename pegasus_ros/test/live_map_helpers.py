"""Shared by the live map tests: the simulated camera, feeding images at a mission's pace, and the true ground
position of image pixels (from the survey simulator's truth)."""
import os
import threading
import time

import numpy as np

from pegasus_ros.live_map import mosaic
from pegasus_ros.live_map.cli import lower_priority

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIM_CAMERA = os.path.join(ROOT, 'pegasus_uav_ros', 'calibration', 'sim_camera.yaml')


def feed(live, paths, interval=0.3):
    """add_image each path ``interval`` seconds apart while a worker thread runs refine_step (as the node);
    returns the outcomes."""
    stop = threading.Event()

    def work():
        lower_priority(live.config.worker_nice)
        while not stop.is_set():
            if not live.refine_step():
                stop.wait(0.05)
    worker = threading.Thread(target=work, daemon=True)
    worker.start()
    outcomes = []
    try:
        for path in paths:
            outcomes.append(live.add_image(path))
            time.sleep(interval)
    finally:
        stop.set()
        worker.join()
    return outcomes


def true_ground(truth_row, intrinsics, pixels, ground_z=0.0):
    """(N, 2) true ground points (world ENU) seen at ``pixels`` by the simulated camera of ``truth_row``."""
    R = np.array(truth_row['R_wc'])
    C = np.array(truth_row['position'])
    rays = np.column_stack([pixels, np.ones(len(pixels))]) @ np.linalg.inv(mosaic.camera_matrix(intrinsics)).T @ R.T
    t = (ground_z - C[2]) / rays[:, 2]
    return C[:2] + t[:, None] * rays[:, :2]


def placement_errors(live, truth):
    """Distances (m) between where the mosaic puts a 5 x 5 grid of pixels of each accepted image and where the
    simulated camera truly saw them (the scene's ground is the plane z = 0 of the world frame)."""
    errors = []
    for row in truth:
        H = live.image_homography(row['name'])
        if H is None:
            continue
        intrinsics = next(s.record.intrinsics for s in live.images if s.name == row['name'])
        u, v = np.meshgrid(np.linspace(40, intrinsics.width - 40, 5), np.linspace(40, intrinsics.height - 40, 5))
        pixels = np.column_stack([u.ravel(), v.ravel()])
        errors.extend(np.linalg.norm(mosaic.apply_homography(H, pixels) - true_ground(row, intrinsics, pixels),
                                     axis=1))
    return np.array(errors)
