# A slow lateral drift: 2 mm/s across the vein for 20 s (40 mm in all) from 5 s of robot time.
motion:
  - {at: 5.0, drift: {velocity: [0.0, 0.002, 0.0], angular_deg_s: [0.0, 0.0, 0.0]}, duration: 20.0}
