"""Files written whole or not at all: a full disk or a killed process never leaves a truncated
report behind."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

_UMASK = os.umask(0o022)
os.umask(_UMASK)


def write_atomically(path: Path, data: str | bytes) -> None:
    """Writes `data` to `path` through a temporary file beside it (flushed to disk, then renamed
    over `path`): `path` is the old file or the whole new one. On an OSError (no space left, a
    read-only file system) the temporary file is removed and the error raised."""
    path = Path(path)
    payload = data.encode() if isinstance(data, str) else data
    descriptor, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part",
                                             dir=path.parent)
    try:
        os.fchmod(descriptor, 0o666 & ~_UMASK)  # as open() would make it (mkstemp: 0600)
        with os.fdopen(descriptor, "wb") as file:
            file.write(payload)
            file.flush()
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise
