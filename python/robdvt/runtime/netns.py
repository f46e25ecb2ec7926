"""A private network namespace for LCM traffic.

LCM's UDP multicast must never leave this machine: every robdvt command that speaks LCM runs
inside a fresh network namespace whose only interface is loopback, with multicast routed to it.
"""

from __future__ import annotations

import os
import shutil
import sys

PRIVATE_NETNS_ENV = "ROBDVT_PRIVATE_NETNS"

# Brings loopback up inside the namespace and routes all multicast to it, then runs "$@".
_SETUP_SCRIPT = (
    "ip link set lo up && ip link set lo multicast on && "
    "ip route add 224.0.0.0/4 dev lo && exec \"$@\""
)


def in_private_network() -> bool:
    return os.environ.get(PRIVATE_NETNS_ENV) == "1"


def private_network_argv(argv: list[str]) -> list[str]:
    """The command line that runs `argv` inside a new loopback-only network namespace."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        raise RuntimeError(
            "LCM needs a private network namespace: install util-linux (unshare) and iproute2 (ip)"
        )
    unshare = ["unshare", "-n"] if os.geteuid() == 0 else ["unshare", "-r", "-n"]
    return [*unshare, "--", "sh", "-c", _SETUP_SCRIPT, "sh", *argv]


def private_network_env() -> dict[str, str]:
    return {**os.environ, PRIVATE_NETNS_ENV: "1"}


def reexec_in_private_network() -> None:
    """Re-runs this Python command inside a private network namespace (returns only if already in one)."""
    if in_private_network():
        return
    argv = private_network_argv([sys.executable, *sys.argv])
    os.execvpe(argv[0], argv, private_network_env())
