"""The simulated world from Python: ultrasound B-mode frames, RGBD captures, training datasets,
randomised phantoms, the simulated clinician, and the ground truth only benchmarks and tests may
read (the oracle path, site truth).

The simulation itself is C++ (robdvt._core.UltrasoundSimulator, RgbdCamera), the same code the
controller's sensor thread runs; this package places the probe and camera, draws randomised
phantoms and writes pictures, datasets and metrics.
"""
