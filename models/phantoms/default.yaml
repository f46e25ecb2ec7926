# The default arm phantom (DESIGN.md "Phantom spec"). Every field below equals its built-in default;
# a spec file may give any subset. Units: SI (m, N, N/m, N·s/m) unless the name says otherwise.
# Positions along the arm (thrombi, stickers) are fractions of the arm length from the proximal end.
name: default-arm
seed: 7                                # all randomness (bumps, speckle, noise) derives from it
arm:
  origin: [0.50, -0.18, 0.0]           # B-frame point of the arm's proximal end on the table
  yaw_deg: 90                          # direction of the arm's long axis in the B xy-plane
  length: 0.34
  radius: [0.045, 0.038]               # proximal, distal (linear taper)
  flatten: 0.85                        # vertical / horizontal semi-axis
  bumps: {count: 12, amplitude: 0.003, width: 0.02}   # width = Gaussian 1σ, m
  stiffness: 1500.0                    # N/m, normal contact stiffness
  damping: 30.0                        # N·s/m
vein:
  radius: 0.003
  depth: [0.014, 0.012, 0.018]         # below the skin at evenly spaced control points
  lateral: [-0.010, 0.006, 0.012]      # offset from the arm's top ridge line, same points
  collapse_force: 4.0                  # N of probe force that fully closes healthy lumen under the probe
artery: {radius: 0.0022, lateral_from_vein: 0.008, depth_from_vein: 0.004}
thrombi:
  - {from: 0.55, to: 0.70, residual_open: 0.8}   # lumen fraction left open under full compression
stickers: {start: 0.08, end: 0.92}     # red = start, green = end
sensors:
  depth_noise: 0.001                   # m, RGBD depth noise (1σ)
  ft_noise: 0.02                       # N (1σ)
  hand_eye_error: {translation: 0.002, rotation_deg: 0.5}   # error of the calibration we *use*
