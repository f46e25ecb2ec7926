"""Two Ray nodes on this machine, one killed mid-study: `python bench/bench_study_nodes.py SPEC
--out DIR --json OUT.json [--kill-after N]`.

Inside a private network namespace of its own (loopback only: every Ray process has no other
address to listen on or talk to), starts a Ray head (1 CPU) and a second node (1 CPU) with `ray
start`, runs `robdvt study run SPEC --out DIR --address 127.0.0.1:PORT`, and once N tasks are
recorded and the second node runs one, kills that node's raylet (SIGKILL: its workers and their
task processes die with it). Then checks the store against the study's tasks: every task
recorded exactly once, which node ran each, the tasks that were started more than once (the
killed node's, run again on the head) — written as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from robdvt.runtime.netns import in_private_network, private_network_argv, private_network_env
from robdvt.study.store import RESULTS_FILE, ResultStore
from robdvt.study.tasks import ATTEMPTS_FILE, TASKS_DIR

PORT = 6390
RAY = Path(sys.executable).with_name("ray")


def ray_processes(temp_dir: Path) -> list[tuple[int, str]]:
    """(pid, command line) of every process of this cluster (its temp dir is on its command line)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if str(temp_dir) in command:
            found.append((int(entry.name), command))
    return found


def second_raylet(temp_dir: Path) -> tuple[int, str]:
    """(pid, Ray node id) of the second node's raylet (the one without --head)."""
    raylets = [(pid, command) for pid, command in ray_processes(temp_dir)
               if "/raylet/raylet " in command and " --head" not in command]
    if len(raylets) != 1:
        raise RuntimeError(f"expected one raylet of the second node, found {raylets}")
    pid, command = raylets[0]
    node_id = next(word.split("=", 1)[1] for word in command.split() if word.startswith("--node_id="))
    return pid, node_id


def attempts(out: Path) -> dict[str, list[dict]]:
    found = {}
    for path in (out / TASKS_DIR).glob(f"*/{ATTEMPTS_FILE}"):
        task = json.loads((path.parent / "task.json").read_text())["key"]
        found[task] = [json.loads(line) for line in path.read_text().splitlines() if line]
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--json", type=Path, required=True)
    parser.add_argument("--kill-after", type=int, default=2, help="records before the kill")
    args = parser.parse_args()
    if not in_private_network():
        argv = private_network_argv([sys.executable, *sys.argv])
        os.execvpe(argv[0], argv, private_network_env())
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    temp_dir = Path(tempfile.mkdtemp(prefix="ray-nodes-"))
    common = ["--num-cpus", "1", "--temp-dir", str(temp_dir), "--disable-usage-stats"]
    started = time.monotonic()
    subprocess.run([str(RAY), "start", "--head", "--port", str(PORT), "--include-dashboard",
                    "false", *common], env=env, check=True, capture_output=True)
    subprocess.run([str(RAY), "start", "--address", f"127.0.0.1:{PORT}", *common], env=env,
                   check=True, capture_output=True)
    result: dict = {"cluster_start_s": time.monotonic() - started}
    study = subprocess.Popen([sys.executable, "-m", "robdvt.cli", "study", "run", str(args.spec),
                              "--out", str(args.out), "--address", f"127.0.0.1:{PORT}", "--quiet"],
                             env=env)
    try:
        victim, victim_node = second_raylet(temp_dir)
        result["second_node"] = victim_node
        while study.poll() is None:
            records = ResultStore(args.out).records if (args.out / RESULTS_FILE).is_file() else {}
            running_there = [key for key, tries in attempts(args.out).items()
                             if key not in records and tries[-1]["ray_node"] == victim_node]
            if len(records) >= args.kill_after and running_there:
                os.kill(victim, signal.SIGKILL)
                result["killed"] = {"raylet": victim, "after_records": len(records),
                                    "at_s": time.monotonic() - started,
                                    "tasks_running_on_it": running_there}
                break
            time.sleep(0.5)
        code = study.wait()
    finally:
        for pid, _ in ray_processes(temp_dir):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
    store = ResultStore(args.out)
    tries = attempts(args.out)
    from robdvt.study.benchmarks import benchmark
    from robdvt.study.runner import prepare
    from robdvt.study.spec import load_spec

    tasks = prepare(load_spec(args.spec), args.out)
    result.update({
        "study_exit": code, "wall_s": time.monotonic() - started, "tasks": len(tasks),
        "recorded": len(store.records), "missing": [t.key for t in tasks if t.key not in store],
        "record_lines": len((args.out / RESULTS_FILE).read_text().splitlines()),
        "duplicates_ignored": store.duplicates,
        "failed": [k for k, r in store.records.items() if r.get("error")],
        "started_more_than_once": {k: [t["ray_node"] for t in v] for k, v in tries.items()
                                   if len(v) > 1},
        "records_per_node": {node: sum(r.get("ray_node") == node for r in store.records.values())
                             for node in {r.get("ray_node") for r in store.records.values()}},
        "benchmark": benchmark(load_spec(args.spec).benchmark).name,
    })
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0 if code == 0 and not result["missing"] else 3


if __name__ == "__main__":
    sys.exit(main())
