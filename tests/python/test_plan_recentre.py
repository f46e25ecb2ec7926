"""planning.fine_sweeps.planned_fine without a robot: the sweeps it makes and the paths it
publishes when the chain loses the vein or sees it far off the image centre (such a sweep is
followed by one along the re-centred path, at most FineSettings.max_sweeps in all; the fine path
comes from the last sweep; a vein still lost is a PlanningError naming the stretch and the
path); fine.largest_offset of known centroids."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from robdvt import _core
from robdvt.planning import fine_sweeps
from robdvt.planning.coarse import PlanningError
from robdvt.planning.fine import FineSettings, largest_offset
from robdvt.planning.workflow import PLANNING_SWEEP
from test_plan_fine import FRAMES, LENGTH, WIDTH, observations, straight_path


class Robot:
    """recorded_sweep, sweep_observations and publish_projected of a fake robot: sweep k shows
    the vein as `sweeps[k]` says (frames dropped), every published path is the straight one."""

    def __init__(self, monkeypatch, *drops, shift: float = 0.0) -> None:
        """`shift` m: the first sweep's centroids that much farther across (and in the image)."""
        self.drops, self.shift, self.swept, self.published = list(drops), shift, [], []
        monkeypatch.setattr(fine_sweeps, "recorded_sweep", self.sweep)
        monkeypatch.setattr(fine_sweeps, "sweep_observations", self.observations)
        monkeypatch.setattr(fine_sweeps, "publish_projected", self.publish)
        monkeypatch.setattr(fine_sweeps, "reachable_from_ready", self.planned)

    def sweep(self, client, recorder, model, settings, start=None):
        self.swept.append(int(model.id))
        return SimpleNamespace(number=len(self.swept), duration_s=1.0, robot_s=2.0, phase_s={})

    def observations(self, record, path):
        drop = self.drops[min(record.number, len(self.drops)) - 1]
        obs = observations(path, drop=drop)[0]
        if record.number == 1:
            obs.across += self.shift
            obs.centroid_b[:, 0] -= self.shift
            obs.centroid_px[:, 1] += self.shift / (0.0375 / WIDTH)
        return obs

    def planned(self, centres, surface, source, first_id, say):
        return self.publish(None, centres, surface, source, first_id, say)

    def publish(self, client, centres, surface, source, first_id, say):
        self.published.append((source, first_id, centres))
        model = straight_path()
        data = model.data()
        data.id = first_id
        return type(model)(data), 1.0, []


def plan(robot: Robot, settings: FineSettings | None = None):
    recorder = SimpleNamespace(geometry=GEOMETRY)
    coarse = straight_path()
    records, sweeps = {}, []
    planned = fine_sweeps.planned_fine(None, recorder, coarse, None, PLANNING_SWEEP,
                                       settings or FineSettings(), None, records, sweeps,
                                       say=lambda *a: None)
    return planned, coarse, records, sweeps


LOST = list(range(300, 420))  # 40 mm without the vein
GEOMETRY = _core.UltrasoundGeometry(width=WIDTH, height=256, footprint=0.0375, depth=0.055)


def test_largest_offset_is_the_farthest_centroid_from_the_image_centre_line():
    obs = observations(straight_path())[0]   # columns follow the vein, −2 to 4 mm off centre
    line = SimpleNamespace(observations=obs)
    assert largest_offset(line, GEOMETRY) == pytest.approx(0.004, abs=2e-5)


def test_a_sweep_that_keeps_the_vein_gives_the_fine_path_at_once(monkeypatch):
    robot = Robot(monkeypatch, [])
    planned, coarse, records, sweeps = plan(robot)
    assert robot.swept == [coarse.id] and [p[0] for p in robot.published] == ["fine"]
    assert planned.swept is coarse and list(records) == ["planning_sweep"]
    assert len(sweeps) == 1 and sweeps[0]["lost_mm"] == []
    assert sweeps[0]["largest_offset_mm"] == pytest.approx(4.0, abs=0.02)  # ≤ 5: not re-swept
    assert len(robot.published[0][2]) == FRAMES


def test_a_lost_vein_is_swept_again_along_the_recentred_path_and_planned_from_that(monkeypatch):
    robot = Robot(monkeypatch, LOST, [])
    planned, coarse, records, sweeps = plan(robot)
    assert [p[:2] for p in robot.published] == [("recentred", 120), ("fine", 102)]
    assert robot.swept == [coarse.id, 120] and planned.swept.id == 120
    assert list(records) == ["planning_sweep", "planning_sweep_2"]
    assert sweeps[0]["lost_mm"] == [pytest.approx([299 * LENGTH / 719 * 1e3,
                                                   420 * LENGTH / 719 * 1e3], abs=1e-3)]
    assert sweeps[1]["lost_mm"] == [] and len(planned.centreline.observations) == FRAMES
    recentred = robot.published[0][2]   # every 2 mm of the path, the vein between the lost ends
    assert 120 <= len(recentred) <= 122 and np.isfinite(recentred).all()


def test_a_vein_seen_far_off_the_image_centre_is_swept_again_along_the_recentred_path(
        monkeypatch):
    robot = Robot(monkeypatch, [], shift=0.0015)   # 5.5 mm off the centre at the most
    planned, _, _, sweeps = plan(robot)
    assert [p[:2] for p in robot.published] == [("recentred", 120), ("fine", 102)]
    assert sweeps[0]["lost_mm"] == [] and sweeps[0]["largest_offset_mm"] == pytest.approx(5.5,
                                                                                           abs=0.02)
    # the fine path's centres are the second sweep's, not the shifted ones
    np.testing.assert_allclose(robot.published[1][2], planned.centreline.observations.centroid_b)
    robot = Robot(monkeypatch, [], shift=0.0015)
    plan(robot, FineSettings(recentre_offset=0.006))
    assert [p[0] for p in robot.published] == ["fine"]


def test_a_vein_lost_in_every_sweep_is_an_error_naming_the_last_path(monkeypatch):
    robot = Robot(monkeypatch, LOST)
    with pytest.raises(PlanningError, match=r"lost over 40\.4 mm of the sweep, from 99\.8 to "
                                            r"140\.2 mm along the re-centred path \(sweep 3\)"):
        plan(robot)
    assert robot.swept == [0, 120, 130]  # the coarse path here has id 0
    assert [p[:2] for p in robot.published] == [("recentred", 120), ("recentred", 130)]
    robot = Robot(monkeypatch, LOST)
    with pytest.raises(PlanningError, match="along the coarse path"):
        plan(robot, FineSettings(max_sweeps=1))
    assert robot.swept == [0] and robot.published == []
