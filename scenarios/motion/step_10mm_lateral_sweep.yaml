# A 10 mm lateral step (along the arm's y: across the vein) during a sweep: the arm shifts at 25 s
# of robot time over 0.3 s (minimum-jerk, peak 62.5 mm/s) and stays there. `robdvt sweep` on the
# default phantom sweeps its path at 15 mm/s from about 17 s to 37 s of robot time (after tare,
# the move to the path's start and landing).
motion:
  - {at: 25.0, step: {translate: [0.0, 0.010, 0.0]}, duration: 0.3}
