"""The path model on disk (JSON, schema in cpp/include/robdvt/path/path_model_json.h) and on the
wire (LCM path_model_t on channel PATH_MODEL), and the waypoint/evaluation CSV files of the CLI.

Every reader validates what it reads and raises ValueError naming the file and the field.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from robdvt import _core
from robdvt.path.fit import MAX_WAYPOINTS, outside_workspace, workspace_problem

WAYPOINT_COLUMNS = ("x", "y", "z", "ax", "ay", "az")
# A decimal number as written by numpy/CSV tools: no "nan", "inf", hex or "1_000" (which float()
# would take).
NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
EVALUATION_COLUMNS = ("s", "x", "y", "z", "qw", "qx", "qy", "qz")

ModelLike = _core.PathModel | _core.PathModelData


def _data(model: ModelLike) -> _core.PathModelData:
    return model.data() if isinstance(model, _core.PathModel) else model


def checked_model(
    data: _core.PathModelData, workspace: _core.WorkspaceBox | None, check_workspace: bool = True
) -> _core.PathModel:
    """The model of `data` after validation against `workspace` (None: the default box), or of its
    structure only if not check_workspace."""
    if not check_workspace:
        reason = _core.check_path_model_structure(data)
    else:
        reason = _core.validate_path_model(data, workspace or _core.WorkspaceBox())
    if reason is not None:
        raise ValueError(reason)
    return _core.PathModel(data)


# ------------------------------------------------------------------------------------------ JSON
def model_to_json(model: ModelLike) -> str:
    return _core.path_model_data_to_json(_data(model))


def save_model(model: ModelLike, path: str | Path) -> None:
    Path(path).write_text(model_to_json(model))


def load_model_data(path: str | Path) -> _core.PathModelData:
    """Parses a model file (schema only); ValueError "<path>: field '<name>': <problem>"."""
    try:
        text = Path(path).read_text()
    except OSError as error:
        raise FileNotFoundError(f"{path}: cannot read ({error.strerror})") from error
    try:
        return _core.path_model_data_from_json(text)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from error


def load_model(
    path: str | Path, workspace: _core.WorkspaceBox | None = None, check_workspace: bool = True
) -> _core.PathModel:
    """Reads and validates a model file: against `workspace` (None: the default box), or only its
    structure if not check_workspace."""
    data = load_model_data(path)
    try:
        return checked_model(data, workspace, check_workspace)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from error


# ------------------------------------------------------------------------------------------- LCM
def encode_lcm(model: ModelLike, utime: int) -> bytes:
    """An encoded path_model_t (the C++ codec, lcm/path_model_lcm.h); ValueError if the model's
    structure is malformed."""
    return _core.path_model_data_to_lcm(_data(model), utime)


def decode_lcm(buffer: bytes) -> _core.PathModelData:
    """Decodes a PATH_MODEL message with the controller's own decoder (not validated); ValueError
    naming what is wrong if it is not a path_model_t."""
    return _core.path_model_data_from_lcm(buffer)


def receive_model(buffer: bytes, workspace: _core.WorkspaceBox | None = None) -> _core.PathModel:
    """What a PATH_MODEL subscriber does: decode and validate against `workspace` (None: the
    default box); ValueError with the reason."""
    data = decode_lcm(buffer)
    try:
        return checked_model(data, workspace)
    except ValueError as error:
        raise ValueError(f"path_model_t {data.id} ('{data.source}') rejected: {error}") from error


# ------------------------------------------------------------------------------------------- CSV
def read_waypoints_csv(
    path: str | Path, workspace: _core.WorkspaceBox | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 3) and probe-axis vectors (N, 3), B, from a CSV with columns x,y,z,ax,ay,az;
    with a `workspace`, every point must lie inside it. ValueError names the line and column."""
    try:
        with open(path, newline="") as file:
            rows = list(csv.reader(file))
    except (OSError, UnicodeDecodeError) as error:
        reason = error.strerror if isinstance(error, OSError) else "not UTF-8 text"
        raise FileNotFoundError(f"{path}: cannot read ({reason})") from error
    except csv.Error as error:
        raise ValueError(f"{path}: not a CSV file ({error})") from error
    if not rows:
        raise ValueError(f"{path}: empty file, expected a header {','.join(WAYPOINT_COLUMNS)}")
    header = [name.strip() for name in rows[0]]
    for name in WAYPOINT_COLUMNS:
        if header.count(name) != 1:
            raise ValueError(f"{path}: {'missing' if name not in header else 'repeated'} column '{name}'")
    body = [(line, row) for line, row in enumerate(rows[1:], start=2) if any(c.strip() for c in row)]
    if len(body) < 2:
        raise ValueError(f"{path}: expected at least 2 waypoints, got {len(body)}")
    if len(body) > MAX_WAYPOINTS:
        raise ValueError(f"{path}: {len(body)} waypoints, more than {MAX_WAYPOINTS}")
    columns = [header.index(name) for name in WAYPOINT_COLUMNS]
    values = np.empty((len(body), len(columns)))
    for k, (line, row) in enumerate(body):
        if len(row) != len(header):
            raise ValueError(f"{path}: line {line}: expected {len(header)} fields, got {len(row)}")
        for j, (name, column) in enumerate(zip(WAYPOINT_COLUMNS, columns)):
            text = row[column].strip()
            if not NUMBER.fullmatch(text):
                raise ValueError(f"{path}: line {line}, column '{name}': '{row[column]}' is not a number")
            values[k, j] = float(text)
    if (bad := np.argwhere(~np.isfinite(values))).size:
        k, j = bad[0]
        raise ValueError(
            f"{path}: line {body[k][0]}, column '{WAYPOINT_COLUMNS[j]}': not a finite number"
        )
    if workspace is not None and (outside := outside_workspace(values[:, :3], workspace)).size:
        k = outside[0]
        raise ValueError(
            f"{path}: line {body[k][0]}: waypoint {workspace_problem(values[k, :3], workspace)}"
        )
    return values[:, :3], values[:, 3:]


def write_evaluation_csv(path: str | Path, model: _core.PathModel, count: int) -> np.ndarray:
    """Writes s,x,y,z,qw,qx,qy,qz at `count` evenly spaced s in [0, 1]; returns the table."""
    if count < 2:
        raise ValueError(f"--n: need at least 2 samples, got {count}")
    s = np.linspace(0.0, 1.0, count)
    table = np.column_stack([s, model.position(s), model.orientation(s)])
    np.savetxt(
        path, table, delimiter=",", header=",".join(EVALUATION_COLUMNS), comments="", fmt="%.12g"
    )
    return table
