"""One task of a study = one run of a benchmark, in its own process and private network
namespace (unshare -n, loopback only: LCM never leaves it and runs side by side never hear each
other), with the CPUs it needs declared to Ray.

The Ray worker runs `python -m robdvt.study.task_process TASK.json` under private_network_argv;
that process runs the benchmark's run function and writes RESULT.json beside the task file; the
worker returns it. The task's process dies with the worker (PR_SET_PDEATHSIG), so a worker that
Ray kills or loses takes its run with it, and Ray runs the task again elsewhere.
"""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from robdvt.runtime.netns import private_network_argv, private_network_env
from robdvt.runtime.processes import ChildProcess

TASKS_DIR = "tasks"


@dataclass(frozen=True)
class Task:
    key: str                 # unique in its study: names the run, its record and its directory
    benchmark: str           # benchmarks.BENCHMARKS
    params: dict = field(default_factory=dict)  # JSON: what the benchmark's run needs
    cpus: float = 1.0        # CPUs the run needs (Ray num_cpus)

    def directory(self, study: Path) -> Path:
        return Path(study) / TASKS_DIR / re.sub(r"[^A-Za-z0-9_.=-]+", "_", self.key)


ATTEMPTS_FILE = "attempts.jsonl"  # in the task's directory: one line per start of its run
WAIT_SLICE_S = 0.5                # s between two looks for a cancelled task
STOP_GRACE_S = 10.0               # s a stopped run gets per signal (SIGINT, SIGTERM, SIGKILL)


def _ray_node() -> str | None:
    """The Ray node this runs on (None outside a Ray worker)."""
    try:
        import ray

        return ray.get_runtime_context().get_node_id() if ray.is_initialized() else None
    except ImportError:
        return None


def _wait(child: ChildProcess, timeout: float | None) -> int:
    """child.wait in WAIT_SLICE_S slices: Ray cancels a task by raising KeyboardInterrupt in its
    worker's main thread, which only happens between two Python steps, never inside a blocking
    wait. subprocess.TimeoutExpired once `timeout` s have passed."""
    deadline = None if timeout is None else time.monotonic() + timeout
    while True:
        left = WAIT_SLICE_S if deadline is None else min(WAIT_SLICE_S, deadline - time.monotonic())
        try:
            return child.wait(max(left, 0.0))
        except subprocess.TimeoutExpired:
            if deadline is not None and time.monotonic() >= deadline:
                raise


def run_task_process(task: Task, study: Path, timeout: float | None = None) -> dict:
    """Runs `task` as its own process in a private network namespace; its store record (without
    the key's bookkeeping fields the runner adds). A run that fails is a record with `error`.
    Every start is logged to the task's attempts.jsonl (a task Ray ran again has several)."""
    directory = task.directory(study)
    directory.mkdir(parents=True, exist_ok=True)
    node = _ray_node()
    with open(directory / ATTEMPTS_FILE, "a") as attempts:
        attempts.write(json.dumps({"node": socket.gethostname(), "ray_node": node,
                                   "started": time.time()}) + "\n")
    task_file, result_file = directory / "task.json", directory / "result.json"
    result_file.unlink(missing_ok=True)
    task_file.write_text(json.dumps(asdict(task), indent=1) + "\n")
    argv = private_network_argv([sys.executable, "-m", "robdvt.study.task_process", str(task_file)])
    started = time.monotonic()
    child = ChildProcess(argv, f"study task {task.key}", env=private_network_env())
    child.start()
    try:
        code = _wait(child, timeout)
    except BaseException:
        child.stop(grace=STOP_GRACE_S)
        raise
    (directory / "stderr.txt").write_text("\n".join(child.stderr_lines) + "\n")
    error = None
    result = None
    if result_file.is_file():
        result = json.loads(result_file.read_text())
        error = result.pop("_error", None)
    if code != 0 and error is None:
        error = child.exit_problem()
    return {"result": result, "error": error, "wall_s": time.monotonic() - started,
            "node": socket.gethostname(), "ray_node": node}
