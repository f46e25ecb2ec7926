"""One study task's own process (`python -m robdvt.study.task_process TASK.json`, started by
study/tasks.py in a private network namespace): runs the task's benchmark and writes
result.json beside the task file (an error and its traceback when it fails: exit 3)."""

from __future__ import annotations

import json
import sys
import traceback
from pathlib import Path

from robdvt.study.benchmarks import benchmark
from robdvt.study.tasks import Task


def main(task_file: str) -> int:
    """The task's process: runs the benchmark's run and writes result.json beside the task."""
    path = Path(task_file)
    task = Task(**json.loads(path.read_text()))
    out = path.parent / "result.json"
    try:
        result = benchmark(task.benchmark).run(task.params, path.parent)
    except BaseException as error:  # noqa: BLE001 (every failure is the task's record)
        out.write_text(json.dumps({"_error": f"{type(error).__name__}: {error}",
                                   "traceback": traceback.format_exc()[-4000:]}) + "\n")
        return 3
    out.write_text(json.dumps(result) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
