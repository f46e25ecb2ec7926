"""`robdvt bench loop`: the controller's own tick compute and the simulation's speed."""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from robdvt.runtime.controller_process import ControllerProcess
from robdvt.sim.motion import controller_arguments


def run_loop_benchmark(phantom: Path, seconds: float, motion: Path | None = None) -> dict:
    """Runs the controller headless in --fast mode (HOLD) and returns its timing summary;
    `motion`: the patient moves by that scenario (the world evaluates its pose in every step).

    LCM publishing runs for real but into LCM's in-process memory provider (memq://), so the
    benchmark sends nothing on any network. The simulated sensors are off: this is the loop's
    own cost (bench/bench_sensors.py measures the controller with them).
    """
    with tempfile.TemporaryDirectory() as scratch:
        summary_path = Path(scratch) / "summary.json"
        with ControllerProcess(
            phantom, fast=True, duration=seconds, lcm_url="memq://", summary=summary_path,
            sensors=False, extra=controller_arguments(motion),
        ) as controller:
            summary = controller.wait(timeout=60.0 + 20.0 * seconds)
    return {
        "tick_compute_us": summary["tick_compute_us"],
        "sim_step_us": {key: summary["sim_step_us"][key] for key in ("p50", "p99", "max")},
        "motion": None if motion is None else str(motion),
        "realtime_factor": summary["realtime_factor"],
        "ticks": summary["ticks"],
        "sim_time_s": summary["sim_time_s"],
        "published_samples": summary["published_samples"],
        "dropped_samples": summary["dropped_samples"],
    }


def readme_line(result: dict) -> str:
    tick = result["tick_compute_us"]
    return (
        f"| loop (HOLD, --fast, {result['sim_time_s']:.0f} s) | tick compute p50/p99/max "
        f"{tick['p50']:.1f}/{tick['p99']:.1f}/{tick['max']:.1f} µs | sim step p50 "
        f"{result['sim_step_us']['p50']:.1f} µs | real-time factor "
        f"{result['realtime_factor']:.1f} |"
    )


def run_command(args: argparse.Namespace) -> int:
    """The command line's entry (robdvt.*.commands registers the arguments)."""
    result = run_loop_benchmark(args.phantom, args.seconds, args.motion)
    text = json.dumps(result, indent=2)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
    print(text)
    print(readme_line(result))
    return 0
