"""`robdvt sim ...` and `robdvt phantom ...`: the simulated world from the command line.

    robdvt phantom path --phantom P --out MODEL.json
        the oracle path above the true vein (benchmarks and tests only; robdvt.sim.oracle)
    robdvt phantom random --seed N --out FILE [--variants LIST]
        the exam benchmark's N-th phantom (robdvt.sim.randomize.bench_phantom), its variants drawn
        as the benchmark draws them or exactly LIST (comma-separated, or none)
    robdvt phantom truth --phantom P --report report.json --json OUT
        for every site and vein of an exam's report, the ground truth on P (robdvt.sim.truth)

    robdvt sim probe --phantom P --s S --force F --out DIR [--lateral M]
        probe over the oracle path at s with contact force F (quasi-static): us.png, mask.png,
        metrics.json (lumen_area_mm2, centroid_px, centroid_b, ...)
    robdvt sim snapshot --phantom P --out DIR
        wrist camera from the survey pose: rgb.png, depth.png (colour-mapped), metrics.json
    robdvt sim us-dataset --phantom P --n N --out DIR [--randomize] [--seed K]
        segmentation training data (robdvt.sim.dataset)
    robdvt sim pictures --phantom P --out DIR
        the pictures of docs/images: arm RGB and depth, B-mode beside its mask at rest and compressed,
        healthy and thrombosed
    robdvt sim operator --scenario FILE.yaml [--phantom P | --path MODEL.json] [--seed K]
        the simulated clinician on the probe handle and the foot pedal, while the controller is
        in INTERACT (robdvt.sim.operator_lcm)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from robdvt import _core
from robdvt.runtime.arguments import output_directory, output_file
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT
from robdvt.sim.dataset import geometry_record, write_dataset
from robdvt.sim.images import depth_colour, write_grey, write_mask, write_rgb

URDF = REPO_ROOT / "models" / "panda" / "panda.urdf"


def _phantom(path: Path) -> _core.Phantom:
    if not Path(path).is_file():
        raise FileNotFoundError(f"{path}: phantom spec not found")
    return _core.Phantom.from_file(str(path))


def run_probe(phantom_path: Path, s: float, force: float, out: Path, lateral: float = 0.0) -> dict:
    """One quasi-static B-mode frame over the oracle path; writes us.png, mask.png, metrics.json."""
    if not 0.0 <= s <= 1.0:
        raise ValueError(f"--s: normalised arc length must be in [0, 1], got {s:g}")
    if not 0.0 <= force <= 15.0:
        raise ValueError(f"--force: contact force must be in [0, 15] N (the system's limit), got {force:g}")
    simulator = _core.UltrasoundSimulator(_phantom(phantom_path))
    position, quaternion = simulator.place_on_oracle_path(s, force, lateral)
    frame = simulator.simulate(position, quaternion)
    out.mkdir(parents=True, exist_ok=True)
    write_grey(out / "us.png", frame["image"])
    write_mask(out / "mask.png", frame["mask"])
    vein, artery = frame["vein"], frame["artery"]
    has_lumen = frame["mask_pixels"] > 0
    metrics = {
        "phantom": str(phantom_path),
        "s": s,
        "force_n": force,
        "lateral_m": lateral,
        "contact_force_n": frame["contact_force"],
        "in_contact": frame["in_contact"],
        "probe_position": position.tolist(),
        "probe_quaternion_wxyz": quaternion.tolist(),
        "lumen_area_mm2": frame["mask_area"] * 1e6,
        "centroid_px": frame["mask_centroid_px"].tolist() if has_lumen else None,
        "centroid_b": frame["mask_centroid_b"].tolist() if has_lumen else None,
        "vein": {
            "visible": vein["visible"],
            "thrombosed": vein["thrombosed"],
            "residual_open": vein["residual_open"],
            "t": vein["t"],
            "collapse": vein["collapse"],
            "pressure_ratio": vein["pressure_ratio"],
            "area_mm2": vein["area"] * 1e6,
            "rest_area_mm2": vein["rest_area"] * 1e6,
            "area_ratio": vein["area"] / vein["rest_area"] if vein["rest_area"] > 0 else None,
            "center_px": vein["center_px"].tolist(),
            "center_b": vein["center_b"].tolist(),
            "rest_center_b": vein["rest_center_b"].tolist(),
        },
        "artery": {"visible": artery["visible"], "area_mm2": artery["area"] * 1e6,
                   "center_px": artery["center_px"].tolist()},
        "geometry": geometry_record(simulator.geometry),
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics


def capture_survey(phantom: _core.Phantom, height: float = 0.42) -> tuple[np.ndarray, dict, float]:
    """(q, RgbdCamera.capture dict, depth noise σ) of the wrist camera at the survey pose."""
    q = _core.camera_survey_configuration(phantom, str(URDF), height)
    camera = _core.RgbdCamera(phantom)
    return q, camera.capture(q), camera.depth_noise


def run_snapshot(phantom_path: Path, out: Path, height: float = 0.42) -> dict:
    """The wrist camera from the survey pose; writes rgb.png, depth.png, metrics.json."""
    q, frame, depth_noise = capture_survey(_phantom(phantom_path), height)
    out.mkdir(parents=True, exist_ok=True)
    write_rgb(out / "rgb.png", frame["rgb"])
    write_rgb(out / "depth.png", depth_colour(frame["depth"]))
    depth = frame["depth"]
    valid = depth > 0
    metrics = {
        "phantom": str(phantom_path),
        "q": np.asarray(q).tolist(),
        "intrinsics": frame["intrinsics"],
        "T_B_C_calibrated": frame["T_B_C"].tolist(),
        "T_B_C_true": frame["T_B_C_true"].tolist(),
        "depth_unit_m": frame["depth_unit"],
        "depth_noise_m": depth_noise,
        "depth_range_m": [float(depth[valid].min()), float(depth[valid].max())] if valid.any() else None,
        "valid_depth_fraction": float(valid.mean()),
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics


# (file stem, s on the oracle path, force N): healthy at s = 0.3, inside the default phantom's
# thrombus (t ∈ [0.55, 0.70]) at s = 0.7.
PICTURES = [("us_healthy_rest", 0.3, 0.5), ("us_healthy_compressed", 0.3, 3.5),
            ("us_thrombus_rest", 0.7, 0.5), ("us_thrombus_compressed", 0.7, 10.0)]


def run_pictures(phantom_path: Path, out: Path) -> list[Path]:
    """Arm RGB/depth from the survey pose and B-mode | mask pairs (PICTURES) as PNGs."""
    from PIL import Image

    out.mkdir(parents=True, exist_ok=True)
    phantom = _phantom(phantom_path)
    _, frame, _ = capture_survey(phantom)
    write_rgb(out / "arm_rgb.png", frame["rgb"])
    write_rgb(out / "arm_depth.png", depth_colour(frame["depth"]))
    written = [out / "arm_rgb.png", out / "arm_depth.png"]
    simulator = _core.UltrasoundSimulator(phantom)
    for stem, s, force in PICTURES:
        frame = simulator.simulate(*simulator.place_on_oracle_path(s, force))
        separator = np.full((frame["image"].shape[0], 4), 128, dtype=np.uint8)
        pair = np.hstack([frame["image"], separator, frame["mask"] * 255])
        target = out / f"{stem}.png"
        Image.fromarray(pair, mode="L").save(target)
        written.append(target)
    return written


def _pictures(args: argparse.Namespace) -> int:
    for path in run_pictures(args.phantom, args.out):
        print(f"sim pictures: wrote {path}")
    return 0


def _probe(args: argparse.Namespace) -> int:
    metrics = run_probe(args.phantom, args.s, args.force, args.out, args.lateral)
    print(json.dumps({key: metrics[key] for key in ("lumen_area_mm2", "centroid_px", "centroid_b")}))
    print(f"sim probe: wrote {args.out}/us.png, mask.png, metrics.json")
    return 0


def _snapshot(args: argparse.Namespace) -> int:
    run_snapshot(args.phantom, args.out, args.height)
    print(f"sim snapshot: wrote {args.out}/rgb.png, depth.png, metrics.json")
    return 0


def _dataset(args: argparse.Namespace) -> int:
    summary = write_dataset(args.phantom, args.n, args.out, args.randomize, args.seed)
    print(f"sim us-dataset: {summary['count']} samples ({summary['vein_visible']} with the vein "
          f"in view, {summary['empty_masks']} empty masks) in {args.out}")
    return 0


def _operator(args: argparse.Namespace) -> int:
    from robdvt.sim.operator_lcm import run_command

    return run_command(args)


def _oracle_path(args: argparse.Namespace) -> int:
    from robdvt.sim.oracle import run_command

    return run_command(args)


def register(commands: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
    phantom = commands.add_parser("phantom", help="ground truth of a phantom (benchmarks, tests)")
    actions = phantom.add_subparsers(dest="phantom_command", required=True, metavar="ACTION")
    add_phantom_actions(actions)
    parser = actions.add_parser("path", help="fit the oracle path above the true vein")
    parser.add_argument("--phantom", type=Path, default=DEFAULT_PHANTOM)
    parser.add_argument("--out", type=output_file, required=True, help="model JSON to write")
    parser.set_defaults(run=_oracle_path)

    parser = commands.add_parser("sim", help="simulated sensors: US frames, RGBD snapshots, datasets")
    sim = parser.add_subparsers(dest="sim_command", required=True, metavar="SIM_COMMAND")

    probe = sim.add_parser("probe", help="B-mode frame over the oracle path at s with force F")
    probe.add_argument("--phantom", type=Path, default=DEFAULT_PHANTOM)
    probe.add_argument("--s", type=float, required=True, help="normalised arc length on the oracle path")
    probe.add_argument("--force", type=float, required=True, help="contact force, N")
    probe.add_argument("--lateral", type=float, default=0.0,
                       help="move the probe this far along y_P over the skin, m (vein off-centre)")
    probe.add_argument("--out", type=output_directory, default=Path("out/sim/probe"))
    probe.set_defaults(run=_probe)

    snapshot = sim.add_parser("snapshot", help="RGB and depth of the arm from the camera survey pose")
    snapshot.add_argument("--phantom", type=Path, default=DEFAULT_PHANTOM)
    snapshot.add_argument("--height", type=float, default=0.42, help="camera above the arm, m")
    snapshot.add_argument("--out", type=output_directory, default=Path("out/sim/snapshot"))
    snapshot.set_defaults(run=_snapshot)

    dataset = sim.add_parser("us-dataset", help="B-mode images and vein masks for segmentation")
    dataset.add_argument("--phantom", type=Path, default=DEFAULT_PHANTOM)
    dataset.add_argument("--n", type=int, required=True, help="number of samples")
    dataset.add_argument("--out", type=output_directory, required=True)
    dataset.add_argument("--randomize", action="store_true",
                         help="draw phantom geometry, depths, radii, stiffness and US appearance "
                              "from robdvt.sim.randomize's documented ranges")
    dataset.add_argument("--seed", type=int, default=0, help="seed of the sampling")
    dataset.set_defaults(run=_dataset)

    pictures = sim.add_parser("pictures", help="the pictures of docs/images of the simulated sensors")
    pictures.add_argument("--phantom", type=Path, default=DEFAULT_PHANTOM)
    pictures.add_argument("--out", type=output_directory, default=Path("docs/images"))
    pictures.set_defaults(run=_pictures)

    operator = sim.add_parser("operator", help="the simulated clinician: hand on the probe handle, "
                                               "foot pedal (while the controller is in INTERACT)")
    operator.add_argument("--scenario", type=Path, required=True,
                          help="scenario YAML (scenarios/paper-phri.yaml)")
    operator.add_argument("--phantom", type=Path, default=DEFAULT_PHANTOM,
                          help="the phantom whose oracle path the clinician follows")
    operator.add_argument("--path", type=Path, help="path model JSON instead of the oracle path")
    operator.add_argument("--seed", type=int, default=0, help="run seed, added to the scenario's")
    operator.add_argument("--lcm-url", default=None, help="LCM provider URL (default: LCM's)")
    operator.add_argument("--timeout", type=float, default=600.0, help="wall-clock seconds")
    operator.add_argument("--log", type=output_file, help="write the clinician's phases (JSON) here")
    operator.set_defaults(run=_operator)


# ---------------------------------------------------------------- robdvt phantom random | truth
def parse_variants(text: str) -> tuple[str, ...]:
    """--variants: comma-separated names of robdvt.sim.randomize.VARIANTS, or none."""
    from robdvt.sim import randomize

    if text.strip() == "none":
        return ()
    names = tuple(name.strip() for name in text.split(",") if name.strip())
    if not names:
        raise argparse.ArgumentTypeError("expected variant names separated by commas, or none")
    try:
        return randomize.check_variants(names)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _phantom_random(args: argparse.Namespace) -> int:
    from robdvt.sim import randomize

    phantom, spec, _ = randomize.bench_phantom(args.seed, args.variants)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    variants = randomize.variants_of(spec)
    header = (f"# robdvt phantom random --seed {args.seed}"
              + (f" --variants {','.join(args.variants) or 'none'}" if args.variants is not None else "")
              + f"\n# variants: {', '.join(variants) or 'none'}\n")
    args.out.write_text(header + phantom.to_yaml())
    print(f"robdvt phantom random: wrote {args.out}: {phantom.name} "
          f"({phantom.vein_count} veins, {len(spec['thrombi'])} thrombi; variants: "
          f"{', '.join(variants) or 'none'})")
    return 0


def _phantom_truth(args: argparse.Namespace) -> int:
    from robdvt.sim.truth import write_truth

    truth = write_truth(args.phantom, args.report, args.json)
    veins = sum(len(site["veins"]) for site in truth["sites"])
    thrombosed = sum(v["thrombosed"] for site in truth["sites"] for v in site["veins"])
    print(f"robdvt phantom truth: wrote {args.json}: {len(truth['sites'])} sites, {veins} veins in "
          f"view ({thrombosed} thrombosed, {truth['missed_veins']} not reported), the artery "
          f"reported as a vein {truth['artery_reported_as_vein']} times, "
          f"{truth['false_veins']} false veins")
    return 0


def add_phantom_actions(actions: argparse._SubParsersAction) -> None:
    """`robdvt phantom random` and `robdvt phantom truth` (beside `robdvt phantom path`)."""
    from robdvt.runtime.arguments import input_file, integer_in, output_file

    parser = actions.add_parser(
        "random", help="draw a phantom from the benchmarks' generator (robdvt.sim.randomize)")
    parser.add_argument("--seed", type=integer_in(0, 2**62), required=True,
                        help="the phantom's number in the benchmarks' stream")
    parser.add_argument("--out", type=output_file, required=True, help="phantom YAML to write")
    parser.add_argument("--variants", type=parse_variants, default=None, metavar="LIST",
                        help="comma-separated variants (paired, merge, tortuous, deep, partial, "
                             "coupling, presets) or none; default: drawn as the benchmarks draw "
                             "them, each with probability 1/2")
    parser.set_defaults(run=_phantom_random)
    parser = actions.add_parser(
        "truth", help="ground truth of every site and vein of an exam's report on its phantom")
    parser.add_argument("--phantom", type=input_file, required=True, help="the phantom examined")
    parser.add_argument("--report", type=input_file, required=True, help="the exam's report.json")
    parser.add_argument("--json", type=output_file, required=True, help="truth JSON to write")
    parser.set_defaults(run=_phantom_truth)
