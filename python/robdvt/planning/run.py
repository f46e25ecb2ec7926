"""`robdvt plan [coarse|fine]`: checks the arguments before anything moves, runs the stages in
a private network namespace (robdvt.planning.workflow) and prints the figures."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from robdvt.runtime.controller_process import pace_by_arguments
from robdvt.runtime.netns import enter_network

SUMMARY_KEYS = ("outcome", "deviation", "deviation_obs", "path_to_vein", "timing", "robot_time",
                "controller")


def request_of(args: argparse.Namespace):
    """The PlanRequest of the command line; ValueError/FileNotFoundError naming the argument."""
    from robdvt.planning.workflow import PlanRequest
    from robdvt.runtime.arguments import refuse_what_the_controller_would
    from robdvt.runtime.phases import SweepSettings

    if args.out is None:
        raise ValueError("--out: required (the directory to write)")
    if not Path(args.phantom).is_file():
        raise FileNotFoundError(f"{args.phantom}: phantom spec not found")
    refuse_what_the_controller_would(f"--force {args.force:g}, --speed {args.speed:g}", "SWEEP",
                                     f_d=args.force, v_s=args.speed)
    stage = args.plan_stage or "both"
    coarse_path = getattr(args, "coarse", None)
    if stage == "fine" and not Path(coarse_path).is_file():
        raise FileNotFoundError(f"--coarse {coarse_path}: path model not found")
    return PlanRequest(
        phantom=Path(args.phantom), out=Path(args.out), coarse=stage != "fine",
        fine=stage != "coarse", evaluate=bool(args.evaluate),
        coarse_path=None if stage != "fine" else Path(coarse_path),
        cloud_path=getattr(args, "cloud", None),
        sweep=SweepSettings(args.force, args.speed),
        first_centroid_px=None if args.first_centroid_px is None else tuple(args.first_centroid_px),
        motion=args.motion)


def run_command(args: argparse.Namespace) -> int:
    """The command line's entry (robdvt.planning.commands registers the arguments)."""
    from robdvt.planning.workflow import EXIT_CODES, run_planning

    request = request_of(args)
    if request.coarse_path is not None:  # fail on a bad file before the controller starts
        from robdvt.path.io import load_model
        from robdvt.planning.survey import load_cloud

        load_model(request.coarse_path)
        load_cloud(request.cloud_path or request.coarse_path.parent / "arm_cloud.npz")
    pace_by_arguments(args)
    enter_network(owns_run=True)
    metrics = run_planning(request)
    print(json.dumps({key: metrics[key] for key in SUMMARY_KEYS if key in metrics}, indent=2))
    print(f"plan: wrote {request.out}/metrics.json")
    if metrics["outcome"] != "completed":
        print(f"robdvt plan: {metrics['outcome']}: {metrics['fault']['message']}", file=sys.stderr)
    return EXIT_CODES[metrics["outcome"]]
