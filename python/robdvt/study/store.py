"""A study's results: DIR/results.jsonl, one JSON object per finished task, appended as each
task finishes, so that a study killed at any moment keeps everything it had finished.

Record: {"key": the task's key, "result": what its run returned, "error": why it failed or None,
"wall_s", "node", "finished_utc"}. Loading keeps the first record of a key and counts any later
one as a duplicate (never counted twice); a last line cut short by a kill mid-write is dropped
(and the file truncated to its last whole line, so that appending goes on cleanly); any other
line that is not JSON is an error naming the file and line.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

RESULTS_FILE = "results.jsonl"


class ResultStore:
    def __init__(self, directory: Path) -> None:
        self.path = Path(directory) / RESULTS_FILE
        self.records: dict[str, dict] = {}
        self.duplicates = 0
        self.torn_lines = 0
        self._load()

    def _load(self) -> None:
        if not self.path.is_file():
            return
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        complete = data.endswith(b"\n") or not data
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
                key = record["key"]
            except (json.JSONDecodeError, KeyError, TypeError) as error:
                if number == len(lines) and not complete:
                    self.torn_lines += 1
                    break
                raise ValueError(f"{self.path}: line {number} is not a task record ({error})") \
                    from error
            if key in self.records:
                self.duplicates += 1
            else:
                self.records[key] = record
        if not complete:
            cut = data.rfind(b"\n") + 1
            print(f"study: {self.path}: dropped a last line cut short ({len(data) - cut} bytes; "
                  "its task runs again)", file=sys.stderr)
            with open(self.path, "r+b") as file:
                file.truncate(cut)

    def __contains__(self, key: str) -> bool:
        return key in self.records

    def __len__(self) -> int:
        return len(self.records)

    def add(self, record: dict) -> bool:
        """Appends a finished task's record (one write, then fsync); False, and nothing written,
        when its key is already stored."""
        key = record["key"]
        if key in self.records:
            self.duplicates += 1
            return False
        line = (json.dumps(record, separators=(",", ":")) + "\n").encode()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        descriptor = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(descriptor, line)
            os.fsync(descriptor)
        finally:
            os.close(descriptor)
        self.records[key] = record
        return True
