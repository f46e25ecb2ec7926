"""`robdvt seg serve` as a child process of a workflow (in the workflow's network namespace):
US_FRAME → VESSEL_OBS beside the controller."""

from __future__ import annotations

import json
import sys

from robdvt.runtime.failures import ProcessEnded
from robdvt.runtime.processes import ChildProcess


class SegServe(ChildProcess):
    """seg serve, quiet; summary() stops it and returns the statistics it printed."""

    def __init__(self) -> None:
        super().__init__([sys.executable, "-m", "robdvt.cli", "seg", "serve", "--quiet"],
                         "robdvt seg serve")

    def summary(self) -> dict:
        """The statistics seg serve printed when it stopped; ProcessEnded if it did not."""
        self.stop()
        lines = [line for line in self.stdout_lines if line.startswith('{"seg_serve"')]
        if self.returncode != 0 or not lines:
            raise ProcessEnded(self.exit_problem() or "robdvt seg serve printed no summary")
        return json.loads(lines[-1])["seg_serve"]
