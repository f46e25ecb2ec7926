"""Start and stop the C++ controller (build/robdvt_controller) as a child process."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Self

from robdvt.runtime.failures import ProcessEnded
from robdvt.runtime.processes import ChildProcess
from robdvt.runtime.session_key import ensure_session_key

REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_PHANTOM = REPO_ROOT / "models" / "phantoms" / "default.yaml"
CONTROLLER_ENV = "ROBDVT_CONTROLLER"
CONTROLLER_ENDED_IN_FAULT = 3  # robdvt_controller's exit status (its --help lists them)
# How a run's controllers pace robot time, for every controller a command and its child processes
# start (`robdvt exam --lockstep` sets it): realtime | fast | lockstep (robdvt_controller --help).
PACING_ENV = "ROBDVT_PACING"
PACINGS = ("realtime", "fast", "lockstep")


def run_pacing() -> str:
    """The run's pacing: $ROBDVT_PACING, else realtime. ValueError naming it if it is not one."""
    pacing = os.environ.get(PACING_ENV, "realtime")
    if pacing not in PACINGS:
        raise ValueError(f"{PACING_ENV}={pacing!r}: expected one of {', '.join(PACINGS)}")
    return pacing


def set_run_pacing(pacing: str) -> None:
    """The pacing of every controller this process and its children start from now on."""
    if pacing not in PACINGS:
        raise ValueError(f"pacing {pacing!r}: expected one of {', '.join(PACINGS)}")
    os.environ[PACING_ENV] = pacing


def add_lockstep_argument(parser: argparse.ArgumentParser) -> None:
    """The `--lockstep` option of the commands that start a controller and seg serve
    (pace_by_arguments applies it)."""
    parser.add_argument("--lockstep", action="store_true",
                        help="robot time waits for this command and seg serve wherever it acts "
                        "on their answers: as fast as the CPUs allow, with the results of real "
                        "time (default: real time)")


def pace_by_arguments(args: argparse.Namespace) -> None:
    """The run's pacing as the command line asks (add_lockstep_argument): lockstep or the
    run's own."""
    if args.lockstep:
        set_run_pacing("lockstep")


def controller_binary() -> Path:
    """The controller executable: $ROBDVT_CONTROLLER, else build/robdvt_controller."""
    path = Path(os.environ.get(CONTROLLER_ENV, REPO_ROOT / "build" / "robdvt_controller"))
    if not path.is_file():
        raise FileNotFoundError(f"{path}: controller not built (run `make setup`)")
    return path


class ControllerProcess:
    """The controller as a context manager. On leaving it is stopped gracefully (SIGINT: it
    flushes trace and LCM; then SIGTERM, then SIGKILL) and its summary is collected. Pacing:
    `fast` (--fast), else `pacing`, else the run's (run_pacing()). With LCM it takes commands
    signed with the session's key only (ensure_session_key(): $ROBDVT_SESSION_KEY, else a new
    one for this process and its children)."""

    def __init__(
        self,
        phantom: Path = DEFAULT_PHANTOM,
        *,
        fast: bool = False,
        pacing: str | None = None,
        duration: float | None = None,
        trace: Path | None = None,
        lcm_url: str | None = None,
        use_lcm: bool = True,
        config: Path | None = None,
        summary: Path | None = None,
        sensors: bool = True,
        extra: tuple[str, ...] = (),
    ) -> None:
        phantom = Path(phantom)
        if not phantom.is_file():
            raise FileNotFoundError(f"{phantom}: phantom spec not found"
                                    + (" (it is a directory)" if phantom.is_dir() else ""))
        argv = [str(controller_binary()), "--phantom", str(phantom)]
        self.pacing = "fast" if fast else pacing or run_pacing()
        if self.pacing not in PACINGS:
            raise ValueError(f"pacing {self.pacing!r}: expected one of {', '.join(PACINGS)}")
        argv.append(f"--{self.pacing}")
        if duration is not None:
            argv += ["--duration", f"{duration:g}"]
        if trace is not None:
            argv += ["--trace", str(trace)]
        if lcm_url:
            argv += ["--lcm-url", lcm_url]
        if use_lcm:
            argv += ["--session-key", str(ensure_session_key())]
        else:
            argv.append("--no-lcm")
        if config is not None:
            argv += ["--config", str(config)]
        if summary is not None:
            argv += ["--summary", str(summary)]
        if not sensors:
            argv.append("--no-sensors")
        self.child = ChildProcess([*argv, *extra], "robdvt_controller")
        self.summary: dict | None = None

    @property
    def argv(self) -> list[str]:
        return self.child.argv

    def __enter__(self) -> Self:
        self.child.start()
        return self

    def running(self) -> bool:
        return self.child.running()

    def exit_problem(self) -> str | None:
        """None while the controller runs, else how it ended (for ControllerClient.watch)."""
        return self.child.exit_problem()

    def wait(self, timeout: float | None = None) -> dict:
        """Waits for the controller to exit by itself; returns its summary."""
        self.child.wait(timeout)
        return self._parse_summary()

    def stop(self, grace: float = 20.0) -> dict:
        """Stops the controller (SIGINT first: it flushes trace and LCM) and returns its summary."""
        self.child.stop(grace)
        return self._parse_summary()

    def _parse_summary(self) -> dict:
        """The summary JSON; a controller that ended in FAULT (exit 3) still prints one, and the
        workflow that saw the fault reports it."""
        if self.child.returncode not in (0, CONTROLLER_ENDED_IN_FAULT):
            raise ProcessEnded(self.child.exit_problem())
        lines = [line for line in self.child.stdout_lines if line.startswith("{")]
        if not lines:
            raise ProcessEnded(f"robdvt_controller printed no summary: {self.child.stderr_tail()}")
        self.summary = json.loads(lines[-1])
        return self.summary

    def __exit__(self, *exc_info: object) -> None:
        if self.child.running():
            self.child.stop()
