"""``twin regress [--update]``: run the ci-size studies and compare their figures with a baseline.

The baseline (``regress/baseline.json``) holds, per figure (``<study>.<figure>``, percentages of
the sample or of the scoop's capacity), the value of seed 0, the seed-to-seed mean and standard
deviation σ over ``seeds`` seeds, and the tolerance ``max(4 σ, floor)``. The floor is the size
of two grains of the study's sample (2 · 100 / N_sample %): a percentage of a sample of tens of
grains moves in steps of one grain, so no tolerance finer than that is meaningful, and with only
a few seeds σ itself is uncertain by ~50 %, which the factor 4 covers.

``twin regress`` runs seed 0 of each ci study (deterministic: an unchanged code gives the
baseline values exactly) and exits 1 with a table of the figures that moved beyond their
tolerance. ``--update`` measures the scatter over ``--seeds`` seeds and rewrites the baseline;
it never happens without being asked.

Wiring into ``twin.cli`` (two lines): ``add_regress_parser(sub)`` in ``_parser`` and
``COMMANDS["regress"] = run_regress``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

from dem.errors import InputError
from twin import studies

BASELINE_FILE = Path(__file__).resolve().parents[1] / "regress" / "baseline.json"

SIGMA_FACTOR = 4.0
FLOOR_GRAINS = 2.0
EXIT_REGRESSION = 1


def add_regress_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``regress`` subcommand to the ``twin`` argument parser's `subparsers`."""
    p = subparsers.add_parser("regress", help="run the ci studies and compare with the baseline")
    p.add_argument("--update", action="store_true",
                   help="measure the seed scatter and rewrite the baseline (only when asked)")
    p.add_argument("--seeds", type=int, default=4, metavar="N",
                   help="seeds for the scatter of --update (default 4)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="runs of --update in parallel processes (default 1)")
    p.add_argument("--baseline", type=Path, default=BASELINE_FILE, help="baseline JSON file")
    p.add_argument("--only", action="append", default=[], metavar="STUDY",
                   help="run only this study (repeatable)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario field in every study (mutation checks)")
    return p


def run_regress(args) -> int:
    """``twin regress``: exit 0 if every figure is within tolerance, 1 otherwise."""
    names = _selected(args.only)
    if args.update:
        baseline = measure_baseline(names, args.seeds, args.overrides, args.jobs)
        args.baseline.parent.mkdir(parents=True, exist_ok=True)
        args.baseline.write_text(json.dumps(baseline, indent=2) + "\n")
        print(f"wrote {args.baseline} ({len(baseline['figures'])} figures, {args.seeds} seeds)")
        return 0
    baseline = load_baseline(args.baseline)
    measured = {}
    for name in names:
        started = time.perf_counter()
        measured.update(study_figures(name, 0, args.overrides))
        print(f"{name}: {time.perf_counter() - started:.1f} s")
    rows = compare(baseline, measured)
    print(format_table(rows))
    failed = [r for r in rows if not r["ok"]]
    if failed:
        print(f"twin regress: {len(failed)} figure(s) moved beyond tolerance")
        return EXIT_REGRESSION
    return 0


def _selected(only: list[str]) -> list[str]:
    for name in only:
        if name not in studies.CI_STUDIES:
            raise InputError("--only", f"unknown study {name!r}; known: {list(studies.CI_STUDIES)}")
    return list(only) or list(studies.CI_STUDIES)


def study_figures(name: str, seed: int, overrides: list[str] = ()) -> dict[str, float]:
    """The regression figures of ci study `name` run with `seed`: ``{"<name>.<figure>": %}``."""
    results = studies.run_ci_study(name, seed, overrides)
    return {f"{name}.{k}": v for k, v in studies.regression_figures(results).items()}


def measure_baseline(names: list[str], seeds: int, overrides: list[str] = (),
                     jobs: int = 1) -> dict:
    """Run every study with seeds 0..seeds-1 (`jobs` at a time in separate processes); value
    (seed 0), mean, σ and tolerance per figure."""
    from concurrent.futures import ProcessPoolExecutor

    if seeds < 2:
        raise InputError("--seeds", f"{seeds}: need at least 2 seeds to measure a scatter")
    points = [(name, seed) for name in names for seed in range(seeds)]
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        done = list(pool.map(study_figures, *zip(*points), [list(overrides)] * len(points)))
    by_point = dict(zip(points, done))
    figures = {}
    for name in names:
        runs = [by_point[(name, seed)] for seed in range(seeds)]
        sample = runs[0].get(f"{name}.sample_particles", 0.0)
        for key in runs[0]:
            values = [r[key] for r in runs]
            sigma = statistics.stdev(values)
            floor = FLOOR_GRAINS * 100.0 / max(sample, 1.0)
            figures[key] = {"value": values[0], "mean": statistics.fmean(values),
                            "sigma": sigma, "seeds": values,
                            "tolerance": max(SIGMA_FACTOR * sigma, floor)}
    return {"how": (f"value: seed 0; tolerance = max({SIGMA_FACTOR:g} x sigma over {seeds} "
                    f"seeds, {FLOOR_GRAINS:g} grains of the sample = {FLOOR_GRAINS:g} x 100 / "
                    f"N_sample %) (twin/regress.py)"),
            "figures": figures}


def load_baseline(path: Path) -> dict:
    """The baseline file; InputError if it is missing or malformed."""
    if not Path(path).is_file():
        raise InputError("--baseline", f"{path}: no such file; create it with twin regress "
                         "--update")
    try:
        baseline = json.loads(Path(path).read_text())
        figures = baseline["figures"]
        for key, entry in figures.items():
            float(entry["value"]), float(entry["tolerance"])
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError("--baseline", f"{path}: not a baseline file ({exc})") from None
    return baseline


def compare(baseline: dict, measured: dict[str, float]) -> list[dict]:
    """One row per baseline figure measured now: value, change, tolerance, within it or not."""
    rows = []
    for key, entry in baseline["figures"].items():
        if key not in measured:
            continue
        value = measured[key]
        delta = value - entry["value"]
        ok = math.isfinite(value) and abs(delta) <= entry["tolerance"]
        rows.append({"figure": key, "baseline": entry["value"], "value": value, "delta": delta,
                     "tolerance": entry["tolerance"], "ok": ok})
    return rows


def format_table(rows: list[dict]) -> str:
    """The comparison as a fixed-width table; moved figures are flagged ``MOVED``."""
    lines = [f"{'figure':44s} {'baseline':>9s} {'now':>9s} {'change':>9s} {'tol':>8s}  status"]
    for r in rows:
        lines.append(f"{r['figure']:44s} {r['baseline']:9.3f} {r['value']:9.3f} "
                     f"{r['delta']:+9.3f} {r['tolerance']:8.3f}  {'ok' if r['ok'] else 'MOVED'}")
    return "\n".join(lines)


if __name__ == "__main__":  # python -m twin.regress [--update] (until twin.cli wires it)
    import sys

    _parser = argparse.ArgumentParser(prog="python -m twin.regress")
    _args = add_regress_parser(_parser.add_subparsers(dest="command", required=True)).parse_args(
        sys.argv[1:])
    sys.exit(run_regress(_args))
