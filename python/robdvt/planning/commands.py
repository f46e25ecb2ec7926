"""`robdvt plan [coarse|fine]`: argument parsing only, the work (and
open3d, scikit-image, OpenCV, matplotlib) is imported when run.

    robdvt plan coarse --phantom P --out DIR
        survey RGBD frame → coarse path: DIR/coarse.json, arm_cloud.npz, coarse.png, metrics.json
    robdvt plan fine --phantom P --coarse FILE [--cloud FILE] --out DIR
        sweep the coarse path with seg serve → fine path: DIR/fine.json, fine.png, metrics.json
    robdvt plan --phantom P --out DIR [--evaluate]
        both; --evaluate sweeps each path once more: deviation.png, deviation.csv, deviation.*

Each takes --lockstep (real time by default).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from robdvt.runtime.arguments import output_directory
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, add_lockstep_argument
from robdvt.sim.motion import add_motion_argument


def _plan(args: argparse.Namespace) -> int:
    from robdvt.planning.run import run_command

    return run_command(args)


def _add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    add_lockstep_argument(parser)
    parser.add_argument("--force", type=float, default=2.0,
                        help="contact force of the planning sweeps, N (default 2)")
    parser.add_argument("--speed", type=float, default=0.025,  # workflow.PLANNING_SWEEP's
                        help="scan speed of the planning sweeps, m/s (default 0.025)")
    parser.add_argument("--first-centroid-px", type=float, nargs=2, metavar=("ROW", "COL"),
                        help="pick the first vein centre nearest this pixel (default: the "
                             "detection nearest the image's horizontal centre)")


def register(commands: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
    plan = commands.add_parser(
        "plan", help="plan the scan path: RGBD skeleton (coarse), then the vein (fine)",
        description="Without a stage: coarse then fine path in one controller run.")
    plan.add_argument("--phantom", type=Path, default=DEFAULT_PHANTOM)
    plan.add_argument("--out", type=output_directory, help="directory to write (required)")
    plan.add_argument("--evaluate", action="store_true",
                      help="then sweep each path once more and measure the vein's deviation "
                           "from the image centre line (Fig. 8b)")
    _add_sweep_arguments(plan)
    add_motion_argument(plan)
    plan.set_defaults(run=_plan)
    stages = plan.add_subparsers(dest="plan_stage", metavar="STAGE")
    coarse = stages.add_parser("coarse", help="coarse path from one survey RGBD frame")
    coarse.add_argument("--phantom", type=Path, default=DEFAULT_PHANTOM)
    coarse.add_argument("--out", type=output_directory, required=True)
    add_motion_argument(coarse)
    add_lockstep_argument(coarse)
    coarse.set_defaults(run=_plan, evaluate=False)
    fine = stages.add_parser("fine", help="fine path from an ultrasound sweep of a coarse path")
    fine.add_argument("--phantom", type=Path, default=DEFAULT_PHANTOM)
    fine.add_argument("--coarse", type=Path, required=True, help="coarse path model JSON")
    fine.add_argument("--cloud", type=Path,
                      help="arm point cloud (default: arm_cloud.npz beside --coarse)")
    fine.add_argument("--out", type=output_directory, required=True)
    _add_sweep_arguments(fine)
    add_motion_argument(fine)
    fine.set_defaults(run=_plan, evaluate=False)
