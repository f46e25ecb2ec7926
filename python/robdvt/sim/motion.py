"""The simulated patient's motion (C++ sim/patient_motion.h: scenarios/motion/*.yaml) for the
command line and the benchmarks: the `--motion FILE` argument (validated by the controller's own
parser before anything starts), the true pose T_B_A a trace or an exam log recorded, and where
the vein lies in the ultrasound image under that pose (the figure patient-motion tracking is
judged by, with or without the ultrasound servo of runtime/vein_servo.py).

    motion_file(text) -> Path                 argparse type: an existing, valid scenario
    add_motion_argument(parser)               the `--motion FILE` option of every command
    trace_phantom_poses(trace) -> (N×3, N×4)  the trace's phantom_* columns (None if absent)
    read_phantom_truth(log) -> dict           PHANTOM_TRUTH of an LCM log: t, position, quaternion
    vein_image_offsets(trace, phantom, ...)   the target vein's lateral offset from the image
                                              centre column at the probe poses of a trace
    recentring(offsets)                       when the vein left ±1 mm and how long until it
                                              was back to stay

Truth only: nothing here is read by a workflow that drives the robot (a test checks that no
workflow subscribes to PHANTOM_TRUTH).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import lcm
import numpy as np

from robdvt import _core
from robdvt.geometry import quaternion_angle, quaternion_to_matrix
from robdvt.runtime.arguments import input_file

PHANTOM_TRUTH = _core.channels.PHANTOM_TRUTH
POSE_COLUMNS = ("phantom_x", "phantom_y", "phantom_z")
QUATERNION_COLUMNS = ("phantom_qw", "phantom_qx", "phantom_qy", "phantom_qz")
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])  # w x y z
IMAGE_RATE = 30.0  # Hz of robot time at which vein_image_offsets samples a trace (the US rate)


def motion_file(text: str) -> Path:
    """The --motion argument: an existing scenario file the controller's parser accepts (its
    error names the file and the field)."""
    path = input_file(text)
    try:
        _core.load_motion_scenario(str(path))
    except _core.MotionScenarioError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return path


def add_motion_argument(parser: argparse.ArgumentParser) -> None:
    """The `--motion FILE` option (motion_file) of the commands that start a controller."""
    parser.add_argument("--motion", type=motion_file,
                        help="the patient moves by this motion scenario (scenarios/motion/*.yaml; "
                             "times in s of the controller's robot time); the controller publishes "
                             "its true pose on PHANTOM_TRUTH")


def controller_arguments(motion: Path | None) -> tuple[str, ...]:
    """robdvt_controller's arguments for a patient moving by `motion` (none: still)."""
    return () if motion is None else ("--motion", str(motion))


def trace_phantom_poses(trace: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """The phantom's true pose per trace row (positions m, quaternions w, x, y, z), None when the
    trace has none (a real robot's, or an attached controller's)."""
    if not all(name in trace for name in POSE_COLUMNS + QUATERNION_COLUMNS):
        return None
    positions = np.column_stack([trace[name] for name in POSE_COLUMNS])
    quaternions = np.column_stack([trace[name] for name in QUATERNION_COLUMNS])
    if not (np.isfinite(positions).all() and np.isfinite(quaternions).all()):
        return None
    return positions, quaternions


def read_phantom_truth(log: Path) -> dict:
    """Every PHANTOM_TRUTH message of an LCM log (exam.lcmlog): t (s of robot time), position
    (N×3 m), quaternion (N×4 w, x, y, z), twist (N×6), in publication order."""
    from robdvt_lcm import phantom_truth_t

    rows = []
    event_log = lcm.EventLog(str(log), "r")
    try:
        while (event := event_log.read_next_event()) is not None:
            if event.channel == PHANTOM_TRUTH:
                message = phantom_truth_t.decode(event.data)
                rows.append((message.utime * 1e-6, message.position, message.orientation,
                             message.twist))
    finally:
        event_log.close()
    return {"t": np.array([r[0] for r in rows]),
            "position": np.array([r[1] for r in rows]).reshape(-1, 3),
            "quaternion": np.array([r[2] for r in rows]).reshape(-1, 4),
            "twist": np.array([r[3] for r in rows]).reshape(-1, 6)}


def vein_image_offsets(trace: dict, phantom: Path, modes: tuple[str, ...] = ("SWEEP",),
                       rate: float = IMAGE_RATE) -> dict:
    """The target vein's lateral offset (m, along y_P: + towards the image's last column) from
    the image centre column at the trace's probe poses in `modes`, sampled at `rate` Hz of robot
    time, with the phantom at its traced true pose (still without phantom_* columns): t (s),
    offset (m, NaN where the vein's centre is not in the image), visible (bool)."""
    simulator = _core.UltrasoundSimulator(_core.Phantom.from_file(str(phantom)))
    geometry = simulator.geometry
    centre_col = 0.5 * (geometry.width - 1)
    poses = trace_phantom_poses(trace)
    t = trace["t"]
    chosen = np.flatnonzero(np.isin(trace["mode"], modes))
    if chosen.size:
        # One row per 1/rate s of robot time.
        bins = np.floor((t[chosen] - t[chosen[0]]) * rate + 1e-6).astype(np.int64)
        chosen = chosen[np.concatenate(([True], np.diff(bins) > 0))]
    offsets, visible = np.full(chosen.size, np.nan), np.zeros(chosen.size, dtype=bool)
    for k, i in enumerate(chosen):
        position = np.array([trace["x"][i], trace["y"][i], trace["z"][i]])
        quaternion = np.array([trace["qw"][i], trace["qx"][i], trace["qy"][i], trace["qz"][i]])
        twist = np.array([trace[name][i] for name in ("vx", "vy", "vz", "wx", "wy", "wz")])
        pose = None if poses is None else (poses[0][i], poses[1][i])
        vein = simulator.simulate(position, quaternion, twist, float(t[i]), phantom_pose=pose)["vein"]
        visible[k] = bool(vein["visible"])
        if vein["present"]:
            row, col = vein["center_px"]
            if 0.0 <= col <= geometry.width - 1 and 0.0 <= row <= geometry.height - 1:
                offsets[k] = (col - centre_col) * geometry.col_spacing
    return {"t": t[chosen], "offset": offsets, "visible": visible}


def offset_statistics(offsets: dict) -> dict:
    """|offset| p50, p95, max (mm) over the samples whose vein centre is in the image, and the
    share of samples where it is not (lost_fraction)."""
    values = np.abs(offsets["offset"])
    inside = values[np.isfinite(values)]
    lost = 1.0 - inside.size / values.size if values.size else None
    if inside.size == 0:
        return {"samples": int(values.size), "p50_mm": None, "p95_mm": None, "max_mm": None,
                "lost_fraction": lost}
    return {"samples": int(values.size), "p50_mm": float(np.percentile(inside, 50) * 1e3),
            "p95_mm": float(np.percentile(inside, 95) * 1e3), "max_mm": float(inside.max() * 1e3),
            "lost_fraction": lost}


RECENTRED_BAND = 0.001  # m: the vein counts as centred within this of the image centre ...
RECENTRED_HOLD = 1.0    # s ... once it stays there this long (or to the end of the samples)


def recentring(offsets: dict, band: float = RECENTRED_BAND, hold: float = RECENTRED_HOLD) -> dict:
    """When the vein first left the ±band about the image centre (left_band_at_s, robot time;
    None if it never did) and how long after that it was back within the band to stay for
    `hold` s or to the end of the samples (back_within_band_after_s; None if never). A sample
    whose vein centre is out of the image counts as outside the band."""
    t, values = offsets["t"], np.abs(offsets["offset"])
    inside = np.isfinite(values) & (values <= band)
    outside = np.flatnonzero(~inside)
    if outside.size == 0:
        return {"left_band_at_s": None, "back_within_band_after_s": None}
    left = outside[0]
    for k in range(left + 1, t.size):
        if not inside[k]:
            continue
        window = (t >= t[k]) & (t <= t[k] + hold)
        if inside[window].all():
            return {"left_band_at_s": float(t[left]),
                    "back_within_band_after_s": float(t[k] - t[left])}
    return {"left_band_at_s": float(t[left]), "back_within_band_after_s": None}


def arm_middle_displacement(poses: tuple[np.ndarray, np.ndarray], phantom: _core.Phantom) -> np.ndarray:
    """Where the middle of the arm (its ridge at half length) moved, per pose: N×3 m in B."""
    middle = np.asarray(phantom.arm_axis_point(0.5), dtype=float)
    rotations = quaternion_to_matrix(poses[1])
    return poses[0] + rotations @ middle - middle


def motion_metrics(trace: dict, phantom: Path, motion: Path, modes: tuple[str, ...] = ("SWEEP",),
                   plot: Path | None = None) -> dict:
    """What the patient's motion did to a traced run: the scenario, the largest displacement of
    the arm's middle (mm) and rotation (degrees), and the target vein's offset from the image
    centre in `modes` (offset_statistics; `plot`: a PNG of the offset and the arm's lateral
    displacement over time)."""
    offsets = vein_image_offsets(trace, phantom, modes)
    poses = trace_phantom_poses(trace)
    arm = _core.Phantom.from_file(str(phantom))
    moved = None if poses is None else arm_middle_displacement(poses, arm)
    moved_mm = turned_deg = 0.0
    if poses is not None:
        moved_mm = float(np.linalg.norm(moved, axis=1).max() * 1e3)
        turned_deg = float(np.degrees(quaternion_angle(poses[1], IDENTITY)).max())
    if plot is not None and offsets["t"].size:
        lateral = None if moved is None else moved @ np.asarray(arm.lateral_direction)
        _plot_offsets(trace, offsets, lateral, plot)
    return {"scenario": str(motion), "max_arm_displacement_mm": moved_mm,
            "max_rotation_deg": turned_deg, "modes": list(modes),
            "vein_offset": offset_statistics(offsets), "recentring": recentring(offsets)}


def _plot_offsets(trace: dict, offsets: dict, lateral: np.ndarray | None, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(9, 3.5))
    axis.plot(offsets["t"], offsets["offset"] * 1e3, lw=1.0, label="vein centre − image centre (y_P)")
    if lateral is not None:
        axis.plot(trace["t"], lateral * 1e3, lw=0.8, color="0.4", ls="--",
                  label="arm's middle, lateral displacement (n)")
    axis.axhspan(-1.0, 1.0, color="C2", alpha=0.12, label="±1 mm")
    axis.set_xlabel("robot time (s)")
    axis.set_ylabel("mm")
    axis.legend(loc="best")
    axis.set_title("the vein in the ultrasound image while the patient moves")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
