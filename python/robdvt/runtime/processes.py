"""Child processes of a robdvt command (the controller, `seg serve`, the LCM logger), run one way:

- they die with their parent (PR_SET_PDEATHSIG: SIGTERM when the parent's thread exits);
- each runs in its own process group, so that a terminal's Ctrl-C (SIGINT to the foreground
  group) reaches only the workflow, which retracts the probe and records it before it stops them;
- stop() asks politely and then insists: SIGINT, `grace` s, SIGTERM, `grace` s, SIGKILL;
- their stdout and stderr are drained by threads (a full pipe never blocks them) and kept:
  stdout whole, stderr as its last lines, for the error message when they fail;
- exit_problem() says how a child that should still be running ended (status, last stderr).
"""

from __future__ import annotations

import collections
import ctypes
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Self, TypeVar

from robdvt.runtime.failures import ProcessEnded

PR_SET_PDEATHSIG = 1
STDERR_LINES = 20
# The nice value of a workflow that commands the controller (exam, plan, demo): its loop (the
# simulated clinician, the heartbeat keeper's records) runs before seg serve's work and the rest.
WORKFLOW_NICENESS = -5


_PRCTL = ctypes.CDLL(None, use_errno=True).prctl  # resolved before any fork


def die_with_parent() -> None:
    """Runs in the forked child before exec: one libc call, no locks taken."""
    _PRCTL(PR_SET_PDEATHSIG, signal.SIGTERM)


def set_niceness(niceness: int) -> bool:
    """Sets this process's nice value to `niceness` (negative: before ordinary processes, 10:
    after them) when permitted; False if not (an ordinary user may only raise it). Children
    started later inherit it."""
    try:
        os.nice(niceness - os.nice(0))
    except PermissionError:
        return False
    return True


def set_fifo(pid: int, priority: int) -> bool:
    """SCHED_FIFO at `priority` for process `pid` when permitted (root or CAP_SYS_NICE); False if
    not."""
    try:
        os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return False
    return True


Result = TypeVar("Result")


def stopped(stop: Callable[[], Result]) -> tuple[Result | None, ProcessEnded | None]:
    """Calls a child's stop (or summary) at the end of a workflow: (what it returned, None), or
    (None, the ProcessEnded it raised) when the child had died — a failure the workflow reports
    beside what it recorded, not one that loses it."""
    try:
        return stop(), None
    except ProcessEnded as ended:
        return None, ended


def describe_exit(returncode: int) -> str:
    """'exited with 1' or 'killed by SIGKILL'."""
    if returncode < 0:
        try:
            return f"killed by {signal.Signals(-returncode).name}"
        except ValueError:
            return f"killed by signal {-returncode}"
    return f"exited with {returncode}"


class ChildProcess:
    def __init__(self, argv: Sequence[str], name: str, env: dict[str, str] | None = None,
                 echo_stderr: bool = False) -> None:
        self.argv = [str(a) for a in argv]
        self.name = name
        self.env = env
        self.echo_stderr = echo_stderr
        self.process: subprocess.Popen[str] | None = None
        self.stdout_lines: list[str] = []
        self.stderr_lines: collections.deque[str] = collections.deque(maxlen=STDERR_LINES)
        self._readers: list[threading.Thread] = []

    def start(self) -> Self:
        try:
            self.process = subprocess.Popen(
                self.argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                env=self.env, process_group=0,
                preexec_fn=die_with_parent)  # noqa: PLW1509 (one prctl call)
        except OSError as error:
            raise RuntimeError(f"{self.name}: cannot start {self.argv[0]}: {error.strerror}") from error
        self._readers = [
            threading.Thread(target=self._drain, args=(self.process.stdout, self.stdout_lines.append),
                             daemon=True),
            threading.Thread(target=self._drain, args=(self.process.stderr, self._on_stderr),
                             daemon=True),
        ]
        for reader in self._readers:
            reader.start()
        return self

    @staticmethod
    def _drain(stream, keep) -> None:
        for line in stream:
            keep(line.rstrip("\n"))

    def _on_stderr(self, line: str) -> None:
        self.stderr_lines.append(line)
        if self.echo_stderr:
            print(line, file=sys.stderr, flush=True)

    def running(self) -> bool:
        return self.process is not None and self.process.poll() is None

    @property
    def returncode(self) -> int | None:
        return None if self.process is None else self.process.poll()

    def stderr_tail(self, lines: int = 5) -> str:
        return "\n".join(list(self.stderr_lines)[-lines:])

    def exit_problem(self) -> str | None:
        """None while running, else how it ended and its last stderr lines."""
        code = self.returncode
        if code is None:
            return None
        tail = self.stderr_tail()
        return f"{self.name} {describe_exit(code)}" + (f": {tail}" if tail else "")

    def wait(self, timeout: float | None = None) -> int:
        assert self.process is not None
        code = self.process.wait(timeout)
        for reader in self._readers:
            reader.join(timeout=5.0)
        return code

    def stop(self, grace: float = 10.0) -> int:
        """Stops the child (SIGINT, then SIGTERM, then SIGKILL, `grace` s apart); its code."""
        assert self.process is not None
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if self.process.poll() is not None:
                break
            self.process.send_signal(sig)
            try:
                self.process.wait(grace)
            except subprocess.TimeoutExpired:
                continue
        return self.wait()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc_info: object) -> None:
        if self.process is not None and self.process.poll() is None:
            self.stop()
