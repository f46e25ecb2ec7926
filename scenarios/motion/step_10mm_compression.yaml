# A 10 mm lateral step during a compression: in `robdvt exam` on the default phantom the first
# site's compression–release runs at about 12–16 s of robot time (after seg serve's first
# observation, the path, tare and landing); the arm shifts at 14 s over 0.3 s and stays there.
motion:
  - {at: 14.0, step: {translate: [0.0, 0.010, 0.0]}, duration: 0.3}
