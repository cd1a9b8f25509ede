"""Every default of the live map in one place (:class:`LiveMapConfig`)."""
import dataclasses


@dataclasses.dataclass
class LiveMapConfig(object):
    """Settings of :class:`pegasus_ros.live_map.engine.LiveMap` (metres, seconds, pixels)."""
    # live mosaic
    mosaic_gsd_m: float = 0.1              # mosaic pixel size on the ground
    mosaic_period_s: float = 1.0           # mosaic.tif is replaced at most this often
    tile_px: int = 256                     # the mosaic grows by square tiles of this many pixels
    max_mosaic_tiles: int = 600            # 600 tiles of 256 x 256 x 16 bytes: 600 MiB of accumulators at most
    max_mosaic_pixels: int = 40_000_000    # the written raster (4 bytes a pixel) never exceeds this
    assumed_height_m: float = 30.0         # without an origin: the ground lies this far below the first image
    # bounds and bad input
    max_images: int = 500                  # images beyond this are refused ('too_many_images')
    max_image_pixels: int = 4096 * 3072    # larger images are refused ('too_large')
    max_distance_m: float = 3000.0         # without a region: images further from the origin are refused
    region_margin_m: float = 100.0         # with a region: images further outside it are refused
    # refinement of the mosaic by image-to-image alignment
    align: bool = True                     # align each new image to its overlapping neighbours
    align_width_px: int = 320              # images are downscaled to this width for features
    align_features: int = 1500             # ORB features per image
    align_min_inliers: int = 25            # a neighbour with fewer RANSAC inliers is not used
    align_ransac_px: float = 3.0           # RANSAC threshold at the downscaled size
    align_neighbours: int = 6              # at most this many overlapping neighbours per image
    gps_sigma_m: float = 2.0               # horizontal GPS uncertainty (the prior of the alignment)
    shape_sigma: float = 0.05              # uncertainty of scale and rotation (height and heading errors)
    tie_sigma_m: float = 0.1               # uncertainty of a tie point between two images on the ground
    tie_outlier_m: float = 0.5             # tie points disagreeing by more are dropped (wrong match, relief)
    adjust_period_s: float = 5.0           # the whole mosaic is re-adjusted and redrawn at most this often
    # refined map (incremental structure from motion)
    refine: bool = True                    # run incremental structure from motion in refine_step()
    refine_period_s: float = 10.0          # the refined orthophoto/DSM is refreshed at most this often
    refined_gsd_m: float = 0.2             # orthophoto pixel size of the refreshes (the final map: the images')
    neighbour_radius_m: float = 40.0       # images closer than this by GPS are matched
    sfm_neighbours: int = 8                # ... but at most this many earlier images per image
    max_features: int = 1024               # SIFT features per image (the builder: 4096; matching costs ~ the square)
    threads: int = 2                       # threads of feature extraction/matching/mapping during the flight
    worker_nice: int = 10                  # the refine worker's niceness: the flight's processes come first
    # coverage feedback
    viewpoint_match_m: float = 5.0         # an image belongs to the planned viewpoint within this distance
    # --watch
    watch_poll_s: float = 0.2              # the folder is polled this often
    rectified: bool = True                 # the images are rectified (calibration P), else raw (K and D)
