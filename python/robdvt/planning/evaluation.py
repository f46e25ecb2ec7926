"""How good a planned path is, against the phantom's ground truth (never used by the planner):

    deviation_stats       the paper's figure of merit (Fig. 8b) over a sweep: the horizontal
                          deviation |y_P| of the vein centroid from the image's vertical centre
                          line (column W/2, y_P = 0), per frame, in mm: mean, std, max, p95,
                          frames, found_fraction
    frame_deviations      that deviation per US frame from the ground-truth mask the simulator
                          gives for the frame's own T_B_P (UltrasoundSimulator.simulate), and from
                          the UNet's VESSEL_OBS centroid
    path_to_vein          horizontal (B xy-plane) distance of a path, between the stickers, to
                          the skin line right above the vein centre line — the oracle path of
                          docs/design.md, whose skin points lie on the vein's normal line, where the
                          probe sees the vein on its centre line; and ("vertical") to the vein
                          centre line itself, which differs from it by depth · sin(slope) where
                          the skin slopes; ("axis") the distance of the vein centre line
                          from the probe axis through each path point, which is what puts the
                          vein on the image's centre line whatever the probe's tilt; and
                          ("orientation") the rotation angle from the oracle path's probe frame
                          at the closest oracle point to the path's own, the half turn about the
                          probe axis (the controller's probe_flipped) not counted

A path sample counts towards path_to_vein when its closest oracle point is not one of the
oracle's ends, so that a path running a little past a sticker is not scored along its length.
"""

from __future__ import annotations

import numpy as np

from robdvt import _core
from robdvt.geometry import HALF_TURN_ABOUT_Z, probe_axis, quaternion_angle, quaternion_multiply
from robdvt.path.reference import distance_to_polyline
from robdvt.planning.coarse import CoarsePlan
from robdvt.planning.fine import Centreline, Observations
from robdvt.runtime.sensors import RgbdFrame
from robdvt.sim.oracle import oracle_path_model

PATH_SAMPLES = 1001
ORACLE_SAMPLES = 2001
AXIS_REACH = 0.08  # m along the probe axis from the skin in which the vein is looked for


def deviation_stats(deviation_mm: np.ndarray, frames: int) -> dict:
    """Statistics of |deviation| (mm) over the frames where the vein was found, of `frames`."""
    found = np.abs(np.asarray(deviation_mm, dtype=float))
    found = found[np.isfinite(found)]
    stats = {"frames": int(frames), "found_fraction": float(len(found) / frames) if frames else 0.0}
    if len(found):
        stats.update(mean_mm=float(found.mean()), std_mm=float(found.std()),
                     max_mm=float(found.max()), p95_mm=float(np.percentile(found, 95)))
    else:
        stats.update(mean_mm=None, std_mm=None, max_mm=None, p95_mm=None)
    return stats


def lateral_mm(geometry: _core.UltrasoundGeometry, centroid_px: np.ndarray) -> np.ndarray:
    """Signed y_P (mm) of pixel centroids (row, col): the deviation from the centre line."""
    centroid_px = np.asarray(centroid_px, dtype=float).reshape(-1, 2)
    return geometry.pixel_to_probe(centroid_px[:, 0], centroid_px[:, 1])[:, 1] * 1e3


def frame_deviations(record, simulator: _core.UltrasoundSimulator) -> dict[str, np.ndarray]:
    """Per frame in contact of a SweepRecord: frame index, the ground-truth deviation (mm, NaN
    where the true mask is empty) and the UNet's (mm, NaN where it found nothing or the frame
    got no VESSEL_OBS)."""
    contact = np.flatnonzero(record.in_contact)
    truth = np.full(len(contact), np.nan)
    for k, frame in enumerate(contact):
        result = simulator.simulate(record.position[frame], record.orientation[frame])
        if result["mask_pixels"]:
            truth[k] = lateral_mm(simulator.geometry, result["mask_centroid_px"])[0]
    observed = np.full(len(contact), np.nan)
    answered = np.zeros(len(contact), dtype=bool)
    position = {int(index): k for k, index in enumerate(record.frame_index[contact])}
    for observation in record.observations:
        k = position.get(int(observation.frame_index))
        if k is None:
            continue
        answered[k] = True
        if observation.found:
            observed[k] = lateral_mm(simulator.geometry, observation.centroid_px)[0]
    return {"frame_index": record.frame_index[contact], "truth_mm": truth, "unet_mm": observed,
            "answered": answered}


def deviation_metrics(records: dict, phantom: _core.Phantom) -> tuple[dict, dict]:
    """(metrics: deviation.* and deviation_obs.* of the "coarse" and "fine" evaluation sweeps,
    per-frame deviations for the picture)."""
    simulator = _core.UltrasoundSimulator(phantom)
    metrics: dict = {"deviation": {}, "deviation_obs": {}}
    per_frame = {}
    for name in ("coarse", "fine"):
        frames = frame_deviations(records[name], simulator)
        per_frame[name] = frames
        metrics["deviation"][name] = deviation_stats(frames["truth_mm"], len(frames["truth_mm"]))
        metrics["deviation_obs"][name] = deviation_stats(frames["unet_mm"][frames["answered"]],
                                                         int(frames["answered"].sum()))
    return metrics, per_frame


def _horizontal_distance(polyline: np.ndarray, points: np.ndarray) -> np.ndarray:
    """xy distance of the points to the xy polyline, NaN where the nearest vertex is an end."""
    flat_line = np.column_stack([polyline[:, :2], np.zeros(len(polyline))])
    flat_points = np.column_stack([points[:, :2], np.zeros(len(points))])
    distance, nearest = distance_to_polyline(flat_line, flat_points)
    return np.where((nearest > 0) & (nearest < len(polyline) - 1), distance, np.nan)


def axis_to_vein(positions: np.ndarray, axes: np.ndarray, vein: np.ndarray,
                 reach: float = AXIS_REACH) -> np.ndarray:
    """Per path point (N×3, unit probe axes N×3 into the skin): the distance (m) of the vein
    polyline (M×3 points, densely sampled) from the probe axis, over the vein points at most
    `reach` ahead along it; NaN where the closest of them is an end of the vein line."""
    result = np.full(len(positions), np.nan)
    for k, (position, axis) in enumerate(zip(positions, axes, strict=True)):
        offset = vein - position
        along = offset @ axis
        across = np.linalg.norm(offset - np.outer(along, axis), axis=1)
        across[(along < 0.0) | (along > reach)] = np.inf
        nearest = int(np.argmin(across))
        if 0 < nearest < len(vein) - 1:
            result[k] = across[nearest]
    return result


def path_to_vein(model: _core.PathModel, phantom: _core.Phantom) -> dict:
    """{"mean_mm", "max_mm"} to the oracle skin line, the same "vertical"ly to the vein centre
    line and from the probe "axis" (module docstring)."""
    s = np.linspace(0.0, 1.0, PATH_SAMPLES)
    samples = np.asarray(model.position(s))
    oracle, _, _ = phantom.oracle_path(ORACLE_SAMPLES)
    t = np.linspace(phantom.sticker_t(True), phantom.sticker_t(False), ORACLE_SAMPLES)
    vein = np.asarray(phantom.vein_center(t))
    result = {}
    for key, line in (("skin", oracle), ("vertical", vein)):
        distance = _horizontal_distance(line, samples)
        distance = distance[np.isfinite(distance)] * 1e3
        result[key] = _distance_stats(distance)
    orientations = np.asarray(model.orientation(s))
    axis = axis_to_vein(samples, probe_axis(orientations), vein)
    result["axis"] = _distance_stats(axis[np.isfinite(axis)] * 1e3)
    angle = orientation_error(samples, orientations, oracle_path_model(phantom))
    angle = np.degrees(angle[np.isfinite(angle)])
    return {**result["skin"], "vertical": result["vertical"], "axis": result["axis"],
            "orientation": {"mean_deg": float(angle.mean()), "max_deg": float(angle.max()),
                            "samples": len(angle)}}


def orientation_error(positions: np.ndarray, orientations: np.ndarray,
                      oracle: _core.PathModel) -> np.ndarray:
    """rad per path sample (N×3 positions, N×4 orientations): the rotation angle from the oracle
    model's frame at its point closest to the sample, or from that frame turned 180° about the
    probe axis if nearer; NaN where the closest point is an end of the oracle path."""
    s = np.asarray(oracle.closest_s(positions))
    truth = np.asarray(oracle.orientation(s)).reshape(-1, 4)
    turned = quaternion_multiply(truth, HALF_TURN_ABOUT_Z)
    angle = np.minimum(quaternion_angle(orientations, truth), quaternion_angle(orientations, turned))
    return np.where((s > 0.0) & (s < 1.0), angle, np.nan)


def _distance_stats(distance_mm: np.ndarray) -> dict:
    return {"mean_mm": float(distance_mm.mean()), "max_mm": float(distance_mm.max()),
            "samples": len(distance_mm)}


def coarse_metrics(plan: CoarsePlan, model: _core.PathModel, frame: RgbdFrame) -> dict:
    segmentation = plan.segmentation
    return {
        "rgbd_frame": int(frame.index),
        "arm_pixels": int(segmentation.mask.sum()),
        "arm_points": len(segmentation.cloud),
        "table_plane": segmentation.plane.tolist(),
        "skeleton_pixels": int(plan.skeleton.sum()),
        "longest_path_pixels": len(plan.longest),
        "stickers_px": {s.colour: {"centroid": s.centroid_px.tolist(), "pixels": s.pixels}
                        for s in (plan.start, plan.end)},
        "waypoints": len(plan.points),
        "path_length_mm": model.path_length * 1e3,
        "model_id": int(model.id),
    }


def fine_metrics(record, observations: Observations, centreline: Centreline,
                 model: _core.PathModel) -> dict:
    return {
        "sweep_frames": len(record.frame_index),
        "frames_in_contact": int(record.in_contact.sum()),
        "observations": len(record.observations),
        "vein_found": len(observations),
        "chained": int(centreline.chained.sum()),
        "outliers": int(centreline.outliers.sum()),
        "centres": len(centreline.observations),
        "first_centre_frame": int(observations.frame_index[centreline.first]),
        "bridged_gaps_mm": [[lo * 1e3, hi * 1e3] for lo, hi in centreline.gaps],
        "sweep_duration_s": record.duration_s,
        "sweep_attempts": record.attempts,
        "probe_flipped": record.probe_flipped,
        "path_length_mm": model.path_length * 1e3,
        "model_id": int(model.id),
    }
