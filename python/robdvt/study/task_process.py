"""One study task's own process (`python -m robdvt.study.task_process TASK.json`, started by
study/tasks.py in a private network namespace): runs the task's benchmark and writes
result.json beside the task file (an error and its traceback when it fails: exit 3). SIGINT
and SIGTERM stop the run (KeyboardInterrupt, runtime.failures.Terminated: an exam retracts and
keeps its log)."""

from __future__ import annotations

import json
import signal
import sys
import traceback
from pathlib import Path

from robdvt.runtime.failures import Terminated
from robdvt.study.benchmarks import benchmark
from robdvt.study.tasks import Task


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated


def main(task_file: str) -> int:
    """The task's process: runs the benchmark's run and writes result.json beside the task."""
    signal.signal(signal.SIGTERM, _raise_terminated)
    # SIGINT stops the run even when the Ray worker that started this process ignores it.
    signal.signal(signal.SIGINT, signal.default_int_handler)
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
