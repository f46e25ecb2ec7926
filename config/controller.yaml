# robdvt controller parameters. SI units. Loaded and validated once at start-up
# (cpp/src/loop/controller_config.cpp): unknown fields and out-of-range values are errors.
# The control period is the robot's (1 kHz), not a parameter.
tau_rate_max: 1000.0     # N·m/s, Franka's torque-rate limit (safety filter)

hold:                    # joint impedance about the held configuration
  stiffness: [600, 600, 600, 600, 250, 150, 50]   # N·m/rad
  damping: [50, 50, 50, 20, 20, 20, 10]           # N·m·s/rad

move:                    # Cartesian impedance of the probe frame P (paper Sec. III-A)
  stiffness: [1200, 1200, 1200, 90, 90, 90]       # N/m ×3, N·m/rad ×3
  damping_ratio: 0.8
  nullspace_stiffness: 10.0                       # N·m/rad
  nullspace_damping: 10.0                         # N·m·s/rad: ζ ≈ 0.8 for ~1 kg·m² (2.0 let a transit
                                                  # through the shoulder singularity whip joints 1/3 at 2 rad/s)
  max_linear_speed: 0.10                          # m/s, peak of the min-jerk reference
  max_angular_speed: 0.5                          # rad/s
  min_duration: 0.5                               # s
  max_linear_acceleration: 0.1                    # m/s², of the min-jerk reference
  max_angular_acceleration: 0.5                   # rad/s²
  max_posture_joint_speed: 0.25                   # of each joint's velocity limit: the most a transit's change of
                                                  # posture (null-space reference, same time law) may ask

joint_limits:            # null-space repulsion in every Cartesian mode (robot/joint_limits.h)
  avoidance_zone: 0.2                             # rad from a limit where it starts
  avoidance_stiffness: [40, 40, 40, 40, 10, 10, 10]   # N·m/rad

contact:                 # LAND / SWEEP: hybrid force/motion control (paper Eq. 1)
  stiffness: [1200, 1200, 1200, 90, 90, 90]       # K_p^c: N/m ×3, N·m/rad ×3 (diagonal in P)
  damping_ratio: 0.8
  nullspace_stiffness: 5.0                        # K_p^q, N·m/rad (damping ratio 0.8) towards the path plan's
                                                  # posture at s (the paper: 1e-3 towards the start posture,
                                                  # which let the redundancy drift into the wrist limits)
  approach_speed: 0.015                           # v_0 of Eq. 5, m/s
  landing_law: spring_lead                        # paper: Eq. 4–5 alone; spring_lead: Eq. 4–5 with the
                                                  # reference kept where the spring holds the measured force
                                                  # while landing short of f_d (control/force_law.h)
  tracking_law: paper                             # paper: Eq. 3–5 act on e_f alone; feed_forward: ḟ_d fed forward
                                                  # through the estimated tissue stiffness, and INTERACT's hand
                                                  # push along the probe axis held off the tissue (force_law.h;
                                                  # it drove a ±5 N limit cycle on a random phantom: docs/known-gaps.md)
  tissue_stiffness_prior: 1500.0                  # N/m, the tissue stiffness estimate before any motion in contact
  stiffness_memory_depth: 0.002                   # m of indentation over which the estimate forgets
  settle_error: 0.3                               # LAND done when |e_f| < 0.3 N ...
  settle_time: 0.5                                # ... for 0.5 s

approach:                # how LAND/SWEEP/MOVE start from wherever the probe is
  engage_lateral: 0.005                           # m: nearer the path's normal line than this ...
  engage_orientation: 0.0873                      # rad: ... and its orientation (5°): engage at once
  hover_height: 0.01                              # m above the skin where a landing starts
  lift_acceleration: 1.0                          # m/s², lift-off and RETRACT references
  offset_speed: 0.005                             # m/s, an engaged lateral offset is removed at
  offset_angular_speed: 0.0873                    # rad/s, an engaged orientation offset is removed at
  max_force_rate: 5.0                             # N/s, f_d ramps to a new value in contact

reachability:            # checked when a PATH_MODEL is accepted (robot/path_reachability.h)
  samples: 41                                     # s samples over [0, 1]
  contact_depth: 0.01                             # m below the skin, checked besides the skin
  margin: 0.15                                    # rad every joint keeps from its limits
  min_manipulability: 0.005                       # sqrt(det(J Jᵀ)); ready pose 0.080, default path ≥ 0.0115
  max_joint_speed_fraction: 0.25                  # of each joint's velocity limit a sweep may need ...
  full_speed_manipulability: 0.015                # ... above this manipulability (less, in proportion, below):
                                                  # the path's scan speed profile (≤ safety.max_scan_speed)
  max_scan_angular_speed: 0.25                    # rad/s the probe may turn following the path (bumpy skin)
  scan_acceleration: 0.05                         # m/s² between the profile's samples, and of SWEEP itself
  min_scan_speed: 0.002                           # m/s: a path whose profile falls below this is refused
  transit_margin: 0.06                            # rad the LAND transit to s = 0 keeps every joint from its limits

force_law:               # paper Eq. 2–4 and the baselines
  k_c: 0.4               # N
  k_s: 0.99
  k_mf: 0.008            # m/s per N
  k_f: 0.0065            # m/s per N
  constrained_clip: 0.38 # N, error clip of the log-barrier baseline (Huang et al.: "feasibility condition")
  constrained_gain: 0.00385  # m/s per N, k_b of the log-barrier baseline v' = −k_b·e·k_c²/(k_c² − e²):
                           # Halt et al.'s own value is not known here; chosen so that the law commands
                           # at most v_0 (0.015 m/s, the paper's approach speed) at the clip:
                           # k_b = v_0 (k_c² − clip²) / (k_c² clip)
  fundamental_gain: 0.005  # m/s per N, default k of the fundamental baseline
  f_low: 1.0             # N, contact sensed
  f_high: 2.0            # N
  k_alpha: 10.0
  impedance_axis_stiffness: 100.0   # N/m along z_P, impedance baselines (paper)
  impedance_offset: 0.006           # m, impedance baselines: the path pushed into the skin (paper)

payload:                 # on the F/T sensor (probe + wrist camera), frame S
  mass: 0.32             # kg
  com: [0.0, 0.014313, 0.057219]    # m

tare:                    # TARE: zero the F/T in free space (loop/modes/tare_mode.h)
  settle_time: 0.2       # s held still before averaging
  window: 0.5            # s of payload-compensated F/T wrench averaged into the offset
  contact_bandwidth: 3.0 # Hz: low-pass of the joint-torque estimate that judges contact

safety:                  # enforced whatever the command (README: safety)
  max_contact_force: 15.0          # N, norm of the F/T force: above it RETRACT and a fault
  max_scan_speed: 0.030            # m/s along the path, and lift-off from the skin
  max_contact_probe_speed: 0.05    # m/s, measured probe speed in contact: above it RETRACT
  max_free_probe_speed: 0.125      # m/s, measured probe speed anywhere: above it FAULT
  workspace_min: [0.30, -0.25, 0.00]   # m, B: 400 × 500 × 300 mm scanning workspace
  workspace_max: [0.70, 0.25, 0.30]
  retract_distance: 0.05           # m along −z_P
  commander_timeout: 0.5           # s of robot time without the owner's heartbeat (LAND/SWEEP)
  joint_limit_margin: 0.03         # rad: a joint this close to a position limit faults
  tracking_position: 0.005         # m, probe off its reference across z_P, in contact
  tracking_orientation: 0.0873     # rad (5°), in contact
  land_timeout: 10.0               # s from engaging to settled
  land_max_travel: 0.04            # m of descent along z_P while landing
  arrival_position: 0.001          # m: MOVE/RETRACT done within this of the target ...
  arrival_orientation: 0.0175      # rad (1°) ...
  arrival_timeout: 2.0             # s after the reference ends, else a fault


virtual_fixture:         # INTERACT: the 6D path virtual fixture (paper Sec. IV-B, Eq. 7–8)
  interaction_bandwidth: 5.0       # Hz, first-order low-pass of f_i = f_est − f_m (hand force)
  path_dead_zone: 1.0              # N, d_x of Eq. 7 (authors' value); above the estimate's floor
  path_force_limit: 4.5            # N, f_i along the path limited to ±4.5 N (authors' value)
  path_gain: 0.07                  # m/s per N of f_i beyond the dead zone, s_N/k_pi (authors' value)
  max_path_speed: 0.02             # m/s, cap along the path (the plan's speed profile applies too)
  max_path_acceleration: 0.1       # m/s², the speed s moves at follows Eq. 7's within this
  force_dead_zone: 1.5             # N, d_z of Eq. 8 (authors' value)
  force_force_limit: 4.0           # N, f_i along the probe axis limited to ±4 N (authors' value)
  force_gain: 2.0                  # N/s per N, 1/k_fi: at most 2·(4 − 1.5) = 5 N/s (the f_d ramp)
  f_min: 2.0                       # N, f_d bounds (authors': [1, 15]); f_min ≥ contact_filter.f_high
  f_max: 12.0                      # N  (no limit cycle); 15 N is the ceiling: f_max keeps 3 N below
  detent_width: 0.003              # m of arc length either side of a planned site (INTERACT with detent) that it
                                   # captures: the hand inside the path dead zone, s moves to the site ...
  detent_speed: 0.005              # m/s ... at most this fast (≤ max_path_speed) ...
  detent_time: 0.1                 # s ... with this time constant near it; a push beyond the dead zone goes through
  stiffness: [15000, 15000, 1200, 150, 150, 150]   # K_p^c in P: N/m ×3, N·m/rad ×3; 15 000 N/m
                                   # across the path holds a 10 N push within 0.67 mm
  damping_ratio: 0.8
  stiffness_ramp: 0.5              # s from the contact stiffness to these on entering INTERACT
  pedal_timeout: 0.3               # s of robot time without a PEDAL message: the pedal is released

lockstep:                # robdvt_controller --lockstep (loop/lockstep_gate.h): robot time waits for answers
  commander_lag: 0.020             # s of robot time the loop may run ahead of its owner's LOCKSTEP_ACK
  segmenter_lag: 0.025             # s of robot time after a US frame's acquisition by which seg serve has
                                   # answered it (below the 1/30 s frame period: one frame in flight)
  participant_timeout: 5.0         # s of wall clock the loop waits for a silent participant, then drops it
