"""The session key that authenticates every command to a controller (docs/safety.md, "Command
authentication"; the receiving side is cpp/include/robdvt/lcm/message_auth.h).

EXAM_COMMAND, PATH_MODEL, PATH_OFFSET, PEDAL and SIM_OPERATOR_WRENCH end in three fields, the
last 48 bytes of their encoding: auth_sender (random per process), auth_counter (increasing per
process, from 1) and auth_mac = HMAC-SHA256(key, channel || 0x00 || everything before auth_mac).
The controller drops a message without this session's MAC (`unauthenticated`) or with a counter
it has seen (`replayed`), counts it and names it on CONTROLLER_STATUS.

The key is 32 random bytes, written as 64 hexadecimal digits to a file only its user may read
(0600, in a 0700 directory). Its path travels in $ROBDVT_SESSION_KEY: the process that starts a
controller (ControllerProcess) creates one for itself and its children unless the variable is
set, and passes it to the controller (--session-key); its commanders (this process's clients,
the heartbeat keeper, the simulated clinician, robdvt_viewer) read the same file. Processes
started by hand share one: `robdvt session-key` prints the `export ROBDVT_SESSION_KEY=...` to
give every terminal (or pass `robdvt --session-key FILE ...`, `robdvt_controller --session-key
FILE`).
"""

from __future__ import annotations

import atexit
import hashlib
import hmac
import os
import secrets
import shutil
import stat
import struct
import tempfile
import threading
from pathlib import Path

import lcm

SESSION_KEY_ENV = "ROBDVT_SESSION_KEY"
KEY_BYTES = 32
MAC_BYTES = 32
AUTH_TRAILER = struct.Struct(">qq")  # auth_sender, auth_counter (big-endian, as LCM encodes)
TRAILER_BYTES = AUTH_TRAILER.size + MAC_BYTES
FINGERPRINT_BYTES = 8


class SessionKeyError(ValueError):
    """No usable session key (exit 2: bad input), naming the file or the variable."""


def write_session_key(path: Path) -> Path:
    """Writes a new random key to `path` (which must not exist), mode 0600; its directory is
    created mode 0700 if missing. Returns the path."""
    path = Path(path)
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    try:
        descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise SessionKeyError(f"session key file '{path}' exists already (a key is never "
                              f"overwritten: the running commanders use it)") from None
    with os.fdopen(descriptor, "w") as file:
        file.write(secrets.token_hex(KEY_BYTES) + "\n")
    return path


def read_session_key(path: str | os.PathLike) -> bytes:
    """The key in `path`, which must be a regular file of this user that neither group nor
    others may read or write, holding 64 hexadecimal digits (the rule of readSessionKeyFile)."""
    named = f"session key file '{path}'"
    try:
        info = os.stat(path)
    except OSError as error:
        raise SessionKeyError(f"{named}: {error.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise SessionKeyError(f"{named}: not a regular file")
    if info.st_uid != os.geteuid():
        raise SessionKeyError(f"{named}: owned by another user")
    if info.st_mode & 0o077:
        raise SessionKeyError(f"{named}: mode {stat.S_IMODE(info.st_mode):04o} lets others read "
                              "or write it (expected 0600)")
    text = Path(path).read_text(errors="replace").removesuffix("\n")
    try:
        key = bytes.fromhex(text) if len(text) == 2 * KEY_BYTES else b""
    except ValueError:
        key = b""
    if len(key) != KEY_BYTES:
        raise SessionKeyError(f"{named}: expected 64 hexadecimal digits (`robdvt session-key` "
                              "writes one)")
    return key


def session_key_path() -> Path:
    """$ROBDVT_SESSION_KEY; SessionKeyError if it is not set."""
    path = os.environ.get(SESSION_KEY_ENV)
    if not path:
        raise SessionKeyError(f"no session key: commands to a controller must be signed with "
                              f"its key; set {SESSION_KEY_ENV} (`robdvt session-key` writes one "
                              f"and prints the line) or pass `robdvt --session-key FILE`")
    return Path(path)


def ensure_session_key() -> Path:
    """The session's key file for a controller this process starts: $ROBDVT_SESSION_KEY if set,
    else a new one in a private directory for this process and its children (the variable is
    set to it) that is removed when this process exits."""
    if os.environ.get(SESSION_KEY_ENV):
        path = session_key_path()
        read_session_key(path)
        return path
    directory = tempfile.mkdtemp(prefix="robdvt-session-")  # mode 0700
    atexit.register(shutil.rmtree, directory, ignore_errors=True)
    path = write_session_key(Path(directory) / "session.key")
    os.environ[SESSION_KEY_ENV] = str(path)
    return path


def sign(key: bytes, channel: str, encoded: bytes, sender: int, counter: int) -> bytes:
    """`encoded` (an encoding of an authenticated type, auth fields last) with its trailer set:
    sender, counter and the MAC of everything before the MAC, bound to `channel`."""
    if len(encoded) < FINGERPRINT_BYTES + TRAILER_BYTES:
        raise ValueError(f"{len(encoded)} bytes cannot carry the auth fields: not an "
                         f"authenticated message type")
    head = encoded[:-TRAILER_BYTES] + AUTH_TRAILER.pack(sender, counter)
    return head + hmac.new(key, channel.encode() + b"\0" + head, hashlib.sha256).digest()


class MessageSigner:
    """One process's signing identity: a random sender id and its counter. publish() signs and
    publishes under one lock, so that messages leave in the order of their counters."""

    def __init__(self, key: bytes) -> None:
        self.key = key
        self.sender = secrets.randbelow(2**63 - 1) + 1
        self.counter = 0
        self._lock = threading.Lock()

    def publish(self, connection: lcm.LCM, channel: str, encoded: bytes) -> None:
        with self._lock:
            self.counter += 1
            connection.publish(channel, sign(self.key, channel, encoded, self.sender, self.counter))


_signers: dict[tuple[int, str], MessageSigner] = {}  # (pid, key file): a forked child signs anew
_signers_lock = threading.Lock()


def publish_signed(connection: lcm.LCM, channel: str, encoded: bytes) -> None:
    """Publishes `encoded` on `channel` signed with the session's key ($ROBDVT_SESSION_KEY; the
    key file is read once per process). SessionKeyError if there is none."""
    path = str(session_key_path())
    with _signers_lock:
        signer = _signers.get((os.getpid(), path))
        if signer is None:
            signer = _signers[(os.getpid(), path)] = MessageSigner(read_session_key(path))
    signer.publish(connection, channel, encoded)
