# The default arm phantom (docs/design.md "Phantom spec"). Every field below equals its built-in default;
# a spec file may give any subset. Units: SI (m, N, N/m, N·s/m, kg, kg·m², rad/s) unless the name
# says otherwise. Positions along the arm (thrombi, stickers) are fractions of the arm length from
# the proximal end. Beyond the patient, `sensors`, `tissue` and `plant` hold what the simulated
# robot and patient have and the controller does not know (cpp/include/robdvt/sim/phantom_spec.h).
name: default-arm
seed: 7                                # all randomness (bumps, stiffness map, speckle, noise) derives from it
arm:
  origin: [0.50, -0.18, 0.0]           # B-frame point of the arm's proximal end on the table
  yaw_deg: 90                          # direction of the arm's long axis in the B xy-plane
  length: 0.34
  radius: [0.045, 0.038]               # proximal, distal (linear taper)
  flatten: 0.85                        # vertical / horizontal semi-axis
  bumps: {count: 12, amplitude: 0.003, width: 0.02}   # width = Gaussian 1σ, m
  stiffness: 1500.0                    # N/m, tangent normal stiffness of the relaxed tissue at 6 N (arm average)
  damping: 30.0                        # N·s/m, Kelvin–Voigt dashpot in parallel
vein:                                  # the target vein: the scan path follows it
  id: vein
  radius: 0.003
  depth: [0.014, 0.012, 0.018]         # below the skin at evenly spaced control points
  lateral: [-0.010, 0.006, 0.012]      # offset from the arm's top ridge line, same points
  collapse_force: 4.0                  # N of probe force that fully closes healthy lumen under the probe
other_veins: []                        # paired / merging / deep veins beside it (phantom_spec.h)
artery:                                # beside the target vein; pulses, barely flattens
  radius: 0.0022
  lateral_from_vein: 0.008
  depth_from_vein: 0.004
  pulse: 0.07                          # radius ± 7 %
  heart_rate_bpm: 72
  collapse_force: 60.0                 # N: flattens by f·w / 60 N, at most 30 %
thrombi:                               # keeps (1 − compliance)·residual_open of its section under full compression
  - {from: 0.55, to: 0.70, residual_open: 0.8, compliance: 0.0}   # a rigid clot in the target vein
coupling_loss: []                      # skin patches without gel: {from, to, lateral: [m, m], gap: m}
ultrasound: {depth: 0.055, gain_db: 0.0}   # the scanner's imaging depth and gain presets
stickers: {start: 0.08, end: 0.92}     # red = start, green = end
sensors:
  depth_noise: 0.001                   # m, RGBD depth noise (1σ)
  ft:                                  # F/T sensor (frame S): lowpass(true) + bias(t) + noise
    noise: {force: 0.02, torque: 0.002}        # N, N·m: 1σ per axis, white at 1 kHz
    drift: {force: 0.005, torque: 0.0002}      # N/√s, N·m/√s: random walk of the bias (~0.04 N/min)
    initial_bias: [0.4, -0.3, 0.6, 0.01, -0.008, 0.005]   # N ×3, N·m ×3 at t = 0: left from the last zeroing
                                               # (warm-up, remounting); a TARE in free space removes it
    bandwidth: 100.0                           # Hz, first-order low-pass
  joint_torque: {noise: 0.05, estimate_bandwidth: 30.0}   # N·m 1σ on tau_J; Hz, tau_ext_hat low-pass
  hand_eye_error: {translation: 0.002, rotation_deg: 0.5}   # error of the calibration we *use*
tissue:                                # k(δ) = s·k0·e^{growth·δ}, k0 = stiffness − growth·6 N (900+ N/m here)
  growth: 60.0                         # 1/m: the tangent stiffness grows e-fold every 16.7 mm of indentation
  relaxation: {fraction: 0.2, time_constant: 1.0}   # at constant indentation 20 % of the force relaxes, τ = 1 s
  variation: {along: 0.15, around: 0.10}            # stiffness scale s = 1 ± 0.15 along, ± 0.10 around the arm (seeded)
plant:                                 # the simulated Panda beyond the controller's model
  ideal: false                         # true: no friction/payload error, numerical armature+damping, exact sensors, linear tissue
  friction:                            # link side: coulomb·[tanh((dq+offset)/velocity) − tanh(offset/velocity)] + viscous·dq
    coulomb: [0.273075, 0.43612, 0.32034, 0.6397, 0.41952, 0.151505, 0.282445]   # N·m (Gaz et al. 2019: phi1/2)
    velocity: [0.3908, 0.2206, 0.1973, 0.3578, 0.2396, 0.1167, 0.1935]          # rad/s (2/phi2)
    offset: [0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526]   # rad/s (phi3)
    viscous: [0, 0, 0, 0, 0, 0, 0]     # N·m·s/rad (Gaz et al. fit none)
  rotor_inertia: [0.1514, 0.1514, 0.1156, 0.1156, 0.0514, 0.0514, 0.0514]   # kg·m², ¼ of Franka's reflected (torque loop)
  payload_error: {mass: 0.005, com: [0.002, -0.002, 0.004]}   # kg, m in S: true probe − config/controller.yaml payload
