"""Fine planning (robdvt.planning.fine) with known answers: a vein centroid chain with outliers,
a false first detection and gaps along a straight coarse path; Eq. 10 and the normal-line
projection onto a synthetic cylinder cloud; the evaluation metrics."""

from __future__ import annotations

import numpy as np
import pytest

from robdvt import _core
from robdvt.geometry import HALF_TURN_ABOUT_Z, quaternion_multiply
from robdvt.path.fit import fit_path
from robdvt.planning.coarse import PlanningError
from robdvt.planning.evaluation import (
    axis_to_vein,
    deviation_stats,
    lateral_mm,
    orientation_error,
    path_to_vein,
)
from robdvt.planning.fine import (
    ArmSurface,
    FineSettings,
    Observations,
    chain_centroids,
    check_gaps,
    first_centre,
    project_to_surface,
    recentred_centres,
    supported,
    tilt_scaled,
    trace_centroids,
)
from robdvt.runtime.controller_process import DEFAULT_PHANTOM
from robdvt.sim.oracle import oracle_path_model

WIDTH = 256
LENGTH = 0.24  # m, the coarse path: a straight line along +y at x = 0.5, z = 0.05
FRAMES = 720   # one frame per 1/3 mm


def straight_path() -> _core.PathModel:
    y = np.linspace(-0.12, 0.12, 200)
    points = np.column_stack([np.full_like(y, 0.5), y, np.full_like(y, 0.05)])
    return fit_path(points, np.tile([0.0, 0.0, -1.0], (len(y), 1)))


def vein_across(y: np.ndarray) -> np.ndarray:
    """True across-path offset of the vein, m (x_B − 0.5; the path's left is −x here)."""
    return 0.006 * np.sin(np.pi * (y + 0.12) / LENGTH) - 0.002


def observations(path, frames=FRAMES, drop=(), false_at=(), false_offset=0.008, spike_at=()):
    """One detection per frame along the path: the vein centre 12 mm deep, or a false one
    (`false_offset` beside it) at the frames `false_at`, a 1.8 mm spike at `spike_at`, none at
    `drop`. Pixel columns follow the across offset (the probe over the coarse path)."""
    y = np.linspace(-0.12, 0.12, frames)
    across = vein_across(y)
    across[list(false_at)] += false_offset
    across[list(spike_at)] += 0.0018
    keep = np.setdiff1d(np.arange(frames), np.asarray(drop, dtype=int))
    centroid_b = np.column_stack([0.5 - across, y, np.full(frames, 0.038)])[keep]
    # across = −(x − 0.5): the path's tangent is +y, its left (across > 0) is −x
    col = WIDTH / 2 + across[keep] / (0.0375 / WIDTH)
    centroid_px = np.column_stack([np.full(len(keep), 80.0), col])
    return Observations.on_path(keep, centroid_px, centroid_b, path), y[keep], across[keep]


def test_observations_are_placed_along_and_across_the_coarse_path():
    path = straight_path()
    obs, y, across = observations(path)
    np.testing.assert_allclose(obs.along, y + 0.12, atol=2e-5)
    np.testing.assert_allclose(obs.across, across, atol=2e-5)


def test_the_chain_keeps_the_vein_and_drops_false_detections_and_spikes():
    path = straight_path()
    false_at = list(range(200, 215)) + [400, 401]
    spike_at = [300, 500, 501]
    obs, _, _ = observations(path, false_at=false_at, spike_at=spike_at)
    line = chain_centroids(obs, WIDTH, path.path_length)
    kept = set(line.observations.frame_index.tolist())
    assert kept.isdisjoint(false_at) and kept.isdisjoint(spike_at)
    assert len(kept) == FRAMES - len(false_at) - len(spike_at)
    assert not line.chained[false_at].any()          # 8 mm away: never joins the chain
    assert line.outliers[spike_at].all()             # 1.8 mm: joins, then dropped as outlier
    np.testing.assert_allclose(line.observations.across, vein_across(line.observations.centroid_b[:, 1]),
                               atol=1e-9)


def test_the_first_centre_is_the_detection_nearest_the_image_centre_or_the_given_pixel():
    path = straight_path()
    # The first 10 frames see a false detection nearer the image centre than the vein (which is
    # 2 mm off it at the start): the automatic pick starts on it, and the chain it starts never
    # reaches the vein 2.5 mm away in time; the manual pick starts on the vein.
    # (The bound does not grow here: max_reacquire = max_jump.)
    obs, _, _ = observations(path, false_at=range(10), false_offset=0.0025)
    rigid = FineSettings(max_jump=0.001, max_reacquire=0.001)
    with pytest.raises(PlanningError, match="the vein is lost over .* from 3.0 to"):
        chain_centroids(obs, WIDTH, path.path_length, rigid)
    vein_col = WIDTH / 2 + vein_across(np.array([-0.12]))[0] / (0.0375 / WIDTH)
    manual = chain_centroids(obs, WIDTH, path.path_length, rigid,
                             first_centroid_px=(80.0, vein_col))
    assert manual.first >= 10
    assert set(manual.observations.frame_index.tolist()).isdisjoint(range(10))
    # With the bound growing by 0.1 mm per mm, the chain started on the false detection reaches
    # the vein (which turns towards it: 1.6 mm away at frame 35, 8.7 mm on, 1 + 0.87 mm
    # allowed) and follows it to the end; the false start, supported by 10 frames, stays in the
    # chain (the manual pick is for that).
    grown = chain_centroids(obs, WIDTH, path.path_length,
                            FineSettings(max_jump=0.001, drift=0.1, max_reacquire=0.003))
    assert grown.first < 10 and not grown.lost
    assert np.flatnonzero(grown.chained[10:])[0] + 10 == 35 and grown.chained[35:].all()


def test_a_one_frame_detection_is_unsupported_and_never_the_first_centre():
    path = straight_path()
    obs, _, _ = observations(path)
    # a false detection in the image centre, 8 mm above the vein, 5 frames before it is seen
    lone = Observations.on_path([-5], [[40.0, WIDTH / 2]], [[0.5, -0.1217, 0.046]], path)
    both = Observations(*(np.concatenate([getattr(lone, f), getattr(obs, f)])
                          for f in ("frame_index", "centroid_px", "centroid_b", "along", "across")))
    support = supported(both, FineSettings())
    assert not support[0] and support[1:].all()
    assert first_centre(both, WIDTH, FineSettings()) != 0
    line = chain_centroids(both, WIDTH, path.path_length)
    assert not line.chained[0] and line.chained[1:].all()


def vein_with_a_step(path, step: float, lost=range(300, 420), blob_at=None):
    """A straight vein under the path, lost over 40 mm (frames `lost`) and seen again `step` m
    farther across (the vein the probe left, met again; or at 5 mm, the artery beside it);
    optionally a one-frame blob 3 mm off at frame `blob_at`."""
    y = np.linspace(-0.12, 0.12, FRAMES)
    across = np.where(np.arange(FRAMES) > max(lost), step, 0.0)
    if blob_at is not None:
        across[blob_at] += 0.003
    keep = np.setdiff1d(np.arange(FRAMES), np.asarray(lost))
    centroid_b = np.column_stack([0.5 - across, y, np.full(FRAMES, 0.038)])[keep]
    centroid_px = np.column_stack([np.full(len(keep), 80.0),
                                   WIDTH / 2 + across[keep] / (0.0375 / WIDTH)])
    return Observations.on_path(keep, centroid_px, centroid_b, path)


def test_the_vein_is_reacquired_after_a_lost_stretch_within_the_grown_bound_when_supported():
    path = straight_path()
    # 3 mm after 40 mm: beyond max_jump (2 mm), within 2 + 0.15 · 40 → 4 mm (max_reacquire)
    line = trace_centroids(vein_with_a_step(path, 0.003), WIDTH, path.path_length)
    assert line.chained.all()
    (lo, hi), = line.lost
    assert (lo, hi) == pytest.approx((299 * LENGTH / 719, 420 * LENGTH / 719), abs=1e-6)
    with pytest.raises(PlanningError, match=r"lost over 40\.4 mm of the sweep, from 99\.8 to "
                                            r"140\.2 mm along the coarse path"):
        chain_centroids(vein_with_a_step(path, 0.003), WIDTH, path.path_length)
    # 5 mm (the artery's distance) is never joined: the chain ends at the lost stretch
    far = trace_centroids(vein_with_a_step(path, 0.005), WIDTH, path.path_length)
    assert far.lost[-1] == pytest.approx((299 * LENGTH / 719, LENGTH), abs=1e-6)
    # a one-frame blob 3 mm off the vein 10 frames after the stretch joins by neither bound
    blob = vein_with_a_step(path, 0.0, blob_at=430)
    assert not supported(blob, FineSettings())[np.searchsorted(blob.frame_index, 430)]
    k = int(np.searchsorted(blob.frame_index, 430))
    assert not trace_centroids(blob, WIDTH, path.path_length).chained[k]


def test_recentred_centres_interpolate_a_lost_stretch_and_hold_the_ends():
    path = straight_path()
    y = np.linspace(-0.08, 0.08, 300)
    y = y[(y < -0.02) | (y > 0.03)]  # seen from 40 to 100 and 150 to 200 mm along the path
    across = np.where(y < 0.0, 0.004, -0.006)     # 4 mm left of the path, then 6 mm right
    height = np.where(y < 0.0, 0.036, 0.040)
    obs = Observations.on_path(np.arange(len(y)), np.zeros((len(y), 2)),
                               np.column_stack([0.5 - across, y, height]), path)
    line = trace_centroids(obs, WIDTH, path.path_length, FineSettings(max_jump=0.02,
                                                                      max_reacquire=0.02))
    centres = recentred_centres(line, path, 0.002)
    spacing = np.diff(centres[:, 1])
    assert spacing.max() <= 0.002 and spacing.min() > 0.0019  # every ≤ 2 mm of the 240 mm path
    at = np.array([0.0, 0.09, 0.125, 0.16, 0.24])  # m along: before, seen, lost, seen, after
    k = np.array([np.argmin(np.abs(centres[:, 1] + 0.12 - a)) for a in at])
    lo, hi = y[y < 0.0][-1] + 0.12, y[y > 0.03][0] + 0.12
    f = (0.125 - lo) / (hi - lo)
    expected_across = [0.004, 0.004, 0.004 + f * (-0.010), -0.006, -0.006]
    expected_height = [0.036, 0.036, 0.036 + f * 0.004, 0.040, 0.040]
    np.testing.assert_allclose(0.5 - centres[k, 0], expected_across, atol=2e-4)
    np.testing.assert_allclose(centres[k, 1], at - 0.12, atol=1e-3)
    np.testing.assert_allclose(centres[k, 2], expected_height, atol=2e-4)


def test_short_gaps_are_bridged_and_a_long_one_is_an_error_naming_its_span():
    path = straight_path()
    short = list(range(300, 330))              # 10 mm without the vein
    obs, _, _ = observations(path, drop=short)
    line = chain_centroids(obs, WIDTH, path.path_length)
    assert len(line.gaps) == 1
    lo, hi = line.gaps[0]
    assert hi - lo == pytest.approx(31 * LENGTH / (FRAMES - 1), abs=1e-4)
    long = list(range(300, 360))               # 61 frame spacings: 20.4 mm
    obs, _, _ = observations(path, drop=long)
    with pytest.raises(PlanningError, match=r"lost over 20\.4 mm of the sweep, from 99\.8 to "
                                            r"120\.2 mm along the coarse path \(s = 0\.416"):
        chain_centroids(obs, WIDTH, path.path_length)


def test_a_sweep_that_loses_the_vein_at_an_end_or_entirely_fails():
    with pytest.raises(PlanningError, match="from 0.0 to"):
        check_gaps(np.linspace(0.02, 0.24, 100), 0.24, 0.015)
    with pytest.raises(PlanningError, match="to 240.0 mm"):
        check_gaps(np.linspace(0.0, 0.22, 100), 0.24, 0.015)
    path = straight_path()
    empty = Observations.on_path([], np.zeros((0, 2)), np.zeros((0, 3)), path)
    with pytest.raises(PlanningError, match="found the vein in no ultrasound frame"):
        chain_centroids(empty, WIDTH, path.path_length)


# ---------------------------------------------------------------------------------- Eq. 10
AXIS_X, AXIS_Z, RADIUS = 0.5, 0.0, 0.045  # a circular cylinder along y


def cylinder_surface(settings: FineSettings) -> ArmSurface:
    """A dense cloud on the cylinder's upper half with its exact outward normals."""
    angle, y = np.meshgrid(np.linspace(-1.3, 1.3, 400), np.linspace(-0.05, 0.05, 120))
    cloud = np.column_stack([AXIS_X + RADIUS * np.sin(angle.ravel()), y.ravel(),
                             AXIS_Z + RADIUS * np.cos(angle.ravel())])
    normals = np.column_stack([np.sin(angle.ravel()), np.zeros(angle.size), np.cos(angle.ravel())])
    return ArmSurface(cloud, normals, settings)


def test_eq10_projects_vertically_with_the_normal_there():
    settings = FineSettings(normal_line=False, height_radius=0.0015, normal_radius=0.002)
    centre = np.array([[AXIS_X + 0.015, 0.0, 0.020]])
    points, axes = project_to_surface(centre, cylinder_surface(settings))
    expected_z = AXIS_Z + np.sqrt(RADIUS**2 - 0.015**2)
    np.testing.assert_allclose(points[0], [AXIS_X + 0.015, 0.0, expected_z], atol=3e-4)
    expected_axis = -np.array([0.015, 0.0, expected_z - AXIS_Z]) / RADIUS
    assert np.degrees(np.arccos(axes[0] @ expected_axis)) < 1.0


def test_the_normal_line_projection_puts_the_vein_on_the_probe_axis():
    """On a circular cylinder the skin point whose normal line passes through the vein is the
    radial one: axis + R·(c − axis)/|c − axis|."""
    surface = cylinder_surface(FineSettings(height_radius=0.0015, normal_radius=0.002))
    centres = np.array([[AXIS_X + 0.015, 0.0, 0.020], [AXIS_X - 0.010, 0.01, 0.030],
                        [AXIS_X, -0.01, 0.030]])
    points, axes = project_to_surface(centres, surface)
    radial = centres - [AXIS_X, 0.0, AXIS_Z]
    radial[:, 1] = 0.0
    expected = np.array([AXIS_X, 0.0, AXIS_Z]) + RADIUS * radial / np.linalg.norm(radial, axis=1)[:, None]
    expected[:, 1] = centres[:, 1]
    np.testing.assert_allclose(points, expected, atol=3e-4)
    offset = centres - points
    off_axis = np.linalg.norm(offset - np.sum(offset * axes, axis=1)[:, None] * axes, axis=1)
    assert off_axis.max() < 3e-4  # the vein on the probe's centre line


def test_a_scaled_tilt_keeps_the_vein_on_the_probe_axis():
    surface = cylinder_surface(FineSettings(height_radius=0.0015, normal_radius=0.002))
    centre = np.array([[AXIS_X + 0.015, 0.0, 0.020]])
    half, half_axes = project_to_surface(centre, surface, tilt_scale=0.5)
    normal_tilt = np.degrees(np.arctan2(half[0, 0] - AXIS_X, half[0, 2] - AXIS_Z))
    assert np.degrees(np.arccos(-half_axes[0, 2])) == pytest.approx(0.5 * normal_tilt, rel=0.03)
    offset = centre[0] - half[0]
    assert np.linalg.norm(np.cross(offset, half_axes[0])) < 3e-4


def test_tilt_scaled_turns_axes_in_their_vertical_plane():
    axes = np.array([[np.sin(0.4), 0.0, -np.cos(0.4)], [0.0, 0.0, -1.0],
                     [0.0, -np.sin(0.2), -np.cos(0.2)]])
    scaled = tilt_scaled(axes, 0.5)
    np.testing.assert_allclose(scaled, [[np.sin(0.2), 0.0, -np.cos(0.2)], [0.0, 0.0, -1.0],
                                        [0.0, -np.sin(0.1), -np.cos(0.1)]], atol=1e-12)
    np.testing.assert_allclose(tilt_scaled(axes, 1.0), axes, atol=1e-12)


def test_a_centre_outside_the_cloud_is_an_error():
    surface = cylinder_surface(FineSettings())
    with pytest.raises(PlanningError, match="not under the arm's point cloud"):
        project_to_surface(np.array([[0.7, 0.0, 0.02]]), surface)


# ------------------------------------------------------------------------------- evaluation
def test_deviation_stats_of_known_values():
    stats = deviation_stats(np.array([1.0, -3.0, np.nan, 2.0]), 5)
    assert stats["frames"] == 5 and stats["found_fraction"] == pytest.approx(0.6)
    assert stats["mean_mm"] == pytest.approx(2.0)
    assert stats["std_mm"] == pytest.approx(np.std([1.0, 3.0, 2.0]))
    assert stats["max_mm"] == 3.0
    assert stats["p95_mm"] == pytest.approx(np.percentile([1.0, 3.0, 2.0], 95))
    assert deviation_stats(np.array([np.nan]), 1)["mean_mm"] is None


def test_lateral_mm_is_zero_on_the_centre_column_and_signed():
    geometry = _core.UltrasoundGeometry()
    np.testing.assert_allclose(lateral_mm(geometry, [[50.0, 128.0], [50.0, 0.0]]),
                               [0.0, -18.75], atol=1e-12)


def test_path_to_vein_of_the_oracle_path_and_of_a_shifted_one():
    phantom = _core.Phantom.from_file(str(DEFAULT_PHANTOM))
    oracle = path_to_vein(oracle_path_model(DEFAULT_PHANTOM), phantom)
    assert oracle["max_mm"] < 0.05
    shifted = path_to_vein(oracle_path_model(DEFAULT_PHANTOM, lateral=0.002), phantom)
    assert shifted["mean_mm"] == pytest.approx(2.0, abs=0.15)
    # The vein lies below the sloping skin: its own centre line is off the skin line over it.
    assert oracle["vertical"]["max_mm"] > 2.0
    # The oracle's probe axis runs through the vein; 2 mm across the skin it misses it by ~2 mm.
    assert oracle["axis"]["max_mm"] < 0.1
    assert shifted["axis"]["mean_mm"] == pytest.approx(2.0, abs=0.2)
    assert oracle["orientation"]["max_deg"] < 0.01


def test_orientation_error_is_the_rotation_from_the_oracle_frame_up_to_the_half_turn():
    oracle = straight_path()
    s = np.linspace(0.0, 1.0, 11)
    positions = np.asarray(oracle.position(s))
    frames = np.asarray(oracle.orientation(s))
    tilt = np.array([np.cos(np.radians(2.5)), np.sin(np.radians(2.5)), 0.0, 0.0])  # 5° about x_P
    tilted = quaternion_multiply(frames, tilt)
    turned = quaternion_multiply(frames, HALF_TURN_ABOUT_Z)  # the controller's probe_flipped
    np.testing.assert_allclose(np.degrees(orientation_error(positions, tilted, oracle))[1:-1], 5.0,
                               atol=1e-6)
    np.testing.assert_allclose(orientation_error(positions, turned, oracle)[1:-1], 0.0, atol=1e-6)
    assert np.isnan(orientation_error(positions, frames, oracle)[[0, -1]]).all()  # the ends


def test_axis_to_vein_of_axes_through_beside_and_past_the_end_of_a_straight_vein():
    vein = np.column_stack([np.full(301, 0.5), np.linspace(-0.15, 0.15, 301), np.zeros(301)])
    y = np.array([-0.1, 0.0, 0.1, 0.2])
    above = np.column_stack([np.full(4, 0.503), y, np.full(4, 0.02)])
    down = np.tile([0.0, 0.0, -1.0], (4, 1))
    np.testing.assert_allclose(axis_to_vein(above, down, vein)[:3], 0.003, atol=1e-9)
    assert np.isnan(axis_to_vein(above, down, vein)[3])  # past the vein's end
    beside = np.column_stack([np.full(4, 0.51), y, np.full(4, 0.01)])
    tilted = np.tile([-1.0, 0.0, -1.0], (4, 1)) / np.sqrt(2.0)
    np.testing.assert_allclose(axis_to_vein(beside, tilted, vein)[:3], 0.0, atol=1e-9)
    up = -down  # the vein behind the probe is not in its image
    assert np.isnan(axis_to_vein(above, up, vein)).all()
