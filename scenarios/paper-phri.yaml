# The paper's pHRI experiment (Huang et al. 2024, Sec. V-C, Figs. 9–10, Table I) for the simulated
# clinician (python/robdvt/sim/operator.py documents every field). First the clinician moves the
# probe along the path virtual fixture between sections (Fig. 9: segments 1–4), then performs the
# compression–release test at three sites a, b, c, twice each (Fig. 10).
name: paper-phri
seed: 2024
style: expert                  # expert | novice | hurried (robdvt bench vf --styles runs each)
start: {s: 0.15, force: 3.0}   # landed here; INTERACT starts with f_d = 3 N
hand:
  cruise_speed: 0.012          # m/s along the path between sites
  cruise_spread: 0.1
  approach_time: 0.6           # s: slows down as remaining / 0.6 s near a site
  force_rate: 3.0              # N/s the clinician raises and lowers f_d at
  force_approach_time: 0.4
  threshold_margin: 0.15       # N above each dead zone of its first push
  push_force: 3.0              # N, the most it pushes along the path
  press_force: 4.0             # N, the most it presses along the probe axis (Eq. 8 reads ±4 N)
  lateral_fraction: 0.15       # of every push, across the path
  twist_per_newton: 0.01       # N·m about the probe axis per N of push
  rise_time: 0.4               # s, 10–90 % of the hand's response: corrections at about 1 Hz
  reaction_delay: 0.15
  site_tolerance: 0.002
  force_tolerance: 0.3
  dwell: 1.0
  pedal_delay: 0.3
  tremor: {amplitude: 0.15, band: [8, 12]}
steps:
  # Fig. 9: moving between sections
  - move: 0.40
  - move: 0.65
  - move: 0.85
  - move: 0.55
  # Fig. 10: compression–release at a, b, c
  - compress: {at: 0.30, peak: 8.0, rest: 3.0, cycles: 2}
  - compress: {at: 0.50, peak: 8.0, rest: 3.0, cycles: 2}
  - compress: {at: 0.75, peak: 8.0, rest: 3.0, cycles: 2}
