"""Argument types for the command line: every bad value is refused before any work starts, with
a message naming the value and what was expected (argparse prefixes the option name)."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from pathlib import Path


def number_in(low: float, high: float, *, low_open: bool = False,
              unit: str = "") -> Callable[[str], float]:
    """A finite number in [low, high] (or (low, high] with low_open)."""
    interval = f"{'(' if low_open else '['}{low:g}, {high:g}]{' ' + unit if unit else ''}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number in {interval}, got '{text}'") from None
        inside = (value > low if low_open else value >= low) and value <= high
        if not math.isfinite(value) or not inside:
            raise argparse.ArgumentTypeError(f"expected a number in {interval}, got {text}")
        return value

    return parse


def integer_in(low: int, high: int) -> Callable[[str], int]:
    """An integer in [low, high]."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an integer in [{low}, {high}], got '{text}'") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected an integer in [{low}, {high}], got {value}")
        return value

    return parse


def input_file(text: str) -> Path:
    """An existing, non-empty regular file."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path}: is a directory, expected a file")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise argparse.ArgumentTypeError(f"{path}: is empty")
    return path


def output_file(text: str) -> Path:
    """A file to write: not a directory, in a directory that exists (writable) or can be made."""
    path = _output_path(text, "a file name")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path}: is a directory, expected a file name")
    _check_creatable(path.parent, path)
    return path


def output_directory(text: str) -> Path:
    """A directory to write into: an existing writable directory, or a path where one can be
    made."""
    path = _output_path(text, "a directory")
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{path}: is a file, expected a directory")
    _check_creatable(path, path)
    return path


def _output_path(text: str, expected: str) -> Path:
    # Path("") is ".": an empty option would silently write into the current directory.
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected {expected}, got an empty path")
    return Path(text)


def _check_creatable(directory: Path, output: Path) -> None:
    """`directory` (where `output` goes) is one, or can be made: its nearest existing ancestor is
    a directory this process may write into (not on a read-only file system)."""
    for ancestor in (directory, *directory.parents):
        if ancestor.exists():
            if not ancestor.is_dir():
                raise argparse.ArgumentTypeError(f"{output}: {ancestor} is a file, not a directory")
            if not os.access(ancestor, os.W_OK | os.X_OK):
                raise argparse.ArgumentTypeError(
                    f"{output}: {ancestor} is not writable (permissions or a read-only file "
                    "system)")
            return


def refuse_overwrite(path: Path, overwrite: bool, option: str) -> None:
    """A ValueError if `path` exists and the user did not pass --overwrite."""
    if path.exists() and not overwrite:
        raise ValueError(f"{option} {path}: exists (pass --overwrite to replace it)")


def refuse_what_the_controller_would(options: str, mode: str, config: Path | None = None,
                                     **fields: object) -> None:
    """A ValueError naming `options` (e.g. "--force 20, --speed 0.015") when the controller
    (with `config`) would refuse the `mode` command they make — checked by the controller's own
    rule before anything starts, so bad input is exit 2, not a refused command after start-up."""
    from robdvt.runtime.lcm_client import command_refusal

    if (reason := command_refusal(mode, config, **fields)) is not None:
        raise ValueError(f"{options}: the controller would refuse this {mode}: {reason}")
