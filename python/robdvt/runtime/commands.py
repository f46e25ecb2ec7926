"""`robdvt network up|down` (a shared private LCM network for processes started by hand),
`robdvt session-key` (the key their commands are signed with) and `robdvt controller ...` (the
C++ controller, on the same network rule as every robdvt command)."""

from __future__ import annotations

import argparse
import os


def _network(args: argparse.Namespace) -> int:
    from robdvt.runtime.netns import NETNS_ENV, network_down, network_up

    if args.action == "up":
        pid, path = network_up()
        print(f"export {NETNS_ENV}={path}   # robdvt network down {pid} ends it")
    else:
        if not args.namespace:
            raise ValueError(f"robdvt network down: name the namespace (its path or pid, or set "
                             f"{NETNS_ENV})")
        network_down(args.namespace)
    return 0


def _session_key(args: argparse.Namespace) -> int:
    import tempfile
    from pathlib import Path

    from robdvt.runtime.session_key import SESSION_KEY_ENV, write_session_key

    path = Path(args.file) if args.file else Path(
        tempfile.mkdtemp(prefix="robdvt-session-")) / "session.key"  # a new 0700 directory
    write_session_key(path)
    print(f"export {SESSION_KEY_ENV}={path.resolve()}   # give it to every terminal of the session")
    return 0


def _controller(args: argparse.Namespace) -> int:
    from robdvt.runtime.controller_process import controller_binary
    from robdvt.runtime.netns import enter_network

    lcm_url = next((a.split("=", 1)[1] for a in args.arguments if a.startswith("--lcm-url=")), None)
    if "--lcm-url" in args.arguments:
        lcm_url = args.arguments[args.arguments.index("--lcm-url") + 1]
    if not {"--help", "-h", "--no-lcm"} & set(args.arguments):
        enter_network(owns_run=False, lcm_url=lcm_url)
    binary = str(controller_binary())
    os.execv(binary, [binary, *args.arguments])
    return 1  # not reached: execv replaces this process


def register(commands: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("network", help="a private LCM network shared by several "
                                 "terminals (ROBDVT_NETNS)")
    parser.add_argument("action", choices=("up", "down"))
    parser.add_argument("namespace", nargs="?", default=os.environ.get("ROBDVT_NETNS"),
                        help="down: the namespace path or holder pid (default: $ROBDVT_NETNS)")
    parser.set_defaults(run=_network)

    parser = commands.add_parser("session-key", help="write a new session key (0600) that the "
                                 "controller and its commanders share (ROBDVT_SESSION_KEY)")
    parser.add_argument("file", nargs="?", help="where (default: a new private directory "
                        "under the temporary directory); never overwritten")
    parser.set_defaults(run=_session_key)

    parser = commands.add_parser("controller", help="run robdvt_controller on the LCM network "
                                 "(ROBDVT_NETNS); arguments go to it (try --help)",
                                 add_help=False)
    parser.set_defaults(run=_controller, passes_arguments_on=True)
