"""The path model on disk (JSON, schema in cpp/include/robdvt/path/path_model_json.h) and on the
wire (LCM path_model_t on channel PATH_MODEL), and the waypoint/evaluation CSV files of the CLI.

Every reader validates what it reads and raises ValueError naming the file and the field.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from robdvt import _core

WAYPOINT_COLUMNS = ("x", "y", "z", "ax", "ay", "az")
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
def read_waypoints_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 3) and probe-axis vectors (N, 3), B, from a CSV with columns x,y,z,ax,ay,az."""
    try:
        with open(path, newline="") as file:
            rows = list(csv.reader(file))
    except OSError as error:
        raise FileNotFoundError(f"{path}: cannot read ({error.strerror})") from error
    if not rows:
        raise ValueError(f"{path}: empty file, expected a header {','.join(WAYPOINT_COLUMNS)}")
    header = [name.strip() for name in rows[0]]
    for name in WAYPOINT_COLUMNS:
        if name not in header:
            raise ValueError(f"{path}: missing column '{name}'")
    body = [row for row in rows[1:] if any(cell.strip() for cell in row)]
    if len(body) < 2:
        raise ValueError(f"{path}: expected at least 2 waypoints, got {len(body)}")
    columns = [header.index(name) for name in WAYPOINT_COLUMNS]
    values = np.empty((len(body), len(columns)))
    for line, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise ValueError(f"{path}: line {line}: expected {len(header)} fields, got {len(row)}")
        for j, (name, column) in enumerate(zip(WAYPOINT_COLUMNS, columns)):
            try:
                values[line - 2, j] = float(row[column])
            except ValueError:
                raise ValueError(
                    f"{path}: line {line}, column '{name}': '{row[column]}' is not a number"
                ) from None
    if (bad := np.argwhere(~np.isfinite(values))).size:
        line, j = bad[0]
        raise ValueError(
            f"{path}: line {line + 2}, column '{WAYPOINT_COLUMNS[j]}': not a finite number"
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
