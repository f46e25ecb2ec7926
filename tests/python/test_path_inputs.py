"""Bad path inputs through the real CLI (`robdvt path fit|eval`): waypoints checked against the
workspace before fitting, path JSON as strict as the YAML files, and fuzzed model and waypoint
files that must each end in a clean exit (0, or 2 with a reason), never a traceback or a NaN."""

from __future__ import annotations

import functools
import json
import random
from pathlib import Path

import numpy as np
import pytest

from robdvt import _core, cli
from robdvt.path import fit_path
from robdvt.path.reference import REFERENCE_PATHS

DATA = Path(__file__).resolve().parents[1] / "data"
GOLDEN_MODEL = DATA / "golden_path_model.json"
TOKENS = (".inf", "-.inf", "~", "null", "'3.0'", "0x10", "NaN", "Infinity", "1e308", "-1e308",
          "1e400", "[]", "{}", "[[", "]]", '"', ",", ":", "true", "-0", "\\u0000", "  ", "\n",
          '"count": 300', '"x": 1', "3.", ".5", "+1", "01")


def _waypoint_csv(path: Path, rows: np.ndarray) -> Path:
    np.savetxt(path, rows, delimiter=",", header="x,y,z,ax,ay,az", comments="", fmt="%.17g")
    return path


def _s_curve_rows(count: int = 40) -> np.ndarray:
    points, axes = REFERENCE_PATHS["s_curve"].waypoints(count)
    return np.hstack([points, axes])


def _eval(model: Path, out: Path) -> int:
    return cli.main(["path", "eval", "--model", str(model), "--n", "200", "--csv", str(out)])


# ------------------------------------------------------------------ issue 20 item 14: waypoints
def test_fit_refuses_a_waypoint_outside_the_workspace_before_fitting(tmp_path, capsys):
    """A waypoint at z = 1e9 used to reach the resampling and die with a MemoryError (14.6 TiB)."""
    rows = _s_curve_rows()
    rows[1, 2] = 1e9
    waypoints = _waypoint_csv(tmp_path / "w.csv", rows)
    out = tmp_path / "m.json"
    assert cli.main(["path", "fit", "--in", str(waypoints), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{waypoints}: line 3: waypoint at (0.5024, -0.1423, 1e+09) m is outside the workspace box" in err
    assert not out.exists()


def test_fit_path_refuses_far_waypoints_by_name():
    points, axes = REFERENCE_PATHS["straight"].waypoints(20)
    points[7, 0] = 1e9
    with pytest.raises(ValueError, match="points: waypoint 7 at .* is outside the workspace box"):
        fit_path(points, axes, workspace=_core.WorkspaceBox())
    with pytest.raises(ValueError, match=r"points: waypoint 7 is 1e\+09 m from the first, farther "
                                         r"than the longest path \(2 m\)"):
        fit_path(points, axes)


@pytest.mark.parametrize("cell", ["nan", "inf", "-Infinity", "1_000", "0x10", "1e", "", "3,0"])
def test_waypoint_numbers_are_plain_decimals(tmp_path, capsys, cell):
    text = "x,y,z,ax,ay,az\n0.5,0,0.1,0,0,-1\n0.5,0.1,0.1,0,0,-1\n0.5,0.2,0.1,0,0,-1\n"
    waypoints = tmp_path / "w.csv"
    waypoints.write_text(text.replace("0.5,0.1,", f"{cell},0.1,"))
    assert cli.main(["path", "fit", "--in", str(waypoints), "--out", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err
    assert f"{waypoints}: line 3" in err, err


# ------------------------------------------------------------------- issue 20 item 15: path JSON
def _golden_text() -> str:
    return GOLDEN_MODEL.read_text()


def test_eval_refuses_an_absurd_weight_and_writes_nothing(tmp_path, capsys):
    """One orientation weight of 1e308 used to pass, and `path eval` wrote NaN quaternions."""
    model = json.loads(_golden_text())
    model["weights_orientation"][1][4] = 1e308
    path = tmp_path / "m.json"
    path.write_text(json.dumps(model))
    out = tmp_path / "out.csv"
    assert _eval(path, out) == 2
    assert (
        f"{path}: field 'weights_orientation': element [1][4] is 1e+308, beyond ±100"
        in capsys.readouterr().err
    )
    assert not out.exists()


PATH_LENGTH = '"path_length": 0.30748625147625813'


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("}\n", "} trailing", "not valid JSON: line 25, column 3: unexpected text after the JSON object"),
        ("}\n", "}\n{}", "not valid JSON: line 26, column 1: unexpected text after the JSON object"),
        (PATH_LENGTH, '"path_length": .inf', "not valid JSON: line 6"),
        (PATH_LENGTH, '"path_length": ~', "not valid JSON: line 6"),
        (PATH_LENGTH, '"path_length": null', "field 'path_length': expected a number, got null"),
        (PATH_LENGTH, "\"path_length\": '3.0'", "not valid JSON: line 6"),
        (PATH_LENGTH, '"path_length": "3.0"', "field 'path_length': expected a number, got the string"),
        (PATH_LENGTH, '"path_length": 0x10', "not valid JSON: line 6, column 19: not a JSON number"),
        ('"id": 7', '"id": 7, "speed": 1', "field 'speed': unknown field (known: format, version"),
        ('"count": 41', '"count": 41.0', "field 'position_kernels.count': expected an integer, got 41.0"),
    ],
)
def test_path_json_is_strict_naming_the_field(tmp_path, capsys, old, new, message):
    text = _golden_text()
    assert old in text
    path = tmp_path / "m.json"
    path.write_text(text.replace(old, new, 1))
    out = tmp_path / "out.csv"
    assert _eval(path, out) == 2
    assert f"{path}: {message}" in capsys.readouterr().err
    assert not out.exists()


# ---------------------------------------------------------------------------------- fuzzers
@pytest.fixture
def one_parser(monkeypatch):
    """cli.main as it is, with its argument parser built once (building it is 80 % of a call)."""
    monkeypatch.setattr(cli, "build_parser", functools.lru_cache(cli.build_parser))


def _mutant(rng: random.Random, text: str) -> str:
    """One random edit of text (or, rarely, random bytes): a character changed, a span deleted or
    repeated, a token inserted or put in place of a number, or a truncation."""
    kind = rng.randrange(7)
    at = rng.randrange(len(text))
    span = rng.randint(1, 12)
    if kind == 0:
        return text[:at] + chr(rng.randrange(32, 127)) + text[at + 1:]
    if kind == 1:
        return text[:at] + text[at + span:]
    if kind == 2:
        return text[:at] + text[at:at + span] + text[at:]
    if kind == 3:
        return text[:at] + rng.choice(TOKENS) + text[at:]
    if kind == 4:
        numbers = [i for i, c in enumerate(text) if c.isdigit() and not text[i - 1].isdigit()]
        start = rng.choice(numbers)
        end = start
        while end < len(text) and text[end] in "0123456789.eE+-":
            end += 1
        return text[:start] + rng.choice(TOKENS) + text[end:]
    if kind == 5:
        return text[:at]
    return "".join(chr(rng.randrange(1, 256)) for _ in range(rng.randint(0, 200)))


def test_fuzzed_model_files_through_path_eval_end_cleanly(tmp_path, capsys, one_parser):
    """Random and mutated model files through `robdvt path eval`: exit 0 with a finite CSV of
    unit quaternions, or exit 2 naming the file; any exception fails the test."""
    rng = random.Random(2015)
    base = _golden_text()
    outcomes = {0: 0, 2: 0}
    path, out = tmp_path / "m.json", tmp_path / "out.csv"
    for _ in range(600):
        text = _mutant(rng, _mutant(rng, base) if rng.random() < 0.3 else base)
        path.write_text(text, encoding="utf-8", errors="surrogateescape")
        out.unlink(missing_ok=True)
        code = _eval(path, out)
        assert code in outcomes, text
        outcomes[code] += 1
        err = capsys.readouterr().err
        if code == 0:
            table = np.loadtxt(out, delimiter=",", skiprows=1)
            assert np.isfinite(table).all()
            np.testing.assert_allclose(np.linalg.norm(table[:, 4:], axis=1), 1.0, atol=1e-9)
        else:
            assert str(path) in err and "Traceback" not in err
            assert not out.exists()
    print(f"path eval fuzz: {outcomes[0]} accepted, {outcomes[2]} refused of 600")
    assert outcomes[0] >= 30 and outcomes[2] >= 300


def test_fuzzed_waypoint_files_through_path_fit_end_cleanly(tmp_path, capsys, one_parser):
    """Random and mutated waypoint CSVs through `robdvt path fit`: exit 0 with a model that
    validates and evaluates finite, or exit 2 naming the file; any exception fails the test."""
    rng = random.Random(2014)
    buffer = tmp_path / "base.csv"
    base = _waypoint_csv(buffer, _s_curve_rows(30)).read_text()
    outcomes = {0: 0, 2: 0}
    waypoints, model = tmp_path / "w.csv", tmp_path / "m.json"
    for _ in range(150):
        waypoints.write_text(_mutant(rng, base), encoding="utf-8", errors="surrogateescape")
        model.unlink(missing_ok=True)
        code = cli.main(["path", "fit", "--in", str(waypoints), "--out", str(model)])
        assert code in outcomes
        outcomes[code] += 1
        err = capsys.readouterr().err
        if code == 0:
            data = _core.path_model_data_from_json(model.read_text())
            assert _core.validate_path_model(data) is None
            fitted = _core.PathModel(data)
            s = np.linspace(0.0, 1.0, 101)
            assert np.isfinite(fitted.position(s)).all() and np.isfinite(fitted.orientation(s)).all()
        else:
            assert str(waypoints) in err and "Traceback" not in err
            assert not model.exists()
    print(f"path fit fuzz: {outcomes[0]} accepted, {outcomes[2]} refused of 150")
    assert outcomes[0] >= 20 and outcomes[2] >= 40
