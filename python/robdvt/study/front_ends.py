"""The `robdvt bench` commands that are studies: each builds its StudySpec from its options, runs
it through the study runner (local Ray with `--jobs` CPUs, or the cluster at `--address`) into
its study directory (resumed when run again with the same options) and writes the study's
summary as its JSON."""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

from robdvt.study.benchmarks import spec_from_dict
from robdvt.study.report import build_report
from robdvt.study.runner import run_spec


def _workers(args: argparse.Namespace) -> int | None:
    if args.jobs is not None and args.address is not None:
        raise ValueError("--jobs sizes a local Ray; a cluster (--address) has its own CPUs")
    return args.jobs


def _run(data: dict, command: str, args: argparse.Namespace, out: Path) -> dict:
    """Runs the study of `data` (a spec's contents) into `out`; its report (study/report.py)."""
    spec = spec_from_dict(data, command)
    run_spec(spec, out, args.address, _workers(args))
    return build_report(out)


def _write_json(summary: dict, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=2) + "\n")


def controllers_command(args: argparse.Namespace) -> int:
    """`robdvt bench controllers`: the whole grid (bench/controllers.py) as a study in --work."""
    from robdvt.bench.controllers import readme_text

    report = _run({"benchmark": "controllers", "name": "bench-controllers",
                   "phantoms": {"default": True, "random": args.random},
                   "sensor_seeds": args.seeds}, "robdvt bench controllers", args, args.work)
    summary = report["summary"]
    _write_json(summary, args.json)
    if args.plot is not None:
        violins = args.work / "report" / "violins.png"
        if not violins.is_file():
            raise RuntimeError(f"{args.work}: no completed run to plot")
        args.plot.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(violins, args.plot / "violins.png")
    print(json.dumps({key: summary[key] for key in ("target", "tick_compute_us", "faulted_runs",
                                                     "skipped_phantoms", "failed_tasks")},
                     indent=2))
    print(readme_text(summary))
    print(f"bench controllers: wrote {args.json}; the study ({report['finished']} of "
          f"{report['tasks']} runs) is {args.work} (report.html)")
    return 0


def exam_command(args: argparse.Namespace) -> int:
    """`robdvt bench exam`: the exam study of `--phantoms` randomised phantoms in --keep (else a
    directory removed afterwards)."""
    if args.style != "expert" and args.mode != "assisted":
        raise ValueError("--style is the simulated clinician's: only with --mode assisted")
    out = args.keep if args.keep is not None else Path(tempfile.mkdtemp(prefix="robdvt-bench-exam-"))
    try:
        report = _run({"benchmark": "exam", "name": "bench-exam",
                       "phantoms": {"default": False, "random": args.phantoms},
                       "scenarios": {"mode": [args.mode]},
                       "settings": {"site_spacing": args.site_spacing, "repeats": args.repeats,
                                    "max_sites": args.max_sites, "planned": args.planned,
                                    "style": args.style, "keep_logs": args.keep is not None},
                       "pacing": "realtime" if args.realtime else "lockstep"},
                      "robdvt bench exam", args, out)
    finally:
        if args.keep is None:
            shutil.rmtree(out, ignore_errors=True)
    summary = report["summary"]
    summary["settings"]["jobs"] = args.jobs
    _write_json(summary, args.json)
    print(json.dumps({key: summary[key] for key in ("site_veins", "phantom_detection",
                                                     "repeatability", "failed_exams", "exam",
                                                     "failed_tasks")}, indent=2))
    print(f"bench exam: wrote {args.json}" + (f"; the study is {out} (report.html)"
                                               if args.keep is not None else ""))
    return 0
