"""`robdvt bench loop|vf|plan|path|segmentation`: argument parsing only, the work is imported
when run (`robdvt bench controllers|exam`, studies: robdvt/study/commands.py)."""

from __future__ import annotations

import argparse
from pathlib import Path

from robdvt.runtime.arguments import (
    input_file,
    integer_in,
    output_directory,
    output_file,
)
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT
from robdvt.sim.motion import add_motion_argument

SHIPPED_MODEL = REPO_ROOT / "models" / "segmentation" / "unet.pt"
PREDECESSOR = REPO_ROOT / "models" / "segmentation" / "unet_v2.pt"
LOOP_SECONDS = 10.0  # s of robot time


def _loop(args: argparse.Namespace) -> int:
    from robdvt.bench.loop import run_command

    return run_command(args)


def _vf(args: argparse.Namespace) -> int:
    from robdvt.bench.vf import run_command

    return run_command(args)


def _plan(args: argparse.Namespace) -> int:
    import json

    from robdvt.bench.plan import run_bench
    from robdvt.runtime.netns import enter_network

    enter_network(owns_run=True)
    result = run_bench(args.phantoms, args.json, keep=args.keep, default=not args.no_default)
    print(json.dumps({key: result[key] for key in ("phantoms", "completed", "meet_targets")},
                     indent=2))
    print(f"bench plan: wrote {args.json}")
    return 0


def _path(args: argparse.Namespace) -> int:
    from robdvt.bench.path import run_benchmark

    run_benchmark(args.json, seeds=args.seeds, table_seeds=args.table_seeds)
    return 0


def _segmentation(args: argparse.Namespace) -> int:
    from robdvt.bench.segmentation import readme_tables, run_bench
    from robdvt.segmentation.evaluate import write_report

    result = run_bench(args.model, args.predecessor, args.phantoms, args.n, args.seed)
    write_report(result, args.json)
    tables = readme_tables(result)
    print(tables)
    if args.tables is not None:
        args.tables.parent.mkdir(parents=True, exist_ok=True)
        args.tables.write_text(tables + "\n")
    print(f"bench segmentation: wrote {args.json}")
    return 0


def register(commands: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
    parser = bench.add_parser("loop", help="controller tick compute and real-time factor (--fast)")
    parser.add_argument("--json", type=output_file, help="write the result here")
    parser.add_argument("--phantom", type=Path, default=DEFAULT_PHANTOM)
    parser.add_argument("--seconds", type=float, default=LOOP_SECONDS, help="simulated seconds")
    add_motion_argument(parser)
    parser.set_defaults(run=_loop)

    parser = bench.add_parser("vf", help="the paper's pHRI experiment: INTERACT with a simulated "
                                         "clinician (Table I, Figs. 9–10)")
    parser.add_argument("--json", type=output_file, required=True)
    parser.add_argument("--plot", type=output_directory,
                        help="directory for the Fig. 9- and 10-like pictures")
    parser.add_argument("--phantom", type=input_file, action="append",
                        help="phantom spec (repeatable; default: the default phantom)")
    parser.add_argument("--random-phantoms", type=integer_in(0, 20),
                        help="randomised phantoms added (default: 3 without --phantom, else 0)")
    parser.add_argument("--controllers", default="proposed,constrained,fundamental",
                        help="comma-separated force controllers")
    parser.add_argument("--seeds", type=integer_in(1, 100), default=3,
                        help="clinician seeds per phantom")
    parser.add_argument("--scenario", type=input_file,
                        default=REPO_ROOT / "scenarios" / "paper-phri.yaml")
    parser.add_argument("--tracking-laws", default="paper,feed_forward",
                        help="comma-separated contact.tracking_law values (default: both)")
    parser.add_argument("--styles", help="comma-separated clinician styles (expert, novice, "
                        "hurried; default: the scenario's)")
    parser.add_argument("--keep", type=output_directory,
                        help="keep each run's directory (trace.csv, config, clinician log) here")
    parser.set_defaults(run=_vf)

    parser = bench.add_parser("plan", help="robdvt plan --evaluate on the default and on "
                              "randomised phantoms: deviation, path to vein, time, late ticks")
    parser.add_argument("--phantoms", type=integer_in(0, 500), default=10,
                        help="randomised phantoms (default 10)")
    parser.add_argument("--no-default", action="store_true", help="skip the default phantom")
    parser.add_argument("--keep", type=output_directory,
                        help="keep every run (phantom, paths, pictures, metrics) in this directory")
    parser.add_argument("--json", type=output_file, required=True)
    parser.set_defaults(run=_plan)

    parser = bench.add_parser("path", help="path model accuracy on reference paths and timing")
    parser.add_argument("--json", required=True, type=output_file, help="JSON to write")
    parser.add_argument("--seeds", type=int, default=10, help="noise realisations per path")
    parser.add_argument("--table-seeds", type=int, default=5,
                        help="noise realisations per cell of the spacing × noise table")
    parser.set_defaults(run=_path)

    parser = bench.add_parser(
        "segmentation", help="shipped UNet vs its predecessor on benchmark phantoms, by variant")
    parser.add_argument("--json", type=output_file, required=True, help="JSON to write")
    parser.add_argument("--model", type=input_file, default=SHIPPED_MODEL)
    parser.add_argument("--predecessor", type=input_file, default=PREDECESSOR)
    parser.add_argument("--phantoms", type=integer_in(1, 10**4), default=20,
                        help="benchmark phantoms, unseen by the UNet (default 20)")
    parser.add_argument("--n", type=integer_in(1, 10**5), default=64,
                        help="frames per phantom (default 64)")
    parser.add_argument("--seed", type=integer_in(0, 2**62), default=1000,
                        help="seed of the frames' placements (default 1000)")
    parser.add_argument("--tables", type=Path, help="also write the docs/results.md tables here")
    parser.set_defaults(run=_segmentation)
