# A 10 mm lateral step (along the arm's y: across the vein) during a sweep: `robdvt sweep` on the
# default phantom is in SWEEP from about 5 s to 16 s of robot time (15 mm/s over its path), so the
# arm shifts at 10 s, over 0.3 s (minimum-jerk, peak 62.5 mm/s), and stays there.
motion:
  - {at: 10.0, step: {translate: [0.0, 0.010, 0.0]}, duration: 0.3}
