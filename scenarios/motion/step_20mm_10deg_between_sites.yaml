# 20 mm lateral and 10° about the vertical (about the arm's own frame: its origin at the proximal
# end on the table) between sites, over 1 s from 25 s of robot time of the exam's controller.
# Meant to fall while the probe is lifted between two sites of `robdvt exam` on the default
# phantom (the exam's EXAM_EVENT records in exam.lcmlog give its times; `at` moves the step).
motion:
  - {at: 25.0, step: {translate: [0.0, 0.020, 0.0], rotate_deg: [0.0, 0.0, 10.0]}, duration: 1.0}
