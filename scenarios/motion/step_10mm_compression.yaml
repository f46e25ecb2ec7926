# A 10 mm lateral step during a compression: the arm shifts at 14 s of robot time of the exam's
# controller, over 0.3 s, and stays there. Meant to fall in the first site's compression–release
# of `robdvt exam` on the default phantom; the exam's own times are its EXAM_EVENT records in
# exam.lcmlog (site_start, compress, release), and `at` moves the step to another phase.
motion:
  - {at: 14.0, step: {translate: [0.0, 0.010, 0.0]}, duration: 0.3}
