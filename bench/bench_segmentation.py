"""Vein segmentation benchmark: `python bench/bench_segmentation.py --json OUT` (same as
`robdvt bench segmentation`): the shipped UNet on unseen random phantoms and the default one."""

import sys

from robdvt.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "segmentation", *sys.argv[1:]]))
