"""`robdvt demo`: the exam so far, end to end through the real processes.

Starts the controller on the phantom, commands it over LCM to MOVE the probe to a pose above
the arm (over the middle of the vein's oracle path, probe axis into the skin) and HOLDs there;
then lands the probe on the oracle path there with PRESS_FORCE, runs the vein segmentation
service (the shipped UNet) on the controller's live US_FRAME stream and retracts the probe. Writes plots of the
trajectory and joint torques (MOVE and HOLD), pictures of the scene, the segmented B-mode frame
and metrics.json.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from robdvt_lcm import us_frame_t, vessel_obs_t

from robdvt import _core
from robdvt.geometry import matrix_to_quaternion
from robdvt.runtime import phases
from robdvt.runtime.controller_process import ControllerProcess
from robdvt.runtime.lcm_client import ControllerClient
from robdvt.runtime.netns import enter_network
from robdvt.runtime.trace import load_trace, stack
from robdvt.sim.oracle import oracle_path_model

HOVER_HEIGHT = 0.03  # m above the skin
HOLD_SECONDS = 3.0
PRESS_FORCE = 3.0    # N for the ultrasound frames (≈ 2 mm into the default arm)
ULTRASOUND_SECONDS = 1.5


def hover_pose(phantom_path: Path, current: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Probe pose HOVER_HEIGHT above the middle of the oracle path: z_P into the skin, x_P along
    the path (the scan direction, either way: the one nearer the `current` orientation, w x y z).
    Returns (position, quaternion w, x, y, z)."""
    phantom = _core.Phantom.from_file(str(phantom_path))
    points, axes, _ = phantom.oracle_path(101)
    middle = len(points) // 2
    z_axis = axes[middle] / np.linalg.norm(axes[middle])
    tangent = points[middle + 1] - points[middle - 1]
    x_axis = tangent - tangent.dot(z_axis) * z_axis
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(z_axis, x_axis)
    candidates = [matrix_to_quaternion(np.column_stack([sign * x_axis, sign * y_axis, z_axis])[None])[0]
                  for sign in (1.0, -1.0)]
    nearest = max(candidates, key=lambda q: abs(float(q @ current)))
    return points[middle] - HOVER_HEIGHT * z_axis, nearest


def run_demo(phantom: Path, out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    trace_path = out / "trace.csv"
    with ControllerProcess(phantom, trace=trace_path) as controller:
        client = ControllerClient(keep_alive=True)
        client.watch(controller)
        client.wait_for_controller()
        position, orientation = hover_pose(phantom, np.asarray(client.state.orientation))
        print(f"demo: controller up; MOVE the probe to {np.round(position, 4)} m, "
              f"q = {np.round(orientation, 4)}")
        client.command_and_wait("MOVE", 30.0, position=position, orientation=orientation)
        print(f"demo: arrived; HOLD for {HOLD_SECONDS:g} s")
        client.command_and_wait("HOLD", 5.0)
        client.handle(HOLD_SECONDS)
        hold_end_s = client.state.utime * 1e-6
        ultrasound = press_and_segment(client, phantom, out)
        summary = controller.stop()
        client.close()
    full_trace = load_trace(trace_path)
    trace = {key: column[full_trace["t"] <= hold_end_s] for key, column in full_trace.items()}
    metrics = trajectory_metrics(trace, position, orientation, summary)
    metrics["ultrasound"] = ultrasound
    plot_trajectory(trace, position, out / "trajectory.png")
    plot_torques(trace, out / "torques.png")
    render_pictures(phantom, stack(trace, *[f"q{j}" for j in range(1, 8)])[-1], out)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    print(json.dumps(metrics, indent=2))
    print(f"demo: wrote {out}/trajectory.png, torques.png, scene.png, wrist_camera.png, "
          "ultrasound.png, metrics.json")
    return metrics


def press_and_segment(client: ControllerClient, phantom: Path, out: Path) -> dict:
    """Lands the probe with PRESS_FORCE on the middle of the oracle path, serves VESSEL_OBS from
    the live US_FRAME stream for ULTRASOUND_SECONDS, writes ultrasound.png of the last observed
    frame, retracts; returns the ultrasound metrics (the centroid error against the simulator's
    ground truth for each frame's own pose)."""
    from robdvt.segmentation.commands import SHIPPED_MODEL
    from robdvt.segmentation.segmenter import Segmenter
    from robdvt.segmentation.serve import US_FRAME, VesselService

    segmenter = Segmenter(SHIPPED_MODEL)
    frames: dict[int, us_frame_t] = {}

    def keep(channel: str, data: bytes) -> None:
        frame = us_frame_t.decode(data)
        frames[frame.index] = frame

    subscription = client.lcm.subscribe(US_FRAME, keep)
    print(f"demo: land the probe with {PRESS_FORCE:g} N on the middle of the oracle path; "
          f"segment US_FRAME for {ULTRASOUND_SECONDS:g} s")
    phases.path(client, oracle_path_model(phantom))
    phases.press(client, 0.5, PRESS_FORCE)
    service = VesselService(segmenter, client.lcm)
    observations = []
    deadline = time.monotonic() + ULTRASOUND_SECONDS
    while time.monotonic() < deadline:
        client.handle(0.02)
        observation = service.process_pending()
        if observation is not None:
            observations.append(observation)
    service.close()
    client.lcm.unsubscribe(subscription)
    if (failure := phases.retract(client)) is not None:
        raise failure
    if not observations:
        raise RuntimeError(f"demo: no {US_FRAME} frame segmented in {ULTRASOUND_SECONDS:g} s "
                           "(controller started without its sensor thread?)")
    simulator = _core.UltrasoundSimulator(_core.Phantom.from_file(str(phantom)))
    errors = []
    for observation in observations:
        frame = frames[observation.frame_index]
        truth = simulator.simulate(np.array(frame.position), np.array(frame.orientation))
        if observation.found and truth["mask_pixels"]:
            errors.append(np.linalg.norm(np.array(observation.centroid_b) - truth["mask_centroid_b"]))
    last = observations[-1]  # `frame` and `truth` are its own
    image = np.frombuffer(bytes(frame.image), dtype=np.uint8).reshape(frame.height, frame.width)
    plot_ultrasound(image, segmenter.segment(image).mask, truth["mask"] > 0, last,
                    out / "ultrasound.png")
    return {
        "frames_segmented": len(observations),
        "frames_skipped": service.stats.dropped,
        "found_fraction": sum(o.found for o in observations) / len(observations),
        "contact_force_n": last.force,
        "lumen_area_mm2": last.lumen_area_mm2,
        "centroid_b": list(last.centroid_b),
        "centroid_error_max_mm": float(max(errors) * 1e3) if errors else None,
        "infer_ms_p50": service.stats.summary()["infer_ms_p50"],
    }


def plot_ultrasound(image: np.ndarray, unet: np.ndarray, truth: np.ndarray,
                    observation: vessel_obs_t, path: Path) -> None:
    """The B-mode frame with the UNet's vein outline (red) beside the ground-truth mask."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (bmode, reference) = plt.subplots(1, 2, figsize=(9, 4.6))
    bmode.imshow(image, cmap="gray", vmin=0, vmax=255)
    if unet.any():
        bmode.contour(unet, levels=[0.5], colors="red", linewidths=1.2)
        bmode.plot(observation.centroid_px[1], observation.centroid_px[0], "y+", ms=10)
    bmode.set_title("B-mode, UNet vein outline", fontsize=9)
    reference.imshow(truth, cmap="gray", vmin=0, vmax=1)
    reference.set_title("ground-truth vein mask", fontsize=9)
    for axis in (bmode, reference):
        axis.set_xticks([])
        axis.set_yticks([])
    figure.suptitle(f"US_FRAME {observation.frame_index}: {observation.force:.1f} N, "
                    f"lumen {observation.lumen_area_mm2:.1f} mm², centroid in B "
                    f"{np.round(np.asarray(observation.centroid_b) * 1e3, 1)} mm", fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def trajectory_metrics(trace: dict, position: np.ndarray, orientation: np.ndarray,
                       summary: dict) -> dict:
    positions = stack(trace, "x", "y", "z")
    quaternions = stack(trace, "qw", "qx", "qy", "qz")
    speed = np.linalg.norm(stack(trace, "vx", "vy", "vz"), axis=1)
    holding = trace["mode"] == "HOLD"
    last_hold = np.flatnonzero(holding & (trace["t"] > trace["t"][~holding].max()))
    final_angle = 2 * np.arccos(min(1.0, abs(float(quaternions[-1] @ orientation))))
    hold_positions = positions[last_hold]
    return {
        "move_duration_s": float(np.ptp(trace["t"][trace["mode"] == "MOVE"])),
        "final_position_error_mm": float(np.linalg.norm(positions[-1] - position) * 1e3),
        "final_orientation_error_deg": float(np.degrees(final_angle)),
        "peak_speed_m_s": float(speed.max()),
        "hold_drift_mm": float(np.linalg.norm(hold_positions - hold_positions[0], axis=1).max() * 1e3),
        "tick_compute_us": summary["tick_compute_us"],
        "late_ticks": summary["late_ticks"],
        "ticks": summary["ticks"],
    }


def plot_trajectory(trace: dict, target: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = trace["t"]
    figure, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for k, name in enumerate("xyz"):
        axes[0].plot(t, trace[name], label=f"{name}", color=f"C{k}")
        axes[0].plot(t, trace[f"ref_{name}"], "--", color=f"C{k}", alpha=0.6)
        axes[0].axhline(target[k], color=f"C{k}", lw=0.5, ls=":")
    axes[0].set_ylabel("probe position (m, B)")
    axes[0].legend(ncol=3, title="measured (solid) / reference (dashed)")
    speed = np.linalg.norm(stack(trace, "vx", "vy", "vz"), axis=1)
    axes[1].plot(t, speed * 1e3)
    axes[1].set_ylabel("probe speed (mm/s)")
    error = np.linalg.norm(stack(trace, "x", "y", "z") - stack(trace, "ref_x", "ref_y", "ref_z"), axis=1)
    axes[2].semilogy(t, np.maximum(error * 1e3, 1e-4))
    axes[2].set_ylabel("|p − p_ref| (mm)")
    axes[2].set_xlabel("time (s)")
    shade_modes(axes, trace)
    figure.suptitle("MOVE above the arm, then HOLD")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_torques(trace: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = trace["t"]
    figure, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for j in range(1, 8):
        axes[0].plot(t, trace[f"tau_cmd{j}"], label=f"joint {j}")
        axes[1].plot(t, trace[f"tau_J{j}"])
    axes[0].set_ylabel("command without gravity (N·m)")
    axes[1].set_ylabel("measured tau_J (N·m)")
    axes[1].set_xlabel("time (s)")
    axes[0].legend(ncol=4, fontsize=8)
    shade_modes(axes, trace)
    figure.suptitle("Joint torques")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def shade_modes(axes: np.ndarray, trace: dict) -> None:
    moving = trace["mode"] == "MOVE"
    if moving.any():
        start, end = trace["t"][moving].min(), trace["t"][moving].max()
        for axis in axes:
            axis.axvspan(start, end, color="0.9", zorder=0)


def render_pictures(phantom: Path, q: np.ndarray, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    world = _core.World(str(phantom))
    world.set_configuration(q)
    rgb, _ = world.render(lookat=np.array([0.42, 0.0, 0.12]), distance=1.5, azimuth=135.0,
                          elevation=-28.0)
    plt.imsave(out / "scene.png", rgb)
    rgb, _ = world.render(camera="wrist_camera")
    plt.imsave(out / "wrist_camera.png", rgb)


def run_command(args: argparse.Namespace) -> int:
    """The command line's entry (robdvt.*.commands registers the arguments)."""
    enter_network(owns_run=True)
    run_demo(args.phantom, args.out)
    return 0
