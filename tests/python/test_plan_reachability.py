"""The fine path's probe frames chosen so that the controller can follow them from the ready
pose, where the exam's controller starts (planning.fine_sweeps.reachable_from_ready), with the
controller's own reachability check (robdvt._core.plan_path_reachability), on the default
phantom: the path over its true vein centre line projected onto the arm cloud of the survey
frame. Why path_candidates tries both directions: the check follows the arm's redundant posture
from the path's first pose, and the same poses perpendicular to the skin that drift the wrist
(joint 6) into its margin when followed from the red sticker keep every joint clear of it when
followed from the green one."""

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


def ready_check(model: _core.PathModel):
    return _core.plan_path_reachability(model, str(URDF), np.asarray(_core.READY_POSE))


def test_the_fine_path_is_reachable_from_the_ready_pose_with_the_vein_on_its_axis(default_vein):
    phantom, surface, centres = default_vein
    model, scale, refusals = reachable_from_ready(centres, surface, "fine", 102, say=lambda *a: None)
    assert ready_check(model).min_margin >= MARGIN
    assert len(refusals) == [1.0, 0.85, 0.7, 0.55].index(scale)  # the forward ones before it
    assert path_to_vein(model, phantom)["axis"]["max_mm"] < 0.5


def test_the_same_poses_followed_from_the_other_end_keep_the_wrist_clear_of_its_limit(
        default_vein):
    _, surface, centres = default_vein
    candidates = list(path_candidates(centres, surface, "fine", 102, False))
    assert [(scale, reverse) for scale, reverse, _ in candidates] == [
        (1.0, False), (0.85, False), (0.7, False), (0.55, False),
        (1.0, True), (0.85, True), (0.7, True), (0.55, True)]
    forward, backward = candidates[0][2], candidates[4][2]
    with pytest.raises(ValueError, match="joint 6 comes within"):
        ready_check(forward)
    assert ready_check(backward).min_margin >= MARGIN
    # The same skin points, end to end.
    np.testing.assert_allclose(np.asarray(forward.position([0.0, 1.0])),
                               np.asarray(backward.position([1.0, 0.0])), atol=1e-4)
