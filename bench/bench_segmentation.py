"""Vein segmentation benchmark: `python bench/bench_segmentation.py --json OUT` (same as
`robdvt bench segmentation`): the shipped UNet against its predecessor (unet_v1.pt) and across
inference paths, in one run, on unseen random phantoms (oracle path, compression ramps, vein
out of view) and the default one (robdvt.bench.segmentation)."""

import sys

from robdvt.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "segmentation", *sys.argv[1:]]))
