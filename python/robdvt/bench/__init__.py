"""Benchmarks, on top of every other package: each writes JSON (quoted in docs/results.md).
phantoms.py draws every benchmark's phantoms, stats.py holds their statistics."""
