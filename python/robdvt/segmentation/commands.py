"""`robdvt seg train|eval|serve`.

    robdvt seg train --out models/segmentation/unet.pt [--epochs E] [--train-n N] ...
        trains the UNet on randomised simulator frames (robdvt.segmentation.train); writes the
        checkpoint and OUT.json (command, seeds, data sizes, metrics)
    robdvt seg eval --phantom P --n N --json OUT [--random-phantoms K] [--seed S]
        segments N frames of P along its oracle path at a spread of forces (or N frames of each
        of K benchmark phantoms from seed S, with their variants, compression ramps and
        out-of-view frames): per vein dice and detection, artery/vein confusion, coupling,
        infer_ms_p50/p99 (robdvt.segmentation.evaluate)
    robdvt seg serve [--lcm-url URL] [--duration S] [--rate K]
        US_FRAME → VESSEL_OBS on the newest frame, dropping stale ones (robdvt.segmentation.serve);
        runs in a private network namespace (as every robdvt command that speaks LCM)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from robdvt.runtime.arguments import input_file, integer_in, number_in, output_file
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT
from robdvt.segmentation.settings import DEFAULT_CACHE, TrainSettings

SHIPPED_MODEL = REPO_ROOT / "models" / "segmentation" / "unet.pt"
PREDECESSOR = REPO_ROOT / "models" / "segmentation" / "unet_v2.pt"  # the model before (one vein class)
BACKENDS = ("onnxruntime", "torch")  # robdvt.segmentation.segmenter.BACKENDS (torch-free here)
EVAL_KEYS = ("veins", "closed", "false_veins_per_frame", "confusion", "coupling", "infer_ms_p50",
             "infer_ms_p99")


def _train(args: argparse.Namespace) -> int:
    from robdvt.segmentation.train import train

    defaults = TrainSettings()
    settings = TrainSettings(**{key: getattr(args, key) for key in vars(defaults)})
    metadata = train(settings, args.out, args.cache)
    veins = metadata["validation"]["veins"]
    print(f"seg train: wrote {args.out} ({metadata['checkpoint_bytes'] / 1e6:.2f} MB, "
          f"{metadata['model']['parameters']} parameters) and {args.out.with_suffix('.json')}; "
          f"validation vein dice {veins['dice']:.4f}, detection {veins['detection_rate']:.3f}, "
          f"false veins {metadata['validation']['false_veins_per_frame']:.3f} per frame; "
          f"{metadata['wall_time_s']['total'] / 60:.1f} min")
    return 0


def _eval(args: argparse.Namespace) -> int:
    from robdvt.segmentation.evaluate import run_eval, write_report

    report = run_eval(args.model, args.phantom, args.n, args.seed, args.random_phantoms,
                      args.threads, picture=args.picture, backend=args.backend)
    write_report(report, args.json)
    print(json.dumps({key: report[key] for key in EVAL_KEYS}))
    print(f"seg eval: wrote {args.json}" + (f" and {args.picture}" if args.picture else ""))
    return 0


def _serve(args: argparse.Namespace) -> int:
    from robdvt.runtime.netns import enter_network
    from robdvt.segmentation.serve import serve

    if not args.model.is_file():
        raise FileNotFoundError(f"{args.model}: segmentation checkpoint not found")
    enter_network(owns_run=False, lcm_url=args.lcm_url)
    serve(args.model, args.lcm_url, args.duration, args.max_frames, args.threads,
          progress=not args.quiet, rate=args.rate, backend=args.backend)
    return 0


def _yes_no(text: str) -> bool:
    if text not in ("yes", "no"):
        raise argparse.ArgumentTypeError(f"expected yes or no, got {text!r}")
    return text == "yes"


def register(commands: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("seg", help="vein segmentation: train, evaluate, serve over LCM")
    seg = parser.add_subparsers(dest="seg_command", required=True, metavar="SEG_COMMAND")
    defaults = TrainSettings()

    train = seg.add_parser("train", help="train the vein UNet on randomised simulator frames")
    train.add_argument("--out", type=output_file, required=True, help="checkpoint to write (.pt)")
    train.add_argument("--cache", type=Path, default=DEFAULT_CACHE,
                       help="where the generated datasets are kept")
    for key, value in vars(defaults).items():
        kind = _yes_no if isinstance(value, bool) else type(value)
        shown = ("yes" if value else "no") if isinstance(value, bool) else value
        train.add_argument(f"--{key.replace('_', '-')}", dest=key, type=kind, default=value,
                           help=f"default {shown}")
    train.set_defaults(run=_train)

    evaluate = seg.add_parser("eval", help="accuracy and speed on frames of known truth")
    evaluate.add_argument("--model", type=Path, default=SHIPPED_MODEL)
    evaluate.add_argument("--phantom", type=Path, default=DEFAULT_PHANTOM)
    evaluate.add_argument("--n", type=integer_in(1, 10**6), required=True, help="frames (per phantom)")
    evaluate.add_argument("--json", type=output_file, required=True, help="report to write")
    evaluate.add_argument("--random-phantoms", type=integer_in(0, 10**4), default=0,
                          help="evaluate on this many benchmark phantoms (robdvt phantom random "
                               "--seed S, S+1, ...) instead of --phantom")
    evaluate.add_argument("--seed", type=integer_in(0, 2**62), default=1000,
                          help="seed of the placements (and the first benchmark phantom)")
    evaluate.add_argument("--threads", type=integer_in(1, 64), default=1,
                          help="inference threads")
    evaluate.add_argument("--backend", choices=BACKENDS, default=BACKENDS[0])
    evaluate.add_argument("--picture", type=Path,
                          help="PNG of a few frames: image | ground truth | segmentation")
    evaluate.set_defaults(run=_eval)

    serve = seg.add_parser("serve", help="segment US_FRAME traffic, publish VESSEL_OBS")
    serve.add_argument("--model", type=input_file, default=SHIPPED_MODEL)
    serve.add_argument("--lcm-url", default=None, help="LCM provider URL (default: LCM's)")
    serve.add_argument("--duration", type=number_in(0.0, 1e6, low_open=True, unit="s"),
                       help="stop after this many seconds")
    serve.add_argument("--max-frames", type=integer_in(1, 10**9),
                       help="stop after this many processed frames")
    serve.add_argument("--threads", type=integer_in(1, 64), default=1,
                       help="inference threads")
    serve.add_argument("--rate", type=int, default=1, metavar="K",
                       help="segment only frames whose index is a multiple of K (default 1)")
    serve.add_argument("--backend", choices=BACKENDS, default=BACKENDS[0])
    serve.add_argument("--quiet", action="store_true", help="no progress bar")
    serve.set_defaults(run=_serve)
