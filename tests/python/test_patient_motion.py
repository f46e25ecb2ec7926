"""The simulated patient's motion from Python (robdvt.sim.motion, scenarios/motion/*.yaml): the
--motion argument refuses a bad scenario before anything starts (exit 2, naming the file and the
field), the vein-offset metric has known answers, and no workflow subscribes to PHANTOM_TRUTH."""

from __future__ import annotations

import ast

import numpy as np
import pytest

from robdvt import _core, cli
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT
from robdvt.sim.motion import motion_file, offset_statistics, vein_image_offsets

SCENARIOS = REPO_ROOT / "scenarios" / "motion"
BAD_SCENARIO = "motion:\n  - {at: 1.0, step: {translate: [0.0, 0.01]}, duration: 0.3}\n"


def usage_error(capsys, argv: list[str]) -> str:
    with pytest.raises(SystemExit) as stop:
        cli.main(argv)
    assert stop.value.code == 2
    return capsys.readouterr().err


@pytest.mark.parametrize("command", [["sweep"], ["exam"], ["plan"]])
def test_a_bad_motion_file_is_exit_2_naming_the_field_before_anything_starts(tmp_path, capsys,
                                                                             command):
    bad = tmp_path / "bad.yaml"
    bad.write_text(BAD_SCENARIO)
    out = tmp_path / "out"
    err = usage_error(capsys, [*command, "--motion", str(bad), "--out", str(out)])
    assert f"argument --motion: {bad}: field 'motion[0].step.translate': expected a list of 3" in err
    assert not out.exists()  # nothing ran


def test_every_shipped_scenario_is_accepted_and_names_its_motions():
    files = sorted(SCENARIOS.glob("*.yaml"))
    assert {f.stem for f in files} >= {"still", "step_10mm_lateral_sweep", "step_10mm_compression",
                                      "step_20mm_10deg_between_sites", "drift_2mm_s_20s",
                                      "breathing_2mm_0p25hz", "flinch_5mm_above_9n"}
    for path in files:
        assert motion_file(str(path)) == path
        scenario = _core.load_motion_scenario(str(path))
        assert scenario.still == (path.stem == "still"), path


def test_patient_motion_from_python_steps_along_the_arms_lateral_direction():
    phantom = _core.Phantom.from_file(str(DEFAULT_PHANTOM))
    scenario = _core.parse_motion_scenario(
        "motion:\n  - {at: 10.0, step: {translate: [0.0, 0.010, 0.0]}, duration: 0.3}\n", "step")
    motion = _core.PatientMotion(scenario, phantom)
    position, quaternion = motion.pose(9.9)
    assert np.array_equal(position, np.zeros(3)) and np.array_equal(quaternion, [1, 0, 0, 0])
    position, quaternion = motion.pose(20.0)
    np.testing.assert_allclose(position, 0.010 * np.asarray(phantom.lateral_direction), atol=1e-15)
    translation, _ = motion.displacement(20.0)
    np.testing.assert_allclose(translation, [0.0, 0.010, 0.0], atol=1e-15)


def _oracle_trace(phantom_shift: np.ndarray | None) -> tuple[dict, np.ndarray]:
    """A trace of probe poses on the oracle path (2 N, above the vein centre), one row per 0.1 s
    in SWEEP, with the phantom at rest or shifted by `phantom_shift` (m); and each pose's y_P."""
    simulator = _core.UltrasoundSimulator(_core.Phantom.from_file(str(DEFAULT_PHANTOM)))
    rows, y_axes = [], []
    for s in (0.3, 0.5, 0.7):
        position, quaternion = simulator.place_on_oracle_path(s, 2.0)
        rows.append(np.concatenate([position, quaternion]))
        w, x, y, z = quaternion
        y_axes.append([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)])
    rows = np.array(rows)
    n = len(rows)
    trace = {"t": np.arange(n) * 0.1, "mode": np.array(["SWEEP"] * n)}
    for k, name in enumerate(("x", "y", "z", "qw", "qx", "qy", "qz")):
        trace[name] = rows[:, k]
    for name in ("vx", "vy", "vz", "wx", "wy", "wz"):
        trace[name] = np.zeros(n)
    if phantom_shift is not None:
        for k, name in enumerate(("phantom_x", "phantom_y", "phantom_z")):
            trace[name] = np.full(n, phantom_shift[k])
        trace["phantom_qw"] = np.ones(n)
        for name in ("phantom_qx", "phantom_qy", "phantom_qz"):
            trace[name] = np.zeros(n)
    return trace, np.array(y_axes)


def test_the_vein_offset_is_zero_over_the_oracle_path_and_the_step_when_the_arm_moved():
    # Over the oracle path the vein is at the image centre (within its residual, < 0.3 mm); a
    # 4 mm shift of the phantom across it moves the vein by the shift's component along y_P
    # (0.3 mm: the skin under the face changes with the shift, and with it the indentation).
    still, _ = _oracle_trace(None)
    offsets = vein_image_offsets(still, DEFAULT_PHANTOM, rate=10.0)
    assert offsets["visible"].all()
    assert np.abs(offsets["offset"]).max() < 3e-4
    phantom = _core.Phantom.from_file(str(DEFAULT_PHANTOM))
    shift = 0.004 * np.asarray(phantom.lateral_direction)
    moved, y_axes = _oracle_trace(shift)
    offsets = vein_image_offsets(moved, DEFAULT_PHANTOM, rate=10.0)
    expected = y_axes @ shift
    assert np.all(np.abs(expected) > 0.0035)  # the oracle path scans across the vein
    np.testing.assert_allclose(offsets["offset"], expected, atol=3e-4)
    stats = offset_statistics(offsets)
    assert stats["samples"] == 3 and stats["lost_fraction"] == 0.0
    assert 3.5 < stats["p50_mm"] < 4.5


def _subscribed_channels(tree: ast.AST) -> list[str]:
    """The channel expressions (source text) of every .subscribe(channel, ...) call."""
    channels = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and node.func.attr == "subscribe" and node.args):
            channels.append(ast.unparse(node.args[0]))
    return channels


def _names_phantom_truth(tree: ast.AST) -> bool:
    """The code uses the channel: `channels.PHANTOM_TRUTH`, a name PHANTOM_TRUTH or the string."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr == "PHANTOM_TRUTH":
            return True
        if isinstance(node, ast.Name) and node.id == "PHANTOM_TRUTH":
            return True
        if isinstance(node, ast.Constant) and node.value == "PHANTOM_TRUTH":
            return True
    return False


def test_no_workflow_subscribes_to_phantom_truth():
    """The patient's true pose is for scoring only: no Python process of the system subscribes
    to it (no subscription's channel is PHANTOM_TRUTH or a pattern), only the truth readers of
    robdvt.sim.motion use the channel's name, and the controller does not subscribe to it."""
    package = REPO_ROOT / "python" / "robdvt"
    subscriptions = {}
    for path in package.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for channel in _subscribed_channels(tree):
            subscriptions.setdefault(channel, []).append(path.relative_to(package).as_posix())
        if _names_phantom_truth(tree):
            assert path == package / "sim" / "motion.py", f"{path} uses PHANTOM_TRUTH"
    assert subscriptions, "no subscription found: the scan is broken"
    for channel, files in subscriptions.items():
        assert "TRUTH" not in channel.upper(), (channel, files)
        assert "*" not in channel, (channel, files)  # no pattern subscription
    for path in (REPO_ROOT / "cpp").rglob("*.cpp"):
        for line in path.read_text().splitlines():
            if "subscribe(" in line:
                assert "PhantomTruth" not in line and "PHANTOM_TRUTH" not in line, (path, line)
