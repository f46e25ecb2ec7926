"""Benchmarks: each writes JSON and prints the line the README table quotes."""
