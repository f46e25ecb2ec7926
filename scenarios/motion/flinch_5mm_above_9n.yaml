# A flinch: the first time the probe presses the skin harder than 9 N (an exam compression goes
# to 12 N), the arm pulls 5 mm away from it (down, into the table) in 0.2 s and stays there.
motion:
  - {flinch: {above_force: 9.0, translate: [0.0, 0.0, -0.005], duration: 0.2, once: true}}
