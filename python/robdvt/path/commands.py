"""`robdvt path fit|eval`."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from robdvt import _core
from robdvt.geometry import quaternion_conjugate, quaternion_multiply
from robdvt.path.fit import PathFit, fit_path_samples
from robdvt.path.io import load_model, read_waypoints_csv, save_model, write_evaluation_csv
from robdvt.runtime.arguments import input_file, integer_in, output_file, refuse_overwrite


def register(commands: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
    path = commands.add_parser("path", help="fit and evaluate the 6D scan path model")
    sub = path.add_subparsers(dest="path_command", required=True, metavar="SUBCOMMAND")

    fit = sub.add_parser("fit", help="fit a path model to waypoints (CSV x,y,z,ax,ay,az in B)")
    fit.add_argument("--in", dest="waypoints", required=True, type=input_file,
                     help="waypoint CSV")
    fit.add_argument("--out", required=True, type=output_file, help="model JSON to write")
    fit.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    fit.add_argument("--plot", type=output_file, help="PNG of the fit")
    fit.add_argument("--source", default="coarse", help="source tag stored in the model")
    fit.add_argument(
        "--id", dest="model_id", type=int, default=0, help="model id stored in the model"
    )
    _add_workspace_argument(fit)
    fit.set_defaults(run=run_fit)

    evaluate = sub.add_parser("eval", help="sample a model at evenly spaced s into a CSV")
    evaluate.add_argument("--model", required=True, type=input_file, help="model JSON")
    evaluate.add_argument("--n", type=integer_in(2, 1_000_000), default=1000,
                          help="number of samples")
    evaluate.add_argument(
        "--csv", required=True, type=output_file, help="CSV to write: s,x,y,z,qw,qx,qy,qz"
    )
    _add_workspace_argument(evaluate)
    evaluate.set_defaults(run=run_eval)



def _add_workspace_argument(parser: argparse.ArgumentParser) -> None:
    default = _core.WorkspaceBox()
    text = ",".join(f"{v:g}" for v in (*default.min, *default.max))
    parser.add_argument(
        "--workspace",
        type=_workspace,
        default=default,
        help=f"box the path must stay in, m: xmin,ymin,zmin,xmax,ymax,zmax (default {text})",
    )


def _workspace(text: str) -> _core.WorkspaceBox:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}': expected 6 comma-separated numbers") from None
    if len(values) != 6 or not all(lo < hi for lo, hi in zip(values[:3], values[3:])):
        raise argparse.ArgumentTypeError(
            f"'{text}': expected xmin,ymin,zmin,xmax,ymax,zmax with min < max"
        )
    return _core.WorkspaceBox(values[:3], values[3:])


def run_fit(args: argparse.Namespace) -> int:
    refuse_overwrite(args.out, args.overwrite, "--out")
    points, axes = read_waypoints_csv(args.waypoints, args.workspace)
    try:
        fit = fit_path_samples(
            points, axes, source=args.source, model_id=args.model_id, workspace=args.workspace
        )
    except ValueError as error:
        raise ValueError(f"{args.waypoints}: {error}") from error
    reason = _core.validate_path_model(fit.model.data(), args.workspace)
    if reason is not None:
        raise ValueError(f"{args.waypoints}: the fitted model is rejected: {reason}")
    save_model(fit.model, args.out)
    position_residual, angle_residual = fit_residuals(fit)
    print(
        f"{args.out}: {len(fit.s)} waypoints, s_N = {fit.model.path_length:.4f} m, "
        f"max residual {1e3 * position_residual.max():.3f} mm / {np.degrees(angle_residual.max()):.3f}°"
    )
    if args.plot:
        plot_fit(fit, args.plot)
        print(f"{args.plot}: written")
    return 0


def run_eval(args: argparse.Namespace) -> int:
    model = load_model(args.model, args.workspace)
    write_evaluation_csv(args.csv, model, args.n)
    print(f"{args.csv}: {args.n} samples of {args.model} (s_N = {model.path_length:.4f} m)")
    return 0


def fit_residuals(fit: PathFit) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and orientation (rad) residuals of the model at its samples."""
    position = np.linalg.norm(fit.model.position(fit.s) - fit.points, axis=1)
    relative = quaternion_multiply(
        fit.model.orientation(fit.s), quaternion_conjugate(fit.quaternions)
    )
    angle = 2.0 * np.arctan2(np.linalg.norm(relative[:, 1:], axis=1), np.abs(relative[:, 0]))
    return position, angle


def plot_fit(fit: PathFit, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = np.linspace(0.0, 1.0, 1001)
    curve = fit.model.position(s)
    position_residual, angle_residual = fit_residuals(fit)
    figure, axes = plt.subplots(2, 2, figsize=(11, 8))
    top = axes[0, 0]
    top.plot(
        fit.points[:, 0],
        fit.points[:, 1],
        ".",
        markersize=2,
        color="0.6",
        label="resampled waypoints",
    )
    top.plot(curve[:, 0], curve[:, 1], color="C0", label="F_p(s)")
    top.set(xlabel="x (m)", ylabel="y (m)", title=f"top view, s_N = {fit.model.path_length:.4f} m")
    top.axis("equal")
    top.legend()
    quaternion = axes[0, 1]
    fitted = fit.model.orientation(s)
    for k, name in enumerate("wxyz"):
        quaternion.plot(fit.s, fit.quaternions[:, k], "--", color=f"C{k}", linewidth=0.8)
        quaternion.plot(s, fitted[:, k], color=f"C{k}", label=f"q{name}")
    quaternion.set(xlabel="s", title="F_Q(s) (solid) and the waypoint frames (dashed)")
    quaternion.legend()
    axes[1, 0].plot(fit.s, 1e3 * position_residual)
    axes[1, 0].set(xlabel="s", ylabel="mm", title="position residual at the samples")
    axes[1, 1].plot(fit.s, np.degrees(angle_residual))
    axes[1, 1].set(xlabel="s", ylabel="deg", title="orientation residual at the samples")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
