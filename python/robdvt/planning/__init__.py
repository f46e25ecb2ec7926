"""Scan-path planning: from sensor data (or, for benchmarks, ground truth) to a path model."""
