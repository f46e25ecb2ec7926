# robdvt controller parameters. SI units. Loaded and validated once at start-up
# (cpp/src/loop/controller_config.cpp): unknown fields and out-of-range values are errors.
period: 0.001            # s, 1 kHz tick
tau_rate_max: 1000.0     # N·m/s, Franka's torque-rate limit (safety filter)

hold:                    # joint impedance about the held configuration
  stiffness: [600, 600, 600, 600, 250, 150, 50]   # N·m/rad
  damping: [50, 50, 50, 20, 20, 20, 10]           # N·m·s/rad

move:                    # Cartesian impedance of the probe frame P (paper Sec. III-A)
  stiffness: [1200, 1200, 1200, 90, 90, 90]       # N/m ×3, N·m/rad ×3
  damping_ratio: 0.8
  nullspace_stiffness: 10.0                       # N·m/rad
  nullspace_damping: 2.0                          # N·m·s/rad
  max_linear_speed: 0.10                          # m/s, peak of the min-jerk reference
  max_angular_speed: 0.5                          # rad/s
  min_duration: 0.5                               # s

sim_noise:               # simulated sensors (MuJoCo backend only; F/T force noise: phantom spec)
  ft_torque: 0.002       # N·m, 1σ
  ext_torque: 0.05       # N·m, 1σ on tau_ext_hat
  ext_torque_bias: [0, 0, 0, 0, 0, 0, 0]          # N·m
  seed: 7
