"""The session key and Python's signing (robdvt/runtime/session_key.py), held to the
controller's own check (robdvt._core.MessageAuthenticator, lcm/message_auth.h)."""

import os
import stat

import lcm
import pytest

from robdvt import _core, cli
from robdvt.runtime.lcm_client import EXAM_COMMAND, PATH_MODEL, command_message, heartbeat_message
from robdvt.runtime.session_key import (
    AUTH_TRAILER,
    SESSION_KEY_ENV,
    TRAILER_BYTES,
    SessionKeyError,
    ensure_session_key,
    publish_signed,
    read_session_key,
    sign,
    write_session_key,
)

KEY = bytes(range(32))


def test_a_message_python_signs_is_authentic_to_the_controller_once():
    controller = _core.MessageAuthenticator(KEY)
    signed = sign(KEY, EXAM_COMMAND, command_message(5, 1, "HOLD").encode(), 77, 1)
    assert controller.check(EXAM_COMMAND, signed) == ("none", "")
    kind, reason = controller.check(EXAM_COMMAND, signed)
    assert kind == "replayed" and "field 'auth_counter'" in reason
    assert controller.check(EXAM_COMMAND, sign(KEY, EXAM_COMMAND, signed, 77, 2))[0] == "none"


def test_a_flipped_byte_another_key_or_channel_or_no_signature_is_unauthenticated():
    controller = _core.MessageAuthenticator(KEY)
    signed = sign(KEY, EXAM_COMMAND, heartbeat_message(5, 3), 77, 1)
    for at in (0, 20, len(signed) - TRAILER_BYTES + 3, len(signed) - 1):
        flipped = bytearray(signed)
        flipped[at] ^= 0x40
        assert controller.check(EXAM_COMMAND, bytes(flipped))[0] == "unauthenticated", at
    assert controller.check(PATH_MODEL, signed)[0] == "unauthenticated"
    other = sign(bytes(32), EXAM_COMMAND, heartbeat_message(5, 3), 77, 1)
    assert controller.check(EXAM_COMMAND, other)[0] == "unauthenticated"
    assert controller.check(EXAM_COMMAND, heartbeat_message(5, 3))[0] == "unauthenticated"
    assert controller.check(EXAM_COMMAND, signed)[0] == "none"  # none of those counted


def test_publish_signed_gives_each_message_a_new_counter_under_the_session_key(tmp_path, monkeypatch):
    key_file = write_session_key(tmp_path / "private" / "session.key")
    monkeypatch.setenv(SESSION_KEY_ENV, str(key_file))
    connection = lcm.LCM("memq://")
    received = []
    connection.subscribe(EXAM_COMMAND, lambda channel, data: received.append(data))
    for _ in range(3):
        publish_signed(connection, EXAM_COMMAND, heartbeat_message(5, 3))
        connection.handle_timeout(100)
    controller = _core.MessageAuthenticator(read_session_key(key_file))
    assert [controller.check(EXAM_COMMAND, data)[0] for data in received] == ["none"] * 3
    trailers = [AUTH_TRAILER.unpack_from(data, len(data) - TRAILER_BYTES) for data in received]
    assert len({sender for sender, _ in trailers}) == 1
    counters = [counter for _, counter in trailers]
    assert counters == sorted(counters) and len(set(counters)) == 3


def test_a_key_file_is_private_and_never_overwritten(tmp_path):
    path = write_session_key(tmp_path / "dir" / "session.key")
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700
    assert len(read_session_key(path)) == 32
    with pytest.raises(SessionKeyError, match="exists already"):
        write_session_key(path)
    path.chmod(0o640)
    with pytest.raises(SessionKeyError, match=r"mode 0640 lets others read"):
        read_session_key(path)
    path.chmod(0o600)
    path.write_text("abc\n")
    with pytest.raises(SessionKeyError, match="64 hexadecimal digits"):
        read_session_key(path)
    with pytest.raises(SessionKeyError, match="no-such"):
        read_session_key(tmp_path / "no-such")


def test_without_a_key_signing_fails_naming_the_variable(monkeypatch):
    monkeypatch.setenv(SESSION_KEY_ENV, "")  # unset for the test, restored after it
    with pytest.raises(SessionKeyError, match=SESSION_KEY_ENV):
        publish_signed(lcm.LCM("memq://"), EXAM_COMMAND, heartbeat_message(5, 3))


def test_the_process_that_starts_a_controller_makes_a_private_key_for_itself(monkeypatch):
    monkeypatch.setenv(SESSION_KEY_ENV, "")  # unset for the test, restored after it
    path = ensure_session_key()
    assert os.environ[SESSION_KEY_ENV] == str(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700
    assert ensure_session_key() == path  # its children and later controllers share it


def test_robdvt_session_key_writes_one_and_prints_the_export_line(tmp_path, capsys):
    target = tmp_path / "keys" / "exam.key"
    assert cli.main(["session-key", str(target)]) == 0
    assert capsys.readouterr().out.startswith(f"export {SESSION_KEY_ENV}={target}")
    assert len(read_session_key(target)) == 32
    assert cli.main(["session-key", str(target)]) == 2  # never overwritten
