"""Bad command-line input is refused before any work starts, naming the option and what was
expected (exit 2): nothing is overwritten, no controller is started."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from robdvt import cli
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT, controller_binary

GOLDEN_MODEL = Path(__file__).resolve().parents[1] / "data" / "golden_path_model.json"


def usage_error(capsys, argv: list[str]) -> str:
    with pytest.raises(SystemExit) as stop:
        cli.main(argv)
    assert stop.value.code == 2
    return capsys.readouterr().err


def test_sample_count_out_of_range_is_named(tmp_path, capsys):
    err = usage_error(capsys, ["path", "eval", "--model", str(GOLDEN_MODEL), "--n", "0",
                               "--csv", str(tmp_path / "o.csv")])
    assert "argument --n: expected an integer in [2, 1000000], got 0" in err
    assert not (tmp_path / "o.csv").exists()


def test_model_that_is_a_directory_or_empty_is_named(tmp_path, capsys):
    err = usage_error(capsys, ["path", "eval", "--model", str(tmp_path), "--csv", "o.csv"])
    assert f"argument --model: {tmp_path}: is a directory, expected a file" in err
    empty = tmp_path / "empty.json"
    empty.touch()
    err = usage_error(capsys, ["path", "eval", "--model", str(empty), "--csv", "o.csv"])
    assert f"argument --model: {empty}: is empty" in err


def test_output_that_is_a_directory_is_named(tmp_path, capsys):
    err = usage_error(capsys, ["path", "eval", "--model", str(GOLDEN_MODEL), "--csv",
                               str(tmp_path)])
    assert f"argument --csv: {tmp_path}: is a directory, expected a file name" in err


def test_fit_does_not_replace_an_existing_model_without_overwrite(tmp_path, capsys):
    waypoints = tmp_path / "waypoints.csv"
    waypoints.write_text("x,y,z,ax,ay,az\n" + "".join(
        f"0.5,{0.1 * k / 49 - 0.05:.6f},0.1,0,0,-1\n" for k in range(50)))
    model = tmp_path / "model.json"
    shutil.copy(GOLDEN_MODEL, model)
    before = model.read_text()
    assert cli.main(["path", "fit", "--in", str(waypoints), "--out", str(model)]) == 2
    assert f"--out {model}: exists (pass --overwrite to replace it)" in capsys.readouterr().err
    assert model.read_text() == before
    assert cli.main(["path", "fit", "--in", str(waypoints), "--out", str(model),
                     "--overwrite"]) == 0
    assert model.read_text() != before


def test_sweep_force_above_the_safety_limit_is_refused_before_the_controller_starts(
        tmp_path, capsys):
    assert cli.main(["sweep", "--force", "20", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    # The controller's own rule (robdvt._core.check_exam_command) names the field and its limits.
    assert ("--force 20, --speed 0.015: the controller would refuse this SWEEP: field 'f_d': "
            "expected a contact force in [2 (contact_filter.f_high), 15 "
            "(safety.max_contact_force)) N, got 20") in err
    assert not (tmp_path / "run").exists()


def test_sweep_force_below_contact_establishment_is_refused(tmp_path, capsys):
    # Below contact_filter.f_high the landing law of Eq. 4–5 never hands over and the force
    # limit-cycles (±1.6 N at 2 Hz measured at 1.5 N), so the controller refuses it too.
    assert cli.main(["sweep", "--force", "1.5", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "--force 1.5, --speed 0.015: the controller would refuse this SWEEP" in err
    assert "[2 (contact_filter.f_high), 15 (safety.max_contact_force)) N, got 1.5" in err
    assert not (tmp_path / "run").exists()


def test_sweep_speed_must_be_positive_and_within_the_limit(tmp_path, capsys):
    err = usage_error(capsys, ["sweep", "--speed", "0", "--out", str(tmp_path)])
    assert "argument --speed: expected a number in (0, 1] m/s, got 0" in err
    assert cli.main(["sweep", "--speed", "0.05", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "--force 6, --speed 0.05: the controller would refuse this SWEEP" in err
    assert "field 'v_s': expected a scan speed in (0, 0.03 (safety.max_scan_speed)] m/s, got 0.05" in err


def test_sweep_phantom_that_does_not_exist_is_named(tmp_path, capsys):
    missing = tmp_path / "no_such.yaml"
    err = usage_error(capsys, ["sweep", "--phantom", str(missing), "--out", str(tmp_path)])
    assert f"argument --phantom: {missing}: no such file" in err


def test_nan_force_is_not_a_number_in_range(tmp_path, capsys):
    err = usage_error(capsys, ["sweep", "--force", "nan", "--out", str(tmp_path)])
    assert "argument --force: expected a number in [0.5, 100] N, got nan" in err


@pytest.mark.parametrize("problem", ["phantom", "config", "trace", "summary"])
def test_controller_exits_2_naming_a_bad_input_file(tmp_path, problem):
    """Issue 20 finding 18: a bad phantom or config file made the controller exit 1."""
    bad_config = tmp_path / "controller.yaml"
    bad_config.write_text("hold:\n  stiffness: [1, 2]\n")
    argv = [str(controller_binary()), "--no-lcm", "--duration", "0.01", "--phantom",
            str(REPO_ROOT / "tests/data/phantoms/misspelled_field.yaml") if problem == "phantom"
            else str(DEFAULT_PHANTOM)]
    expected = {"phantom": "misspelled_field.yaml: field 'arm.lenght'",
                "config": "controller.yaml: field 'hold.stiffness'",
                "trace": "--trace /dev/null/t.csv: cannot open it for writing",
                "summary": f"--summary {tmp_path}: cannot open it for writing"}[problem]
    if problem == "config":
        argv += ["--config", str(bad_config)]
    elif problem == "trace":
        argv += ["--trace", "/dev/null/t.csv"]
    elif problem == "summary":
        argv += ["--summary", str(tmp_path)]
    result = subprocess.run(argv, capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 2, result.stderr
    assert expected in result.stderr


# Every command that writes, with the option naming where (issue 20 finding 17: `--out ""` wrote
# into the current directory and `--out /dev/null/x` ended in a NotADirectoryError traceback).
OUTPUT_OPTIONS = {
    "sim probe": (["sim", "probe", "--s", "0.5", "--force", "5"], "--out"),
    "sim snapshot": (["sim", "snapshot"], "--out"),
    "phantom path": (["phantom", "path"], "--out"),
    "report": (["report", str(GOLDEN_MODEL)], "--out"),
    "sweep": (["sweep"], "--out"),
    "exam": (["exam"], "--out"),
    "plan": (["plan"], "--out"),
    "seg train": (["seg", "train"], "--out"),
    "bench loop": (["bench", "loop"], "--json"),
    "study run": (["study", "run", str(REPO_ROOT / "studies" / "controllers-fast-12.yaml")],
                  "--out"),
}


@pytest.mark.parametrize("command", OUTPUT_OPTIONS)
@pytest.mark.parametrize("target", ["", "/dev/null/x"])
def test_an_empty_or_impossible_output_is_refused_naming_the_option(tmp_path, monkeypatch,
                                                                     capsys, command, target):
    monkeypatch.chdir(tmp_path)
    argv, option = OUTPUT_OPTIONS[command]
    err = usage_error(capsys, [*argv, option, target])
    expected = ("got an empty path" if target == "" else
                "/dev/null/x: /dev/null is a file, not a directory")
    assert f"argument {option}: " in err and expected in err, err
    assert list(tmp_path.iterdir()) == []


def test_an_output_on_a_read_only_file_system_is_refused_naming_the_option(tmp_path):
    # A read-only tmpfs in a private mount namespace (root, or a user namespace otherwise).
    read_only = tmp_path / "read_only"
    read_only.mkdir()
    unshare = ["unshare", "-m"] if os.geteuid() == 0 else ["unshare", "-r", "-m"]
    script = 'mount -t tmpfs -o ro,size=1m tmpfs "$1" && shift && exec "$@"'
    result = subprocess.run(
        [*unshare, "--", "sh", "-c", script, "sh", str(read_only), sys.executable, "-m",
         "robdvt.cli", "exam", "--out", str(read_only / "exam")],
        capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 2, result.stderr
    assert (f"argument --out: {read_only / 'exam'}: {read_only} is not writable"
            in result.stderr), result.stderr
