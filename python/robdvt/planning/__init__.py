"""Scan-path planning from sensor data (`robdvt plan`): the survey RGBD frame, the coarse skeleton
path, the sweeps beside seg serve and the fine path over the vein's centre line."""
