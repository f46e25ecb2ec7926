"""`robdvt exam`, `robdvt report`, `robdvt demo` and `robdvt sweep`: argument parsing only, the
work is imported when run."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from robdvt import _core
from robdvt.runtime.arguments import input_file, integer_in, number_in, output_directory
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, add_lockstep_argument
from robdvt.sim.motion import add_motion_argument
from robdvt.sim.operator import STYLES


def _demo(args: argparse.Namespace) -> int:
    from robdvt.exam.demo import run_command

    return run_command(args)


def _sweep(args: argparse.Namespace) -> int:
    from robdvt.exam.sweep import run_command

    return run_command(args)


def _exam(args: argparse.Namespace) -> int:
    from robdvt.exam.exam import run_command

    return run_command(args)


def _report(args: argparse.Namespace) -> int:
    from robdvt.exam.report import build_report
    from robdvt.runtime.failures import EXIT_WORKFLOW_FAILED

    report = build_report(args.log, args.out)
    print(f"report: {report['summary']['text']}")
    print(f"report: wrote {args.out}/report.html, report.json")
    if not report["summary"]["vouched"]:
        print(f"robdvt report: failed: cannot vouch for site(s) "
              f"{report['summary']['unvouched_sites']} of {args.log}: "
              f"{'; '.join(report['log']['digest']['problems']) or 'see report.json'}",
              file=sys.stderr)
        return EXIT_WORKFLOW_FAILED
    return 0


def register(commands: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("exam", help="the DVT compression exam: plan, test sites, "
                                 "record (exam.lcmlog), report (report.html)")
    parser.add_argument("--phantom", type=input_file, default=DEFAULT_PHANTOM)
    parser.add_argument("--out", type=output_directory, required=True)
    parser.add_argument("--mode", choices=("autonomous", "assisted"), default="autonomous")
    parser.add_argument("--style", choices=STYLES, default="expert",
                        help="the simulated clinician's style in the assisted mode (default: "
                        "%(default)s)")
    parser.add_argument("--site-spacing", type=number_in(0.002, 0.1, unit="m"), default=0.010,
                        help="arc length between compression sites, m (default 0.010)")
    parser.add_argument("--max-force", type=number_in(1.0, 100.0, unit="N"), default=12.0,
                        help="the most a compression presses, N (below "
                        "safety.max_contact_force)")
    parser.add_argument("--max-sites", type=integer_in(1, 1000),
                        help="test only the first N sites (a short exam)")
    parser.add_argument("--path", type=input_file,
                        help="path model JSON to examine along (default: planned)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the exam recorded in --out after its last completed site")
    add_lockstep_argument(parser)
    add_motion_argument(parser)
    parser.set_defaults(run=_exam)

    parser = commands.add_parser("report", help="rebuild an exam's report from its log alone")
    parser.add_argument("log", type=input_file, help="DIR/exam.lcmlog of `robdvt exam`")
    parser.add_argument("--out", type=output_directory, required=True)
    parser.set_defaults(run=_report)

    parser = commands.add_parser("demo", help="run the exam on a phantom and write a report")
    parser.add_argument("--phantom", type=input_file, default=DEFAULT_PHANTOM)
    parser.add_argument("--out", type=output_directory, default=Path("out/demo"))
    parser.set_defaults(run=_demo)

    parser = commands.add_parser("sweep", help="land, sweep the path under force control, retract")
    parser.add_argument("--phantom", type=input_file, default=DEFAULT_PHANTOM)
    parser.add_argument("--path", type=input_file,
                        help="path model JSON (default: the oracle path)")
    parser.add_argument("--force", type=number_in(0.5, 100.0, unit="N"), default=6.0,
                        help="desired contact force, N (below safety.max_contact_force)")
    parser.add_argument("--speed", type=number_in(0.0, 1.0, low_open=True, unit="m/s"),
                        default=0.015, help="scan speed, m/s (≤ safety.max_scan_speed, 0.03)")
    parser.add_argument("--controller", choices=_core.FORCE_CONTROLLERS, default="proposed")
    parser.add_argument("--gain", type=number_in(0.0, 0.1, unit="m/s per N"), default=0.0,
                        help="fundamental controller k, m/s per N (default 0.005)")
    parser.add_argument("--config", type=input_file, help="controller parameters (default: "
                        "config/controller.yaml)")
    parser.add_argument("--attach", action="store_true",
                        help="command the controller already running on this LCM network "
                        "(`robdvt network up`, `robdvt controller`) instead of starting one")
    add_motion_argument(parser)
    parser.add_argument("--out", type=output_directory, required=True)
    parser.set_defaults(run=_sweep)
