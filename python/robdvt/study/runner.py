"""`robdvt study run`: a study's tasks through Ray, each finished task's record appended to the
store as it arrives.

Ray starts locally by default (one node listening on loopback only, with `workers` CPUs: the
machine's by default) and stops with the study; `address` joins a running cluster instead (`ray
start --head` on one node and `ray start --address HEAD:PORT` on the others; bench/
bench_study_nodes.py runs two such nodes on this machine inside a private network namespace,
where loopback is the only address). Each task declares
the CPUs its run needs, so Ray runs as many side by side as the nodes hold. A node that dies takes
its tasks' processes with it and Ray runs those tasks again on another (max_retries); a task is
recorded once, by key, however often it ran. Started again on the same directory, a study runs
only the tasks it has no record of; SIGTERM or SIGINT cancels the running tasks (their
processes are stopped as `robdvt` stops a run: SIGINT, then harder; _stop_tasks), keeps every
record written and exits 143 / 130.
"""

from __future__ import annotations

import json
import os
import signal
import time
from datetime import UTC, datetime
from pathlib import Path

import yaml
from tqdm import tqdm

from robdvt.study.benchmarks import benchmark, load_spec
from robdvt.study.spec import StudySpec
from robdvt.study.store import ResultStore
from robdvt.study.tasks import Task, run_task_process

SPEC_FILE = "spec.yaml"
SESSIONS_FILE = "sessions.jsonl"   # one line per `study run` on the directory
TASK_RETRIES = 3                   # Ray runs a task again this often when its node or worker dies
LOCAL_OBJECT_STORE = 256 * 2**20   # bytes: results are small JSON
STOP_GRACE_S = 60.0                # s a stopped study waits for its tasks' runs to stop


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def prepare(spec: StudySpec, out: Path) -> list[Task]:
    """Writes (or checks) out/spec.yaml and returns the study's tasks."""
    out.mkdir(parents=True, exist_ok=True)
    written = out / SPEC_FILE
    wanted = spec.to_dict()
    if written.is_file():
        existing = yaml.safe_load(written.read_text())
        if existing != wanted:
            raise ValueError(f"{out}: holds a study of another spec ({written}); use another "
                             "--out, or the same spec to resume it")
    else:
        written.write_text(yaml.safe_dump(wanted, sort_keys=False))
    tasks = benchmark(spec.benchmark).tasks(spec, out)
    keys = [task.key for task in tasks]
    if len(set(keys)) != len(keys):
        raise RuntimeError(f"study {spec.benchmark}: two tasks share a key")
    return tasks


def _start_ray(address: str | None, workers: int | None):
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # never report anywhere
    if address is None:
        # A single-node Ray on loopback: Ray replaces 127.0.0.1 by the machine's routable
        # address unless clusters are off (read when ray is first imported).
        os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    import ray

    if address is not None:
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=workers or os.cpu_count(), include_dashboard=False,
                 log_to_driver=False, object_store_memory=LOCAL_OBJECT_STORE)
    return ray


class _Signals:
    """SIGTERM / SIGINT noted, not raised: Ray's driver would abort on its own SIGTERM handler
    (exit 134), and an exception raised inside Ray's wait comes out as a SystemError. The loop
    looks between waits and stops the study the command's way (exit 143 / 130)."""

    def __init__(self) -> None:
        self.received: int | None = None
        self._previous = {sig: signal.signal(sig, self._note) for sig in (signal.SIGTERM,
                                                                          signal.SIGINT)}

    def _note(self, signum: int, frame: object) -> None:
        self.received = signum

    def raise_if_received(self) -> None:
        from robdvt.runtime.failures import Terminated

        if self.received == signal.SIGTERM:
            raise Terminated
        if self.received == signal.SIGINT:
            raise KeyboardInterrupt

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def _stop_tasks(ray, refs: list) -> None:
    """Cancels the running tasks the way their runs stop cleanly: each task's worker is
    interrupted and stops its run's process (SIGINT first: an exam retracts and keeps its log,
    tasks.py); a task that has not ended within STOP_GRACE_S is then killed with its worker."""
    for ref in refs:
        ray.cancel(ref, force=False)
    _, running = ray.wait(refs, num_returns=len(refs), timeout=STOP_GRACE_S)
    for ref in running:
        ray.cancel(ref, force=True)


def run_study(spec_path: Path, out: Path, address: str | None = None,
              workers: int | None = None, progress: bool = True, say=print) -> dict:
    """run_spec of the study in `spec_path`."""
    return run_spec(load_spec(spec_path), out, address, workers, progress, say)


def run_spec(spec: StudySpec, out: Path, address: str | None = None,
             workers: int | None = None, progress: bool = True, say=print) -> dict:
    """Runs the tasks of `spec` (checked: study/benchmarks.py spec_from_dict) that `out` has no
    record of; the session's figures (tasks run, wall time, Ray's start-up time). The entry of
    `robdvt study run` and of the `robdvt bench` commands that are studies."""
    tasks = prepare(spec, out)
    store = ResultStore(out)
    pending = [task for task in tasks if task.key not in store]
    session = {"started_utc": _now(), "address": address or "local", "workers": workers,
               "tasks": len(tasks), "already_done": len(tasks) - len(pending), "ran": 0}
    say(f"study: {spec.benchmark}, {len(tasks)} tasks, {session['already_done']} done before, "
        f"{len(pending)} to run → {out}")
    if not pending:
        return session
    started = time.monotonic()
    ray = _start_ray(address, workers)
    signals = _Signals()  # after ray.init, which installs its own
    session["ray_start_s"] = time.monotonic() - started
    session["nodes"] = len([n for n in ray.nodes() if n["Alive"]])
    session["cpus"] = ray.cluster_resources().get("CPU", 0.0)
    remote = ray.remote(run_task_process)
    refs = {remote.options(num_cpus=task.cpus, max_retries=TASK_RETRIES,
                           name=f"study:{task.key}").remote(task, out.resolve(), spec.task_timeout_s):
            task for task in pending}
    bar = tqdm(total=len(tasks), initial=session["already_done"], unit="task",
               desc=f"study {spec.benchmark}", disable=not progress, dynamic_ncols=True)
    try:
        while refs:
            signals.raise_if_received()
            done, _ = ray.wait(list(refs), num_returns=1, timeout=1.0)
            for ref in done:
                task = refs.pop(ref)
                try:
                    record = ray.get(ref)
                except Exception as error:  # noqa: BLE001 (the task failed in Ray: recorded)
                    record = {"result": None, "error": f"ray: {type(error).__name__}: {error}"}
                record = {"key": task.key, **record, "finished_utc": _now()}
                if store.add(record):
                    session["ran"] += 1
                    bar.update()
                    if record.get("error"):
                        bar.write(f"study: {task.key} failed: {record['error'][:300]}")
    except BaseException:
        _stop_tasks(ray, list(refs))
        raise
    finally:
        signals.restore()
        bar.close()
        session["wall_s"] = time.monotonic() - started
        session["ended_utc"] = _now()
        session["stored"] = len(store)
        session["duplicates_ignored"] = store.duplicates
        with open(out / SESSIONS_FILE, "a") as file:
            file.write(json.dumps(session) + "\n")
        ray.shutdown()
    return session
