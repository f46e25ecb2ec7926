# 20 mm lateral and 10° about the vertical (about the arm's own frame: its origin at the proximal
# end on the table) between sites: the arm moves while the probe is lifted between the exam's
# second and third site (about 25 s of robot time on the default phantom), over 1 s.
motion:
  - {at: 25.0, step: {translate: [0.0, 0.020, 0.0], rotate_deg: [0.0, 0.0, 10.0]}, duration: 1.0}
