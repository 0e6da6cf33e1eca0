"""The ``twin gap`` subcommand: ``diagnose`` records against the twin, ``selftest`` blind."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from dem.errors import InputError


def add_gap_parser(sub) -> None:
    """Add ``gap diagnose`` and ``gap selftest`` to the ``twin`` subparsers `sub`."""
    from twin.gap.effect_library import LIBRARY

    p = sub.add_parser("gap", help="sim-to-real gap: diagnose records, or a blind selftest")
    gap = p.add_subparsers(dest="gap_command", required=True, metavar="ACTION")
    d = gap.add_parser("diagnose", help="where the twin disagrees with records, which effect "
                                        "explains it, how far the gap shrinks (docs/gap.md)")
    d.add_argument("records", nargs="+", type=Path, metavar="RECORD",
                   help="training record folders")
    d.add_argument("--holdout", nargs="+", type=Path, default=[], metavar="RECORD",
                   help="held-out record folders (not fitted; measure the shrink)")
    d.add_argument("--effects", nargs="*", choices=list(LIBRARY), metavar="EFFECT",
                   help=f"candidate effects (default all: {', '.join(LIBRARY)}); none given: "
                        "only where the gap lies (no fit; e.g. coupled study records, whose "
                        "fits run whole studies)")
    d.add_argument("--out", type=Path, required=True, help="report folder")
    s = gap.add_parser("selftest", help="blind trials on synthetic records with a hidden effect")
    s.add_argument("--trials", type=int, default=7, help="number of trials (default 7)")
    s.add_argument("--seed", type=int, default=0, help="seed of the trial draws")
    s.add_argument("--json", action="store_true", help="print a JSON object")


def run_gap(args: argparse.Namespace) -> int:
    """Run ``twin gap ACTION``; returns the exit status."""
    if args.gap_command == "diagnose":
        from twin.gap.diagnose import diagnose
        from twin.gap.records import load_records
        from twin.gap.report import write

        records = load_records(args.records)
        holdout = load_records(args.holdout)
        overlap = {r.name for r in records} & {r.name for r in holdout}
        if overlap:
            raise InputError("--holdout", f"records used for fitting and held out: "
                                          f"{', '.join(sorted(overlap))}")
        result = diagnose(records, holdout, args.effects)
        md = write(result, args.out)
        print(f"{result['verdict']}; report: {md}")
        return 0
    from twin.gap.selftest import selftest

    if args.trials < 1:
        raise InputError("--trials", f"need at least 1 trial, got {args.trials}")
    result = selftest(args.trials, args.seed)
    if args.json:
        print(json.dumps({k: v for k, v in result.items() if k != "rows"}, indent=1))
    else:
        for key, value in result.items():
            if key not in ("rows", "confusion"):
                print(f"{key:32s} {value}")
        for row in result["confusion"]:
            print(f"  hidden {row['hidden']:32s} -> {row['diagnosed']:32s} x{row['count']}")
    return 0
