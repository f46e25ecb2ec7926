"""Studies: every benchmark as a set of tasks run through Ray (`robdvt study run|report`).

spec.py (the YAML a study is described by), tasks.py (one task = one run in its own process and
private network namespace), benchmarks.py (what each benchmark's tasks are, run and sum up to),
store.py (one JSON line per finished task: resume and de-duplication), runner.py (Ray, local or a
cluster), stats.py (Wilson intervals), report.py (JSON + an HTML page with plots).
"""
