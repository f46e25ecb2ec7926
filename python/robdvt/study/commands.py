"""`robdvt study run SPEC.yaml --out DIR [--address ADDR] [--workers N]`, `robdvt study report
DIR`, and the `robdvt bench` commands that are studies (study/front_ends.py): argument parsing
only, the work is imported when run."""

from __future__ import annotations

import argparse
from pathlib import Path

from robdvt.runtime.arguments import integer_in, number_in, output_directory, output_file
from robdvt.sim.operator import STYLES

RANDOM_PHANTOMS = 5  # bench controllers' defaults (kept here: --help must not import the benchmark)
SENSOR_SEEDS = 3


def _run(args: argparse.Namespace) -> int:
    from robdvt.study.report import build_report
    from robdvt.study.runner import run_study

    if args.workers is not None and args.address is not None:
        raise ValueError("--workers sizes a local Ray; a cluster (--address) has its own CPUs")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers: expected ≥ 1, got {args.workers}")
    session = run_study(args.spec, args.out, args.address, args.workers,
                        progress=not args.quiet)
    report = build_report(args.out)
    print(f"study: {session.get('ran', 0)} tasks run this session, {report['finished']} of "
          f"{report['tasks']} finished ({report['failed_tasks']} failed); wrote "
          f"{args.out}/report.json, report.html")
    return 0


def _report(args: argparse.Namespace) -> int:
    from robdvt.study.report import build_report

    report = build_report(args.dir)
    print(f"study: {report['finished']} of {report['tasks']} tasks finished; wrote "
          f"{args.dir}/report.json, report.html")
    return 0


def _bench_controllers(args: argparse.Namespace) -> int:
    from robdvt.study.front_ends import controllers_command

    return controllers_command(args)


def _bench_exam(args: argparse.Namespace) -> int:
    from robdvt.study.front_ends import exam_command

    return exam_command(args)


def _add_ray_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--jobs", type=integer_in(1, 1024), default=None, metavar="N",
                        help="CPUs of the local Ray: runs at a time (default: the machine's)")
    parser.add_argument("--address", default=None,
                        help="run on this Ray cluster instead (default: a local Ray on loopback)")


def register(commands, bench) -> None:
    study = commands.add_parser("study", help="run a benchmark as a Ray study; report it")
    sub = study.add_subparsers(dest="study_command", required=True, metavar="STUDY_COMMAND")
    run = sub.add_parser("run", help="run (or resume) the study of SPEC.yaml into --out")
    run.add_argument("spec", type=Path, help="the study's YAML (robdvt/study/spec.py)")
    run.add_argument("--out", type=output_directory, required=True, help="the study's directory (resumed)")
    run.add_argument("--address", default=None,
                     help="join this Ray cluster (default: a local Ray on loopback)")
    run.add_argument("--workers", type=int, default=None,
                     help="CPUs of the local Ray (default: the machine's)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(run=_run)
    report = sub.add_parser("report", help="DIR/report.json and report.html from DIR's store")
    report.add_argument("dir", type=Path)
    report.set_defaults(run=_report)

    parser = bench.add_parser(
        "controllers", help="the paper's controller × force × speed grid on the default and "
        "randomised phantoms, repeated seeds, 95 %% confidence intervals (a Ray study, resumable)")
    parser.add_argument("--json", type=output_file, required=True, help="write the summary here")
    parser.add_argument("--plot", type=output_directory, help="directory for the violin plot")
    parser.add_argument("--work", type=output_directory, default=Path("out/bench/controllers"),
                        help="the study's directory (spec, one record per finished run, report); "
                        "the same WORK and options resume an interrupted benchmark "
                        "(default: %(default)s)")
    parser.add_argument("--random", type=integer_in(0, 1000), default=RANDOM_PHANTOMS, metavar="N",
                        help="randomised phantoms besides the default one (default: %(default)s)")
    parser.add_argument("--seeds", type=integer_in(1, 100), default=SENSOR_SEEDS, metavar="N",
                        help="sensor seeds per phantom and cell (default: %(default)s)")
    _add_ray_arguments(parser)
    parser.set_defaults(run=_bench_controllers)

    parser = bench.add_parser("exam", help="the exam on randomised phantoms: site sensitivity "
                              "and specificity, DVT detection, repeatability (a Ray study)")
    parser.add_argument("--phantoms", type=integer_in(1, 500), default=20)
    parser.add_argument("--repeats", type=integer_in(0, 500), default=3,
                        help="examine the first N phantoms again with other sensor noise")
    parser.add_argument("--max-sites", type=integer_in(1, 1000),
                        help="test only the first N sites of each exam")
    parser.add_argument("--site-spacing", type=number_in(0.002, 0.1, unit="m"), default=0.010,
                        help="arc length between compression sites, m (default 0.010)")
    parser.add_argument("--mode", choices=("autonomous", "assisted"), default="autonomous",
                        help="who does each compression (assisted: the simulated clinician)")
    parser.add_argument("--style", choices=STYLES, default="expert",
                        help="the simulated clinician's style (--mode assisted)")
    parser.add_argument("--planned", action="store_true",
                        help="along the system's own plan (robdvt exam without --path), not the "
                        "phantom's oracle path")
    pacing = parser.add_mutually_exclusive_group()
    pacing.add_argument("--lockstep", dest="realtime", action="store_false",
                        help="robot time waits for the exam and seg serve (default; 1 CPU an exam)")
    pacing.add_argument("--realtime", dest="realtime", action="store_true",
                        help="each exam in real time (2 CPUs an exam, the quiet cores it needs)")
    _add_ray_arguments(parser)
    parser.add_argument("--keep", type=output_directory,
                        help="the study's directory, kept: every exam (phantom, log, report, "
                        "truth), resumed when run again with the same options")
    parser.add_argument("--json", type=output_file, required=True)
    parser.set_defaults(run=_bench_exam, realtime=False)
