"""Commands from anyone (issue 20.11), with real processes in a private network: an impostor
without the session's key cannot redirect a sweep, its forged heartbeats cannot keep the
watchdog from firing, the real commander is told; a controller without a key does not start."""

import subprocess

import pytest
from robdvt._core import REJECTION_KINDS

from robdvt.runtime.controller_process import DEFAULT_PHANTOM, controller_binary
from robdvt.runtime.netns import private_network_env

# Real processes paced by the wall clock (the markers: conftest.py).
pytestmark = [pytest.mark.process, pytest.mark.realtime]

KIND = {kind.name: kind.value for kind in REJECTION_KINDS}


def test_an_impostor_without_the_key_is_refused_counted_named_and_the_commander_told(run_scenario):
    result = run_scenario("command_auth_lcm", timeout=300.0)
    # The impostor's SWEEP back to s = 0.06 at 12 N never took: the sweep went on at 6 N for A.
    assert result["min_s_after_impostor"] >= result["s_at_impostor"] - 1e-3, result
    on = result["sweeping_on"]
    assert on["mode"] == "SWEEP" and on["f_d"] == 6.0 and on["owner_is_a"], result
    assert on["s"] > result["s_at_impostor"], result
    # A was told at once (its client raised, naming the kind), not locked out.
    told = result["told"]
    assert told is not None, result
    assert told["kind"] in ("unauthenticated", "replayed"), told
    assert told["after_s"] < 2.0, told
    # Forged heartbeats did not keep a silent commander's sweep alive: the watchdog fired.
    reaction = result["silent_reaction"]
    assert "commander_silent" in reaction["faults"], reaction
    assert reaction["after_robot_s"] < 1.5, reaction
    # Every forged and replayed message was dropped, counted and named (CONTROLLER_STATUS while
    # the impostor went on; the summary once it had ended: each one, but for a loopback datagram
    # lost on a loaded machine).
    status, sent = result["status"], result["impostor"]
    assert status["unauthenticated_messages"] > 0 and status["replayed_messages"] > 0, status
    assert status["auth_rejection_kind"] in (KIND["unauthenticated"], KIND["replayed"]), status
    assert status["auth_rejection"].startswith("EXAM_COMMAND: field 'auth_"), status
    summary = result["summary"]
    assert sent["forged"] >= summary["unauthenticated_messages"] >= 0.95 * sent["forged"], result
    assert sent["replayed"] >= summary["replayed_messages"] >= 0.95 * sent["replayed"], result


def test_the_controller_does_not_start_on_lcm_without_a_session_key(tmp_path):
    env = {k: v for k, v in private_network_env().items() if k != "ROBDVT_SESSION_KEY"}
    argv = [str(controller_binary()), "--phantom", str(DEFAULT_PHANTOM), "--duration", "0.01"]
    missing = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=60,
                             check=False)
    assert missing.returncode == 2, missing.stderr
    assert "no session key" in missing.stderr and "--session-key" in missing.stderr
    readable = tmp_path / "session.key"
    readable.write_text("00" * 32 + "\n")
    readable.chmod(0o644)
    loose = subprocess.run([*argv, "--session-key", str(readable)], env=env, capture_output=True,
                           text=True, timeout=60, check=False)
    assert loose.returncode == 2, loose.stderr
    assert str(readable) in loose.stderr and "mode 0644" in loose.stderr
