"""Path model benchmark: `python bench/bench_path.py --json OUT` (same as `robdvt bench path`)."""

import sys

from robdvt.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "path", *sys.argv[1:]]))
