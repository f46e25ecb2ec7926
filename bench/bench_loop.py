"""Controller loop benchmark: `python bench/bench_loop.py --json OUT` (same as `robdvt bench loop`)."""

import sys

from robdvt.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "loop", *sys.argv[1:]]))
