"""Larger blind selftest of the sim-to-real diagnosis: prints the README figures.

Usage: nice -n 10 python benchmarks/bench_gap_selftest.py [--trials 32] [--seed 1]
"""

import argparse
import json
import time

from twin.gap.selftest import selftest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--trials", type=int, default=32)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    start = time.perf_counter()
    result = selftest(args.trials, args.seed)
    result["wall_s"] = time.perf_counter() - start
    rows = result.pop("rows")
    print(json.dumps(result, indent=1))
    for r in rows:
        print(f"{r['hidden']:32s} -> {r['diagnosed']:32s} error {r.get('parameter_error')} "
              f"held-out reduction {r['heldout_gap_reduction']}")


if __name__ == "__main__":
    main()
