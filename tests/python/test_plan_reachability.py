"""The fine path's probe frames chosen so that the controller can follow them from the ready
pose, where the exam's controller starts (planning.fine_sweeps.reachable_from_ready), with the
controller's own reachability check (robdvt._core.plan_path_reachability): on the default
phantom, the path over the true vein centre line, projected onto the arm cloud of the survey
frame, is reachable perpendicular to the skin only when its poses are followed from the green
sticker's end; the red sticker's end drifts the wrist (joint 6) into its margin, and the planner
that tried that direction alone gave up the skin normal (tilt × 0.85)."""

from __future__ import annotations

import numpy as np
import pytest

from robdvt import _core
from robdvt.planning.coarse import frame_from_capture, plan_coarse
from robdvt.planning.evaluation import path_to_vein
from robdvt.planning.fine import ArmSurface, FineSettings
from robdvt.planning.fine_sweeps import URDF, path_candidates, reachable_from_ready
from robdvt.runtime.controller_process import DEFAULT_PHANTOM
from robdvt.sim.commands import capture_survey

MARGIN = 0.15  # rad, config/controller.yaml reachability.margin


@pytest.fixture(scope="module")
def default_vein():
    """(phantom, arm surface of its survey frame, its true vein centres between the stickers)."""
    phantom = _core.Phantom.from_file(str(DEFAULT_PHANTOM))
    _, capture, _ = capture_survey(phantom)
    segmentation = plan_coarse(frame_from_capture(capture)).segmentation
    surface = ArmSurface(segmentation.cloud, segmentation.normals, FineSettings())
    t = np.linspace(phantom.sticker_t(True), phantom.sticker_t(False), 150)
    return phantom, surface, np.asarray(phantom.vein_center(t))


def test_the_fine_path_stays_perpendicular_to_the_skin_and_reachable_from_the_ready_pose(
        default_vein):
    phantom, surface, centres = default_vein
    model, scale, refusals = reachable_from_ready(centres, surface, "fine", 102, say=lambda *a: None)
    assert scale == 1.0, refusals
    plan = _core.plan_path_reachability(model, str(URDF), np.asarray(_core.READY_POSE))
    assert plan.min_margin >= MARGIN
    assert path_to_vein(model, phantom)["axis"]["max_mm"] < 0.5  # the vein on the probe axis


def test_the_red_to_green_direction_alone_drifts_the_wrist_into_its_margin(default_vein):
    _, surface, centres = default_vein
    scale, reverse, forward = next(path_candidates(centres, surface, "fine", 102, False))
    assert (scale, reverse) == (1.0, False)
    with pytest.raises(ValueError, match="joint 6 comes within"):
        _core.plan_path_reachability(forward, str(URDF), np.asarray(_core.READY_POSE))
