"""`robdvt study run SPEC.yaml --out DIR [--address ADDR] [--workers N]` and
`robdvt study report DIR`."""

from __future__ import annotations

import argparse
from pathlib import Path

from robdvt.runtime.arguments import output_directory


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
