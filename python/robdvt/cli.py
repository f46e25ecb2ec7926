"""The `robdvt` command line: one entry point, one `commands` module per area.

Each module listed in COMMAND_MODULES defines ``register(commands, bench)``, adding its
sub-commands to the top-level ``commands`` and its benchmarks to ``robdvt bench``. They only
parse arguments: the work (and torch, matplotlib, open3d) is imported when a command runs, so
that `robdvt --help` starts at once (bench/bench_cli.py).
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys

from robdvt.runtime import failures

COMMAND_MODULES = [
    "robdvt.exam.commands",
    "robdvt.bench.commands",
    "robdvt.path.commands",
    "robdvt.planning.commands",
    "robdvt.sim.commands",
    "robdvt.segmentation.commands",
    "robdvt.runtime.commands",
    "robdvt.study.commands",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="robdvt", description=__doc__.splitlines()[0])
    parser.add_argument("--session-key", metavar="FILE", help="the session key commands are "
                        "signed with (sets ROBDVT_SESSION_KEY for the command and its children; "
                        "`robdvt session-key` writes one)")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    bench_parser = commands.add_parser("bench", help="run a benchmark and write JSON")
    bench = bench_parser.add_subparsers(dest="benchmark", required=True, metavar="BENCHMARK")
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(commands, bench)
    return parser


def _raise_terminated(signum: int, frame: object) -> None:
    raise failures.Terminated


def main(argv: list[str] | None = None) -> int:
    """Runs one command; its exit code as robdvt/runtime/failures.py defines them."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if getattr(args, "passes_arguments_on", False):
        args.arguments = extra  # `robdvt controller ...`: every argument is the controller's
    elif extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    if args.session_key:
        os.environ["ROBDVT_SESSION_KEY"] = os.path.abspath(args.session_key)
    previous_sigterm = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        return int(args.run(args) or 0)
    except failures.WorkflowFailure as error:
        print(f"robdvt {args.command}: failed: {error}", file=sys.stderr)
        return failures.EXIT_WORKFLOW_FAILED
    except (ValueError, FileNotFoundError, RuntimeError) as error:
        print(f"robdvt {args.command}: error: {error}", file=sys.stderr)
        return failures.EXIT_BAD_INPUT
    except OSError as error:  # the work could not write its results (a full disk, ...)
        print(f"robdvt {args.command}: failed: {error}", file=sys.stderr)
        return failures.EXIT_WORKFLOW_FAILED
    except KeyboardInterrupt:
        print(f"robdvt {args.command}: interrupted (SIGINT); the controller was stopped",
              file=sys.stderr)
        return failures.EXIT_INTERRUPTED
    except failures.Terminated:
        print(f"robdvt {args.command}: terminated (SIGTERM); the controller was stopped",
              file=sys.stderr)
        return failures.EXIT_TERMINATED
    finally:
        signal.signal(signal.SIGTERM, previous_sigterm)


if __name__ == "__main__":
    sys.exit(main())
