# Invalid: arm.radius must have exactly 2 entries (proximal, distal).
name: bad-radius
arm:
  radius: [0.045, 0.040, 0.038]
