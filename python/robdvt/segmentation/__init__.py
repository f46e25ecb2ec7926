"""Vein segmentation of B-mode frames: the UNet, its training data, training, evaluation and the
LCM service (`robdvt seg train|eval|serve`)."""
