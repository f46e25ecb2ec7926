"""robdvt: robot-assisted DVT ultrasound examination, simulation first."""

__version__ = "0.1.0"
