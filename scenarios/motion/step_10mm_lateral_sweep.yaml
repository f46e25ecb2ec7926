# A 10 mm lateral step (along the arm's y: across the vein) during a sweep: the arm shifts at 10 s
# of robot time over 0.3 s (minimum-jerk, peak 62.5 mm/s) and stays there. `robdvt sweep` on the
# default phantom is then in SWEEP (tare, hover, land and a sweep of its path at 15 mm/s).
motion:
  - {at: 10.0, step: {translate: [0.0, 0.010, 0.0]}, duration: 0.3}
