"""The fine path from ultrasound sweeps (paper Sec. III-B, Eq. 10): sweep the coarse path beside
`seg serve`, chain the vein centres it saw, sweep a path re-centred over the vein where the
chain lost it or saw it far off the image centre, and plan the path over the last sweep's
vein centres, projected onto the arm surface, that the controller can follow from the ready pose
(where the exam's controller starts).

    planned_fine(client, recorder, coarse, surface, sweep, settings, first_centroid_px, ...)
                                        the sweeps and the fine path (FinePlan)
    path_candidates(centres, surface, source, first_id, reverse_first)
                                        the paths over vein centres, perpendicular to the skin
                                        first, then less tilted, each in both directions
    publish_projected(client, centres, surface, source, first_id)
                                        the first candidate in the centres' direction that the
                                        controller takes where the probe is
    reachable_from_ready(centres, surface, source, first_id)
                                        the first candidate its reachability check takes from
                                        the ready pose
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from robdvt import _core
from robdvt.path.fit import fit_path
from robdvt.planning.coarse import PlanningError
from robdvt.planning.fine import (
    ArmSurface,
    Centreline,
    FineSettings,
    Observations,
    largest_offset,
    lost_message,
    project_to_surface,
    recentred_centres,
    trace_centroids,
)
from robdvt.planning.recorded_sweep import SweepRecord, SweepRecorder, lift_off, recorded_sweep
from robdvt.runtime import phases
from robdvt.runtime.controller_process import REPO_ROOT
from robdvt.runtime.lcm_client import ControllerClient, PathRefused
from robdvt.runtime.phases import SweepSettings

URDF = REPO_ROOT / "models" / "panda" / "panda.urdf"
FINE_MODEL_ID = 102       # + candidate (path_candidates): the fine path
RECENTRED_MODEL_ID = 110  # + 10 · sweep + candidate: the re-centred paths
TILT_SCALES = (1.0, 0.85, 0.7, 0.55)  # of the skin normal's tilt, tried in turn (path_candidates)


def vein_centroid(observation) -> tuple[list[float], list[float]] | None:
    """(centroid px, centroid in B) of the target vein of a VESSEL_OBS: its lumen's when found,
    its coapted walls' when seg serve sees it closed (a soft vein under the planning force: at the
    2 N contact floor a vein of collapse force near 2 N is closed under the probe, and is still
    where it is); None when no vein is the target."""
    if observation.found:
        return list(observation.centroid_px), list(observation.centroid_b)
    if 0 <= observation.target_vein < len(observation.veins):
        vein = observation.veins[observation.target_vein]
        if vein.state == "closed":
            return list(vein.centroid_px), list(vein.centroid_b)
    return None


def sweep_observations(record: SweepRecord, path: _core.PathModel) -> Observations:
    """The target vein's centre in every frame of the sweep that shows it (vein_centroid)."""
    seen = [(o.frame_index, centre) for o in record.observations
            if (centre := vein_centroid(o)) is not None]
    return Observations.on_path([index for index, _ in seen], [c[0] for _, c in seen],
                                [c[1] for _, c in seen], path)


def fine_centreline(record: SweepRecord, swept: _core.PathModel, image_width: int,
                    settings: FineSettings, first_centroid_px: tuple[float, float] | None = None,
                    ) -> tuple[Centreline, Observations]:
    """(centre line with its lost stretches, all observations) of a sweep of `swept`."""
    observations = sweep_observations(record, swept)
    centreline = trace_centroids(observations, image_width, swept.path_length, settings,
                                 first_centroid_px)
    return centreline, observations


def centre_points(centreline: Centreline) -> np.ndarray:
    """The chained vein centres (K×3, B) in order along the swept path (red to green sticker:
    every swept path runs the coarse path's way)."""
    order = np.argsort(centreline.observations.along, kind="stable")
    return centreline.observations.centroid_b[order]


def path_candidates(centres: np.ndarray, surface: ArmSurface, source: str, first_id: int,
                    reverse_first: bool) -> Iterator[tuple[float, bool, _core.PathModel]]:
    """(tilt scale, reversed, model) of the paths over vein centres (K×3, in order along the
    swept path), projected onto the arm surface (Eq. 10) and fitted, in the order to try them:
    in one direction (reversed if `reverse_first`) perpendicular to the skin, then with the probe
    tilt from vertical scaled down by TILT_SCALES in turn (the vein stays on the image's centre
    line: the skin point moves along with the axis); then the same in the other direction. Ids
    first_id, first_id + 1, ...

    Why both directions: the controller's reachability check (robot/path_reachability.h) follows
    the arm's redundant posture by IK from the path's first pose, from the configuration the
    path arrives in, and where it ends up depends on where it starts: a path whose
    as-fitted check drifts the wrist (joint 6) into its limit towards s = 1 can be reachable,
    every pose within the joint margins, when the same poses are followed from the other end,
    and a path starting far from where the probe is can leave the IK stuck at a joint limit
    from that far seed. Reversed, the path's x_P turns with its tangent: the probe's 180°
    about its axis, which the controller may turn back (probe_flipped); the image is the same
    cross-section."""
    projected = {scale: project_to_surface(centres, surface, scale) for scale in TILT_SCALES}
    index = 0
    for reverse in (reverse_first, not reverse_first):
        order = slice(None, None, -1) if reverse else slice(None)
        for scale, (points, axes) in projected.items():
            yield scale, reverse, fit_path(points[order], axes[order], source=source,
                                           model_id=first_id + index)
            index += 1


def publish_projected(client: ControllerClient, centres: np.ndarray, surface: ArmSurface,
                      source: str, first_id: int, say=print,
                      ) -> tuple[_core.PathModel, float, list[str]]:
    """Publishes the first of path_candidates in the centres' own direction that the controller
    takes (the largest tilt scale). Returns (model, tilt scale, the refusals on the way);
    PathRefused if even the last is refused, or at once for a refusal other than "unreachable".
    Not the reversed ones: from where a sweep leaves the probe, the LAND's transit to a reversed
    re-centred path's first posture ran a joint into its limit on wrist-limit.yaml (the
    controller's joint_limit fault; docs/known-gaps.md)."""
    refusals = []
    lift_off(client)
    for scale, _, model in path_candidates(centres, surface, source, first_id, False):
        try:
            phases.path(client, model)
            return model, scale, refusals
        except PathRefused as refused:
            if "unreachable" not in str(refused) or scale == TILT_SCALES[-1]:
                raise
            refusals.append(str(refused))
            say(f"plan: {source} path with tilt × {scale:g} refused as unreachable")
    raise AssertionError("unreachable")


def reachable_from_ready(centres: np.ndarray, surface: ArmSurface, source: str, first_id: int,
                         say=print) -> tuple[_core.PathModel, float, list[str]]:
    """The first of path_candidates (as planned first: red to green sticker) that the
    controller's own reachability check takes from the ready pose, where the exam's controller
    starts and receives it. Returns (model, tilt scale, the reasons of the ones before);
    PathRefused naming every candidate's reason if none is reachable."""
    reasons = []
    for scale, reverse, model in path_candidates(centres, surface, source, first_id, False):
        try:
            _core.plan_path_reachability(model, str(URDF), np.asarray(_core.READY_POSE))
            return model, scale, reasons
        except ValueError as refused:
            reasons.append(f"path model {model.id} (tilt × {scale:g}"
                           + (", reversed" if reverse else "") + f"): {refused}")
            say(f"plan: {source} path with tilt × {scale:g}" + (" (reversed)" if reverse else "")
                + " is unreachable from the ready pose")
    raise PathRefused(f"no {source} path is reachable from the ready pose: " + "; ".join(reasons))


@dataclass
class FinePlan:
    model: _core.PathModel
    tilt_scale: float
    refusals: list[str]
    swept: _core.PathModel       # the path of the last sweep, on which the centre line lies
    record: SweepRecord          # the last sweep
    observations: Observations
    centreline: Centreline


def sweep_summary(path: _core.PathModel, record: SweepRecord, observations: Observations,
                  centreline: Centreline) -> dict:
    """One sweep's entry of metrics.json's planning_sweeps (robot times in s)."""
    return {"path_id": int(path.id), "path_length_mm": path.path_length * 1e3,
            "sweep_s": record.duration_s, "robot_s": record.robot_s, "phase_s": record.phase_s,
            "vein_found": len(observations), "centres": len(centreline.observations),
            "bridged_gaps": len(centreline.gaps),
            "longest_bridged_mm": max(((hi - lo) * 1e3 for lo, hi in centreline.gaps),
                                      default=0.0),
            "lost_mm": [[lo * 1e3, hi * 1e3] for lo, hi in centreline.lost]}


def planned_fine(client: ControllerClient, recorder: SweepRecorder, coarse: _core.PathModel,
                 surface: ArmSurface, sweep: SweepSettings, settings: FineSettings,
                 first_centroid_px: tuple[float, float] | None, records: dict, sweeps: list[dict],
                 say=print) -> FinePlan:
    """Sweeps the coarse path and chains the vein centres; while the chain has lost the vein or
    has a centre more than recentre_offset off the image's centre line (and fewer than
    max_sweeps sweeps were made), sweeps the path re-centred over the vein the chain gives
    (fine.recentred_centres) and chains that sweep's centres. The fine path comes
    from the last sweep; PlanningError naming the stretch if it still lost the vein. Each
    sweep's record goes into `records`, its sweep_summary onto `sweeps` (also when one fails)."""
    swept = coarse
    for number in range(1, settings.max_sweeps + 1):
        say(f"plan: sweep {number}: path {swept.id} at {sweep.force:g} N, "
            f"{sweep.speed * 1e3:g} mm/s with seg serve")
        record = recorded_sweep(client, recorder, swept, sweep)
        records["planning_sweep" if number == 1 else f"planning_sweep_{number}"] = record
        centreline, observations = fine_centreline(record, swept, recorder.geometry.width,
                                                   settings, first_centroid_px)
        offset = largest_offset(centreline, recorder.geometry)
        sweeps.append(sweep_summary(swept, record, observations, centreline) | {
            "largest_offset_mm": offset * 1e3})
        if number == settings.max_sweeps or not (centreline.lost
                                                  or offset > settings.recentre_offset):
            break
        lost = ", ".join(f"{lo * 1e3:.0f}–{hi * 1e3:.0f}" for lo, hi in centreline.lost)
        say(f"plan: sweep {number} " + (f"lost the vein over {lost} mm" if lost else
                                        f"saw the vein {offset * 1e3:.1f} mm off the image "
                                        "centre") + "; sweeping a re-centred path")
        swept, _, _ = publish_projected(
            client, recentred_centres(centreline, swept, settings.recentre_spacing), surface,
            "recentred", RECENTRED_MODEL_ID + 10 * number, say)
        first_centroid_px = None  # the manual pick was a pixel of the first sweep's frames
    if centreline.lost:
        path_name = "coarse path" if swept is coarse else f"re-centred path (sweep {len(sweeps)})"
        raise PlanningError(lost_message(*centreline.lost[0], swept.path_length,
                                         settings.max_gap, path_name))
    fine, tilt_scale, refusals = reachable_from_ready(centre_points(centreline), surface,
                                                      "fine", FINE_MODEL_ID, say)
    return FinePlan(fine, tilt_scale, refusals, swept, record, observations, centreline)
