# A randomised arm turned to yaw 98.5° (drawn as the exam benchmark's phantom 1 was before issue 23's
# anatomy variants): the phantom tests/data/fine_path_turned_arm.json was planned on.
name: "random-1535760395"
seed: 1535760395
arm:
  origin: [0.5037544229691013, -0.18, 0]
  yaw_deg: 98.45964117665991
  length: 0.3688071072250523
  radius: [0.050661070160432496, 0.0473295458166309]
  flatten: 0.8209056655232981
  bumps: {count: 12, amplitude: 0.0036335851210433714, width: 0.015122878555025164}
  stiffness: 2326.8147362235777
  damping: 30
vein:
  radius: 0.002871216223471517
  depth: [0.009216355352152768, 0.00959987995289395, 0.009083883877068977]
  lateral: [0.004676805043767987, -0.005099363035415307, -0.007752406734095173]
  collapse_force: 5.963842353641578
artery: {radius: 0.001963607757648459, lateral_from_vein: 0.009586614447997107, depth_from_vein: 0.005488167833799712}
thrombi:
  - {from: 0.5995199687047107, to: 0.7058403036308079, residual_open: 0.7449279151564238}
  - {from: 0.2894779727533857, to: 0.3808359900662826, residual_open: 0.7237536784955239}
stickers: {start: 0.08, end: 0.92}
sensors:
  noise_seed: 0
  depth_noise: 0.001
  ft:
    noise: {force: 0.02, torque: 0.002}
    drift: {force: 0.005, torque: 0.0002}
    initial_bias: [0.4, -0.3, 0.6, 0.01, -0.008, 0.005]
    bandwidth: 100
  joint_torque: {noise: 0.05, estimate_bandwidth: 30}
  hand_eye_error: {translation: 0.002, rotation_deg: 0.5}
tissue:
  growth: 90.80846297563446
  relaxation: {fraction: 0.18074154309170803, time_constant: 2.160340808880862}
  variation: {along: 0.024234320824045308, around: 0.08453446473576938}
plant:
  ideal: false
  friction:
    coulomb: [0.3159834227948593, 0.5641906950404438, 0.26614749876537014, 0.7716008048136261, 0.5318559120930765, 0.13605269515818236, 0.2280837381056288]
    velocity: [0.3908, 0.2206, 0.1973, 0.3578, 0.2396, 0.1167, 0.1935]
    offset: [0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526]
    viscous: [0, 0, 0, 0, 0, 0, 0]
  friction_compensation: 0.8
  rotor_inertia: [0.1514, 0.1514, 0.1156, 0.1156, 0.0514, 0.0514, 0.0514]
  payload_error: {mass: -0.0021993596231751258, com: [0.0033422365980990383, 0.003465947892575671, 0.001632428323678911]}
