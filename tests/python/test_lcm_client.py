"""ControllerClient releases its LCM instance's file descriptors when closed (its handlers are a
reference cycle through the LCM object that the garbage collector cannot break), and its
heartbeat keeper process with them."""

from __future__ import annotations

import gc
import os

from robdvt.runtime.lcm_client import ControllerClient
from robdvt.runtime.session_key import SESSION_KEY_ENV, write_session_key


def open_descriptors() -> int:
    return len(os.listdir("/proc/self/fd"))


def test_closed_clients_leak_no_file_descriptors():
    gc.collect()
    before = open_descriptors()
    for _ in range(50):
        client = ControllerClient("memq://")  # in-process provider: no network
        assert open_descriptors() > before  # the client holds descriptors while it lives ...
        client.close()
        del client
    gc.collect()
    assert open_descriptors() == before  # ... and none is left after 50 of them


def test_a_keeper_ends_with_its_client_and_a_dead_keeper_is_named_not_fatal(capsys, tmp_path,
                                                                          monkeypatch):
    # Commands are signed with the session's key (the keeper, a child, reads the same file).
    monkeypatch.setenv(SESSION_KEY_ENV, str(write_session_key(tmp_path / "key" / "session.key")))
    client = ControllerClient("memq://", keep_alive=True)
    keeper = client._keeper.process
    client.send("HOLD")
    client.close()
    assert keeper.poll() == 0  # its stdin closed: it exited at once, no process left behind

    client = ControllerClient("memq://", keep_alive=True)
    client._keeper.process.kill()
    client._keeper.process.wait()
    client.send("HOLD")  # the keeper's pipe is broken: the client goes on heartbeating itself
    client.send("HOLD")
    assert "heartbeat keeper killed by SIGKILL" in capsys.readouterr().err
    client.close()
