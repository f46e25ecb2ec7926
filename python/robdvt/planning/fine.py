"""Fine scan path from the ultrasound sweep over the coarse path (paper Alg. 2, Eq. 10), as pure
functions of the vein observations and the arm point cloud:

1. Observations: every VESSEL_OBS of the sweep with a vein found, its centroid in B (^B_I T with
   the frame's own T_B_P), placed along the coarse path: `along` (m of arc length at the closest
   path point of the centroid) and `across` (m, horizontal, signed, perpendicular to the path).
2. trace_centroids (the paper picks the first centre by hand and links each to the nearest one
   in the next frame): the first is the detection closest to the image's horizontal centre among
   the first `first_frames` *supported* detections (at least `support` others within
   ±`support_window` along the path and `max_jump` of it: a vein seen in consecutive frames, not
   a one-frame blob), or the one nearest to `first_centroid_px` (the manual override). From it
   the chain runs forwards and backwards; a detection joins it when it lies within `max_jump`
   (across the path and in height) of the last one that joined, so a false detection (the artery
   beside the vein, a bright blob) never does. After frames without the vein the vein may have
   moved on: the bound grows by `drift` per metre along the path since the last one that joined,
   up to `max_reacquire` (below the artery's 6.3 mm least distance from the vein in the
   randomised phantoms), and a detection that joins only thanks to that growth must be
   supported. Then outliers: a chained centroid farther than `outlier_distance` across the path
   from the running median of its neighbours within ±`outlier_window` is dropped.
3. Gaps: stretches without a chained centroid up to `max_gap` long are bridged (the fit
   interpolates them); longer ones, and a chain that starts or ends more than `max_gap` from the
   sweep's ends, are the centre line's `lost` stretches. chain_centroids makes the first of them
   a PlanningError naming the stretch; the workflow first sweeps a re-centred path (step 5).
4. project_to_surface (Eq. 10): each centre point is projected vertically onto the arm cloud
   (the cloud's height at its xy: mean z of the cloud points within `height_radius` in the B
   xy-plane, not one nearest point, whose pixel spacing and depth noise would add ~0.5 mm and
   1 mm) and the outward surface normal is taken there. Ours beyond Eq. 10 (`normal_line`): the
   skin point is then moved, by fixed-point iteration, to where the line from the vein centre along
   that normal meets the skin, so that the probe, whose axis is −normal, holds the vein on its
   image's centre line also where the skin slopes (vertical projection puts a vein 15 mm deep under
   15° of slope 4 mm off the centre line).
5. recentred_centres: where the vein was lost, or seen more than `recentre_offset` off the
   image's centre line (largest_offset), because the sweep did not hold it near that line (on
   the randomised phantoms the coarse path can run well beside the vein), the UNet, trained on
   frames centred near the vein, is not to be trusted: far off the image centre it misses open
   veins and its centroids err several times more than with the vein centred
   (docs/known-gaps.md). The vein's centre under the whole path is then estimated from the chain:
   its offset across the path and its height relative to it are interpolated linearly over the
   lost stretches and held at the nearest chained value beyond the chain's ends (the vein
   followed from its last centroid). Those
   centres, projected as in step 4, give the path of the next sweep, which sees the vein near
   its image centre.

Nothing here moves the robot.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from robdvt import _core
from robdvt.planning.coarse import PlanningError, mean_normals


@dataclass(frozen=True)
class FineSettings:
    first_frames: int = 15          # supported detections among which the first centre is picked
    max_jump: float = 0.002         # m, across the path and in height between chained centres
    drift: float = 0.15             # m per m along: growth of max_jump over a stretch without
                                    # the vein (the 10 benchmark phantoms' veins: up to 0.13 m/m
                                    # sideways, 0.22 m/m in height)
    max_reacquire: float = 0.004    # m, the grown bound's cap
    support: int = 3                # other detections near a supported one (first, re-acquired)
    support_window: float = 0.003   # m along the path, ± of a detection, in which they count
    outlier_window: float = 0.010   # m along the path, half-width of the running median
    outlier_distance: float = 0.0015  # m across the path from the running median
    max_gap: float = 0.015          # m along the path: longer stretches without the vein fail
    max_sweeps: int = 3             # the coarse path's, then re-centred ones while the vein is lost
    recentre_spacing: float = 0.002  # m along the path between re-centred vein centres
    recentre_offset: float = 0.005  # m off the image's centre line: farther, sweep re-centred
    height_radius: float = 0.003    # m, xy radius of the cloud points giving the skin height
    normal_radius: float = 0.0075   # m, 3D radius of the cloud normals averaged at a skin point
    normal_line: bool = True        # move the skin point onto the vein's normal line (see above)
    projection_iterations: int = 8
    projection_tolerance: float = 1e-5  # m


@dataclass
class Observations:
    """The sweep's vein detections in frame order."""

    frame_index: np.ndarray    # (N,) us_frame_t.index
    centroid_px: np.ndarray    # (N, 2) row, col
    centroid_b: np.ndarray     # (N, 3) m, B
    along: np.ndarray          # (N,) m along the coarse path
    across: np.ndarray         # (N,) m, horizontal, perpendicular to the coarse path (signed)

    @classmethod
    def on_path(cls, frame_index, centroid_px, centroid_b, path: _core.PathModel) -> Observations:
        centroid_b = np.asarray(centroid_b, dtype=float).reshape(-1, 3)
        s = np.asarray(path.closest_s(centroid_b)) if len(centroid_b) else np.zeros(0)
        foot = np.asarray(path.position(s)).reshape(-1, 3)
        tangent = np.asarray(path.position_ds(s)).reshape(-1, 3)
        across_direction = np.column_stack([-tangent[:, 1], tangent[:, 0]])
        across_direction /= np.maximum(np.linalg.norm(across_direction, axis=1), 1e-12)[:, None]
        across = np.sum((centroid_b[:, :2] - foot[:, :2]) * across_direction, axis=1)
        order = np.argsort(np.asarray(frame_index), kind="stable")
        return cls(np.asarray(frame_index, dtype=np.int64)[order],
                   np.asarray(centroid_px, dtype=float).reshape(-1, 2)[order], centroid_b[order],
                   s[order] * path.path_length, across[order])

    def __len__(self) -> int:
        return len(self.frame_index)

    def subset(self, keep: np.ndarray) -> Observations:
        return Observations(self.frame_index[keep], self.centroid_px[keep], self.centroid_b[keep],
                            self.along[keep], self.across[keep])


@dataclass
class Centreline:
    observations: Observations   # the chained centroids kept, in frame order
    first: int                   # index in the sweep's observations of the first centre
    chained: np.ndarray          # (N,) bool over the sweep's observations: joined the chain
    outliers: np.ndarray         # (N,) bool: chained, then dropped as outliers
    gaps: list[tuple[float, float]]  # bridged stretches (along from, to), m
    lost: list[tuple[float, float]] = field(default_factory=list)  # longer ones, m


def supported(observations: Observations, settings: FineSettings) -> np.ndarray:
    """(N,) bool: at least `support` other detections lie within ±support_window along the path
    and max_jump across it and in height."""
    along, across, height = (observations.along, observations.across,
                             observations.centroid_b[:, 2])
    near = ((np.abs(along[:, None] - along[None, :]) <= settings.support_window)
            & (np.hypot(across[:, None] - across[None, :], height[:, None] - height[None, :])
               <= settings.max_jump))
    return near.sum(axis=1) - 1 >= settings.support


def first_centre(observations: Observations, image_width: int, settings: FineSettings,
                 first_centroid_px: tuple[float, float] | None = None,
                 support: np.ndarray | None = None) -> int:
    """Index of the chain's first centre (module docstring, step 2) among the detections with
    `support` (default: supported(); all of them when none is)."""
    if not len(observations):
        raise PlanningError("the sweep found the vein in no ultrasound frame")
    support = supported(observations, settings) if support is None else support
    pool = np.flatnonzero(support) if support.any() else np.arange(len(observations))
    candidates = pool[:settings.first_frames]
    if first_centroid_px is None:
        distance = np.abs(observations.centroid_px[candidates, 1] - 0.5 * image_width)
    else:
        distance = np.linalg.norm(observations.centroid_px[candidates] - np.asarray(first_centroid_px),
                                  axis=1)
    return int(candidates[np.argmin(distance)])


def _chain_from(observations: Observations, first: int, step: int, settings: FineSettings,
                support: np.ndarray) -> list[int]:
    chained = [first]
    last = first
    for k in range(first + step, len(observations) if step > 0 else -1, step):
        jump = np.hypot(observations.across[k] - observations.across[last],
                        observations.centroid_b[k, 2] - observations.centroid_b[last, 2])
        grown = min(settings.max_reacquire, settings.max_jump + settings.drift
                    * abs(observations.along[k] - observations.along[last]))
        if jump <= settings.max_jump or (jump <= grown and support[k]):
            chained.append(k)
            last = k
    return chained


def trace_centroids(observations: Observations, image_width: int, sweep_length: float,
                    settings: FineSettings | None = None,
                    first_centroid_px: tuple[float, float] | None = None) -> Centreline:
    """Steps 2 and 3 of the module docstring, the stretches longer than max_gap returned as the
    centre line's `lost`; `sweep_length` m is the swept path's s_N. PlanningError when no
    frame, or fewer than two on one centre line, show the vein."""
    cfg = settings or FineSettings()
    support = supported(observations, cfg) if len(observations) else np.zeros(0, dtype=bool)
    first = first_centre(observations, image_width, cfg, first_centroid_px, support)
    members = sorted(set(_chain_from(observations, first, 1, cfg, support))
                     | set(_chain_from(observations, first, -1, cfg, support)))
    chained = np.zeros(len(observations), dtype=bool)
    chained[members] = True
    members = np.array(members)
    along, across = observations.along[members], observations.across[members]
    local_median = np.empty(len(members))
    for k in range(len(members)):
        near = np.abs(along - along[k]) <= cfg.outlier_window
        local_median[k] = np.median(across[near])
    outlying = np.abs(across - local_median) > cfg.outlier_distance
    outliers = np.zeros(len(observations), dtype=bool)
    outliers[members[outlying]] = True
    kept = members[~outlying]
    if len(kept) < 2:
        raise PlanningError(f"only {len(kept)} ultrasound frame(s) show the vein on one centre "
                            "line")
    gaps, lost = find_gaps(np.sort(observations.along[kept]), sweep_length, cfg.max_gap)
    return Centreline(observations.subset(kept), first, chained, outliers, gaps, lost)


def chain_centroids(observations: Observations, image_width: int, sweep_length: float,
                    settings: FineSettings | None = None,
                    first_centroid_px: tuple[float, float] | None = None,
                    path_name: str = "coarse path") -> Centreline:
    """trace_centroids, with the first lost stretch a PlanningError naming it (along the swept
    `path_name`)."""
    cfg = settings or FineSettings()
    centreline = trace_centroids(observations, image_width, sweep_length, cfg, first_centroid_px)
    if centreline.lost:
        raise PlanningError(lost_message(*centreline.lost[0], sweep_length, cfg.max_gap,
                                         path_name))
    return centreline


def lost_message(lo: float, hi: float, sweep_length: float, max_gap: float,
                 path_name: str = "coarse path") -> str:
    return (f"the vein is lost over {(hi - lo) * 1e3:.1f} mm of the sweep, from {lo * 1e3:.1f} "
            f"to {hi * 1e3:.1f} mm along the {path_name} (s = {lo / sweep_length:.3f}–"
            f"{hi / sweep_length:.3f}); at most {max_gap * 1e3:g} mm are bridged")


def find_gaps(along: np.ndarray, sweep_length: float, max_gap: float,
              ) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """(bridged, lost): the stretches (from, to) without the vein up to max_gap long, and the
    longer ones (also before the first and after the last detection), of sorted `along`."""
    edges = np.concatenate([[0.0], along, [sweep_length]])
    bridged, lost = [], []
    for lo, hi in itertools.pairwise(edges):
        if hi - lo > max_gap:
            lost.append((float(lo), float(hi)))
        elif hi - lo > 2.0 * np.median(np.diff(along)) and lo > 0.0 and hi < sweep_length:
            bridged.append((float(lo), float(hi)))
    return bridged, lost


def check_gaps(along: np.ndarray, sweep_length: float, max_gap: float) -> list[tuple[float, float]]:
    """find_gaps' bridged stretches; PlanningError naming the first lost one."""
    bridged, lost = find_gaps(along, sweep_length, max_gap)
    if lost:
        raise PlanningError(lost_message(*lost[0], sweep_length, max_gap))
    return bridged


def largest_offset(centreline: Centreline, geometry: _core.UltrasoundGeometry) -> float:
    """m: the largest |y_P| of the chained centres in their own images (the lateral distance from
    the image's vertical centre line)."""
    px = centreline.observations.centroid_px
    return float(np.abs(geometry.pixel_to_probe(px[:, 0], px[:, 1])[:, 1]).max())


def recentred_centres(centreline: Centreline, path: _core.PathModel,
                      spacing: float) -> np.ndarray:
    """Step 5: the vein centres (K×3, B, every `spacing` m along `path`, the swept path) that the
    chain gives: its across offset and its height above the path interpolated linearly between
    chained centres and held beyond the first and the last."""
    obs = centreline.observations
    order = np.argsort(obs.along, kind="stable")
    along = obs.along[order]
    s = np.linspace(0.0, 1.0, max(2, int(np.ceil(path.path_length / spacing)) + 1))
    foot = np.asarray(path.position(s)).reshape(-1, 3)
    tangent = np.asarray(path.position_ds(s)).reshape(-1, 3)
    across_direction = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    across_direction /= np.maximum(np.linalg.norm(across_direction, axis=1), 1e-12)[:, None]
    observed_foot = np.asarray(path.position(along / path.path_length)).reshape(-1, 3)
    height = obs.centroid_b[order, 2] - observed_foot[:, 2]
    at = s * path.path_length
    across = np.interp(at, along, obs.across[order])
    return np.column_stack([foot[:, :2] + across[:, None] * across_direction,
                            foot[:, 2] + np.interp(at, along, height)])


class ArmSurface:
    """The arm point cloud (B) as a surface: height at an xy and outward normal at a point."""

    def __init__(self, cloud: np.ndarray, normals: np.ndarray, settings: FineSettings) -> None:
        self.cloud = np.asarray(cloud, dtype=float)
        self.normals = np.asarray(normals, dtype=float)
        self.settings = settings
        self._plan_tree = cKDTree(self.cloud[:, :2])

    def height(self, xy: np.ndarray) -> np.ndarray:
        """Mean z of the cloud points within height_radius of each xy (Eq. 10's vertical
        projection); PlanningError where the cloud has no point that close."""
        heights = np.empty(len(xy))
        for k, neighbours in enumerate(self._plan_tree.query_ball_point(xy, self.settings.height_radius)):
            if not neighbours:
                raise PlanningError(f"the vein centre at x = {xy[k, 0]:.4f}, y = {xy[k, 1]:.4f} m "
                                    "is not under the arm's point cloud")
            heights[k] = self.cloud[neighbours, 2].mean()
        return heights

    def normal(self, points: np.ndarray) -> np.ndarray:
        return mean_normals(self.cloud, self.normals, points, self.settings.normal_radius)


def tilt_scaled(axes: np.ndarray, scale: float) -> np.ndarray:
    """Unit probe axes (K×3, into the skin) turned in their vertical plane so that their tilt
    from straight down (−z_B) is `scale` times theirs."""
    tilt = np.arccos(np.clip(-axes[:, 2], -1.0, 1.0))
    horizontal = axes[:, :2]
    length = np.linalg.norm(horizontal, axis=1)
    direction = np.where(length[:, None] > 1e-12, horizontal / np.maximum(length, 1e-12)[:, None],
                         0.0)
    scaled = scale * tilt
    return np.column_stack([direction * np.sin(scaled)[:, None], -np.cos(scaled)])


def project_to_surface(centres: np.ndarray, surface: ArmSurface,
                       tilt_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(skin points K×3, probe axes K×3) of vein centres K×3 (step 4): the probe axis is −normal
    with its tilt from vertical scaled by `tilt_scale` (1: perpendicular to the skin; less when
    the controller cannot reach the path so), and with normal_line the skin point lies on the
    line through the vein centre along that axis."""
    cfg = surface.settings
    xy = centres[:, :2].copy()
    points = np.column_stack([xy, surface.height(xy)])
    axes = tilt_scaled(-surface.normal(points), tilt_scale)
    for _ in range(cfg.projection_iterations if cfg.normal_line else 0):
        depth = (centres[:, 2] - points[:, 2]) / axes[:, 2]
        moved = centres[:, :2] - depth[:, None] * axes[:, :2]
        step = np.linalg.norm(moved - points[:, :2], axis=1).max()
        points = np.column_stack([moved, surface.height(moved)])
        axes = tilt_scaled(-surface.normal(points), tilt_scale)
        if step < cfg.projection_tolerance:
            break
    return points, axes
