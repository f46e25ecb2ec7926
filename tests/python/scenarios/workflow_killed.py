"""Scenario (private network namespace): a `robdvt` workflow (sweep, exam, plan) run as a user
runs it, one of its processes SIGKILLed when the workflow reaches a phase, and what the workflow
then does.

    workflow_killed.py OUT VICTIM TRIGGER -- ROBDVT_ARGS...

VICTIM is `controller` (robdvt_controller) or `seg-serve` (robdvt seg serve), a child of the
workflow. TRIGGER is the phase, as the workflow's own messages show it: `event=NAME` (an
EXAM_EVENT) or comma-separated conditions on CONTROLLER_STATUS — `mode=M`, `phase=P`,
`path_min=N` (path_model_id ≥ N), `s_min=X` (path parameter ≥ X) — all of which must hold in one
status; `none` kills nothing (the workflow's phases and their times are printed, for choosing
triggers). The kill is sent as soon as the trigger is seen, never after a sleep.

This process is the child subreaper of everything the workflow starts, so a process the workflow
leaves behind is re-parented here and found. Prints one JSON object: the workflow's exit status,
the wall time from the kill to its exit (`exit_after_kill_s`; the workflow is SIGKILLed after
HANG_BOUND s and `hung` is true), its stderr's tail, the processes it left running when it exited
(`left_running`, their command lines) and 2 s later (`left_running_later`), and the phases seen
(`phases`: the first time, s since the workflow started, of each mode/phase and event)."""

from __future__ import annotations

import ctypes
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import lcm
from robdvt_lcm import controller_status_t, exam_event_t

from robdvt import _core

PR_SET_CHILD_SUBREAPER = 36
HANG_BOUND = 90.0     # s after the kill: the workflow is taken as hung and killed
START_BOUND = 400.0   # s for the workflow to reach the trigger
VICTIMS = {"controller": "robdvt_controller", "seg-serve": "seg serve"}


def descendants(root: int) -> dict[int, str]:
    """Every live (not zombie) process below `root`: pid → command line."""
    parent: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except (FileNotFoundError, ProcessLookupError, IndexError):
                continue
            if fields[0] != "Z":
                parent[int(entry.name)] = int(fields[1])
    found: dict[int, str] = {}
    for pid in parent:
        ancestor = parent.get(pid)
        while ancestor is not None and ancestor != root:
            ancestor = parent.get(ancestor)
        if ancestor == root:
            try:
                found[pid] = (Path(f"/proc/{pid}/cmdline").read_bytes()
                              .replace(b"\0", b" ").decode(errors="replace").strip())
            except (FileNotFoundError, ProcessLookupError):
                continue
    return found


def parse_trigger(text: str):
    """A predicate on (status or None, event name or None)."""
    if text == "none":
        return lambda status, event: False
    if text.startswith("event="):
        name = text.removeprefix("event=")
        return lambda status, event: event == name
    conditions = dict(item.split("=", 1) for item in text.split(","))
    unknown = set(conditions) - {"mode", "phase", "path_min", "s_min"}
    if unknown:
        raise SystemExit(f"trigger {text!r}: unknown condition(s) {sorted(unknown)}")

    def holds(status, event) -> bool:
        return (status is not None
                and status.mode == conditions.get("mode", status.mode)
                and status.phase == conditions.get("phase", status.phase)
                and status.path_model_id >= int(conditions.get("path_min", -1))
                and status.s >= float(conditions.get("s_min", "-inf")))
    return holds


def kill_on_trigger(workflow: subprocess.Popen, victim: str, bus: lcm.LCM, pending: list,
                    trigger, started: float) -> dict | None:
    """Handles the workflow's messages until one satisfies `trigger`, then SIGKILLs `victim`
    below it; what was killed (None if the workflow ended first or START_BOUND passed)."""
    while workflow.poll() is None and time.monotonic() - started < START_BOUND:
        bus.handle_timeout(20)
        fired = any(trigger(status, event) for status, event in pending)
        pending.clear()
        if fired:
            below = descendants(workflow.pid)
            victims = [pid for pid, command in below.items()
                       if VICTIMS[victim] in command and "sh -c" not in command]
            if len(victims) != 1:
                raise SystemExit(f"expected one {VICTIMS[victim]} below the workflow, found "
                                 f"{victims}: {below}")
            os.kill(victims[0], signal.SIGKILL)
            return {"pid": victims[0], "at_s": time.monotonic() - started,
                    "processes": sorted(below.values())}
    return None


def reap_orphans() -> None:
    """Reaps the processes re-parented to this subreaper that have exited."""
    while True:
        try:
            if os.waitpid(-1, os.WNOHANG) == (0, 0):
                return
        except ChildProcessError:
            return


def main() -> None:
    separator = sys.argv.index("--")
    out, victim, trigger_text = sys.argv[1:separator]
    workflow_args = sys.argv[separator + 1:]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    trigger = parse_trigger(trigger_text)
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)

    seen: dict[str, float] = {}
    pending: list[tuple[controller_status_t | None, str | None]] = []

    def on_status(channel: str, data: bytes) -> None:
        status = controller_status_t.decode(data)
        seen.setdefault(f"{status.mode}/{status.phase}", time.monotonic() - started)
        pending.append((status, None))

    def on_event(channel: str, data: bytes) -> None:
        event = exam_event_t.decode(data).event
        seen.setdefault(f"event:{event}", time.monotonic() - started)
        pending.append((None, event))

    bus = lcm.LCM()
    bus.subscribe(_core.channels.CONTROLLER_STATUS, on_status)
    bus.subscribe(_core.channels.EXAM_EVENT, on_event)
    with open(out / "stdout.txt", "w") as stdout, open(out / "stderr.txt", "w") as stderr:
        started = time.monotonic()
        workflow = subprocess.Popen([sys.executable, "-m", "robdvt.cli", *workflow_args],
                                    stdout=stdout, stderr=stderr,
                                    env={**os.environ, "PYTHONUNBUFFERED": "1"})
        killed = kill_on_trigger(workflow, victim, bus, pending, trigger, started)
        killed_at = time.monotonic()
        bound = HANG_BOUND if killed is not None else START_BOUND - (killed_at - started)
        while workflow.poll() is None and time.monotonic() - killed_at < bound:
            bus.handle_timeout(20)
            pending.clear()
        exited_at = time.monotonic()
        hung = workflow.poll() is None
        left_running = descendants(os.getpid())
        left_running.pop(workflow.pid, None)
        if hung:
            workflow.kill()
        workflow.wait()
        time.sleep(2.0)
        left_running_later = descendants(os.getpid())
        for pid in left_running_later:  # nothing outlives the scenario
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        reap_orphans()
    print(json.dumps({
        "returncode": workflow.returncode,
        "hung": hung,
        "killed": killed,
        "exit_after_kill_s": None if killed is None else exited_at - killed_at,
        "wall_s": exited_at - started,
        "stderr": (out / "stderr.txt").read_text()[-3000:],
        "stdout_tail": (out / "stdout.txt").read_text()[-1500:],
        "left_running": sorted(left_running.values()),
        "left_running_later": sorted(left_running_later.values()),
        "phases": dict(sorted(seen.items(), key=lambda item: item[1])),
    }))


if __name__ == "__main__":
    main()
