# Breathing: the arm rises and falls 2 mm (amplitude of the sine, 4 mm peak to peak) at 0.25 Hz
# (15 breaths a minute) for the whole exam.
motion:
  - {at: 0.0, periodic: {amplitude: [0.0, 0.0, 0.002], frequency: 0.25}, duration: 1.0e9}
