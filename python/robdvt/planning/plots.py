"""The planning pictures: coarse.png (the paper's Fig. 8a, steps 1–3), fine.png (steps 4–5) and
deviation.png (Fig. 8b)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robdvt import _core
from robdvt.planning.coarse import CoarsePlan
from robdvt.planning.fine import Centreline, Observations
from robdvt.runtime.sensors import RgbdFrame

CLOUD_POINTS_SHOWN = 6000


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _subsample(points: np.ndarray, count: int = CLOUD_POINTS_SHOWN) -> np.ndarray:
    step = max(1, len(points) // count)
    return points[::step]


def plot_coarse(frame: RgbdFrame, plan: CoarsePlan, model: _core.PathModel, path: Path) -> None:
    plt = _pyplot()
    figure = plt.figure(figsize=(13, 9))
    depth = figure.add_subplot(2, 2, 1)
    shown = depth.imshow(frame.depth * 1e3, cmap="viridis")
    depth.contour(plan.segmentation.mask, levels=[0.5], colors="w", linewidths=1.0)
    figure.colorbar(shown, ax=depth, fraction=0.035, label="depth along z_C (mm)")
    depth.set_title("① depth, arm mask (table plane removed, > 8 mm above it)", fontsize=9)
    rgb = figure.add_subplot(2, 2, 2)
    rgb.imshow(frame.rgb)
    rows, cols = np.nonzero(plan.skeleton)
    rgb.plot(cols, rows, ",", color="0.3")
    rgb.plot(plan.longest[:, 1], plan.longest[:, 0], color="C0", lw=1, label="skeleton, longest path")
    rgb.plot(plan.path_px[:, 1], plan.path_px[:, 0], color="C1", lw=2, label="cut between stickers")
    for sticker in (plan.start, plan.end):
        rgb.plot(sticker.centroid_px[1], sticker.centroid_px[0], "o", mfc="none", ms=12,
                 mec="k", mew=1.5)
    rgb.legend(loc="lower right", fontsize=8)
    rgb.set_title("② Lee skeleton, red (start) and green (end) stickers", fontsize=9)
    for axis in (depth, rgb):
        axis.set_xticks([])
        axis.set_yticks([])
    cloud = figure.add_subplot(2, 1, 2, projection="3d")
    points = _subsample(plan.segmentation.cloud)
    cloud.scatter(points[:, 0], points[:, 1], points[:, 2], s=0.3, c=points[:, 2], cmap="copper",
                  alpha=0.5)
    s = np.linspace(0.0, 1.0, 400)
    curve = np.asarray(model.position(s))
    cloud.plot(curve[:, 0], curve[:, 1], curve[:, 2] + 0.002, color="C1", lw=2, label="coarse path F_p(s)")
    arrows = np.linspace(0, len(plan.points) - 1, 25).astype(int)
    tails = plan.points[arrows] - 0.015 * plan.axes[arrows]
    cloud.quiver(tails[:, 0], tails[:, 1], tails[:, 2], *(0.015 * plan.axes[arrows]).T,
                 color="C0", lw=0.8, label="probe axis (−normal)")
    cloud.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    cloud.set_box_aspect((np.ptp(points[:, 0]), np.ptp(points[:, 1]), 2 * np.ptp(points[:, 2])))
    cloud.legend(fontsize=8)
    cloud.set_title(f"③ arm point cloud in B, coarse path ({model.path_length * 1e3:.0f} mm)",
                    fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def plot_fine(cloud: np.ndarray, coarse: _core.PathModel, fine: _core.PathModel,
              observations: Observations, centreline: Centreline, phantom: _core.Phantom,
              path: Path, swept: _core.PathModel | None = None) -> None:
    """Top view of the arm with the paths and the vein centres, and the centres across the path
    `swept` (default: the coarse path), on which the observations lie (the oracle path of the
    phantom, ground truth, dashed)."""
    swept = coarse if swept is None else swept
    name = "coarse path" if swept is coarse else "re-centred path"
    plt = _pyplot()
    figure, (top, across) = plt.subplots(2, 1, figsize=(11, 9), gridspec_kw={"height_ratios": [3, 2]})
    points = _subsample(cloud)
    top.scatter(points[:, 0], points[:, 1], s=0.4, c=points[:, 2], cmap="copper", alpha=0.4)
    s = np.linspace(0.0, 1.0, 500)
    oracle, _, _ = phantom.oracle_path(500)
    models = [(coarse, "coarse path", "C0"), (fine, "fine path", "C1")]
    if swept is not coarse:
        models.append((swept, "re-centred path (swept last)", "C4"))
    for model, label, colour in models:
        curve = np.asarray(model.position(s))
        top.plot(curve[:, 0], curve[:, 1], color=colour, lw=1.5, label=label)
    top.plot(oracle[:, 0], oracle[:, 1], "k--", lw=1, label="oracle (ground truth)")
    kept = centreline.observations
    rejected = ~centreline.chained | centreline.outliers
    top.plot(kept.centroid_b[:, 0], kept.centroid_b[:, 1], ".", ms=2, color="C2",
             label="vein centres (chained)")
    top.plot(observations.centroid_b[rejected, 0], observations.centroid_b[rejected, 1], "x",
             ms=4, color="C3", label="rejected detections")
    top.set(xlabel="x (m, B)", ylabel="y (m, B)", title="top view over the arm point cloud")
    top.axis("equal")
    top.legend(fontsize=8, loc="best")
    along_oracle = swept.closest_s(oracle) * swept.path_length
    across.plot(observations.along * 1e3, observations.across * 1e3, ".", ms=2, color="0.6",
                label="all detections")
    across.plot(kept.along * 1e3, kept.across * 1e3, ".", ms=2, color="C2", label="chained centres")
    fine_curve = np.asarray(fine.position(s))
    fine_obs = Observations.on_path(np.arange(len(s)), np.zeros((len(s), 2)), fine_curve, swept)
    across.plot(fine_obs.along * 1e3, fine_obs.across * 1e3, color="C1", lw=1.5, label="fine path")
    oracle_obs = Observations.on_path(np.arange(len(oracle)), np.zeros((len(oracle), 2)), oracle,
                                      swept)
    across.plot(along_oracle * 1e3, oracle_obs.across * 1e3, "k--", lw=1, label="oracle")
    across.axhline(0.0, color="C0" if swept is coarse else "C4", lw=1.5, label=name)
    across.set(xlabel=f"along the {name} (mm)", ylabel="across it, horizontal (mm)")
    across.legend(fontsize=8, ncol=3)
    for axis in (top, across):
        axis.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def plot_deviation(per_frame: dict, metrics: dict, path: Path) -> None:
    """Fig. 8b: the vein centroid's horizontal deviation from the image centre line per frame."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(10, 4.5))
    for name, colour in (("coarse", "C0"), ("fine", "C1")):
        frames = per_frame[name]
        index = np.arange(len(frames["truth_mm"]))
        stats = metrics["deviation"][name]
        label = f"{name} path" if stats["mean_mm"] is None else (
            f"{name} path: {stats['mean_mm']:.1f} ± {stats['std_mm']:.1f} mm, max {stats['max_mm']:.1f}")
        axis.plot(index, np.abs(frames["truth_mm"]), color=colour, lw=1.2, label=label)
        axis.plot(index, np.abs(frames["unet_mm"]), ".", ms=1.5, color=colour, alpha=0.5)
    axis.set(xlabel="US frame of the sweep", ylabel="|horizontal deviation| (mm)",
             title="vein centroid off the image's vertical centre line (line: ground-truth mask, "
                   "dots: UNet)")
    axis.grid(True, alpha=0.3)
    axis.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
