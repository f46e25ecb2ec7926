"""Shared pytest helpers: running a scenario script inside a private network namespace, and the
order of the suite.

A module whose tests start real processes (the controller, seg serve, LCM traffic) says so with
`pytestmark = pytest.mark.process`; `make test-fast` leaves them out. Every such process runs in
a network namespace of its own (scenario_result, or the `robdvt` command's own), so pytest-xdist's
workers run them side by side without hearing each other."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from robdvt.runtime.netns import private_network_argv, private_network_env

# One BLAS and OpenMP thread in every test process and the processes they start (numpy is not
# imported yet: OpenBLAS reads these when it loads). pytest workers on 2 cores beside the
# controllers: an OpenBLAS pool per process spins against the others (one path fit took 6× the
# CPU of a single thread at load 12); no test needs more than one thread.
for _threads in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_threads, "1")

SCENARIOS = Path(__file__).parent / "scenarios"


def scenario_result(name: str, *args: str, timeout: float = 120.0) -> dict:
    """Runs tests/python/scenarios/NAME.py in a loopback-only network namespace; returns the JSON
    object it prints last. LCM multicast therefore never leaves the machine."""
    argv = private_network_argv([sys.executable, str(SCENARIOS / f"{name}.py"), *args])
    result = subprocess.run(
        argv, env=private_network_env(), capture_output=True, text=True, timeout=timeout,
        check=False,
    )
    assert result.returncode == 0, f"scenario {name} failed:\n{result.stdout}\n{result.stderr}"
    lines = [line for line in result.stdout.splitlines() if line.startswith("{")]
    assert lines, f"scenario {name} printed no result:\n{result.stdout}\n{result.stderr}"
    return json.loads(lines[-1])


@pytest.fixture
def run_scenario():
    """scenario_result as a fixture."""
    return scenario_result


def pytest_collection_modifyitems(config, items):
    """Real-process tests first: they are the long ones, so pytest-xdist's workers start on them
    before the short tests (a stable sort: the order within each kind is the collection's, the
    same on every worker)."""
    items.sort(key=lambda item: item.get_closest_marker("process") is None)


def pytest_configure(config):
    """The `fault_matrix` marker; and SIGINT's default handler: pytest-xdist starts its workers
    with SIGINT ignored, and a process started with SIGINT ignored keeps ignoring it (a Python
    child never raises KeyboardInterrupt): the tests that interrupt a workflow need what a
    terminal gives."""
    config.addinivalue_line(
        "markers", "fault_matrix: a case of a long fault matrix beyond its representative ones "
        "(one per workflow and process kind): `make test` leaves it out, `make test-faults` runs "
        "the whole matrix")
    signal.signal(signal.SIGINT, signal.default_int_handler)
