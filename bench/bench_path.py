"""Path model benchmark: `python bench/bench_path.py --json OUT` (same as `robdvt bench path`)."""

import argparse
import sys

from robdvt.path.bench import run_benchmark


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--json", required=True, help="JSON to write")
    parser.add_argument("--seeds", type=int, default=10, help="noise realisations per path")
    args = parser.parse_args()
    run_benchmark(args.json, seeds=args.seeds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
