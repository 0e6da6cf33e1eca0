"""``twin regress [--update]``: run the ci-size studies and compare their figures with a baseline.

The baseline (``regress/baseline.json``) holds, per figure (``<study>.<figure>``, percentages of
the sample or of the scoop's capacity, and the sample's grain count), the value of seed 0, the
seed-to-seed mean and standard deviation σ over ``seeds`` seeds, and the tolerance
``max(4 σ, floor)``. The floor is two grains: 2 · 100 / N_sample % for a percentage of a sample
of tens of grains, which moves in steps of one grain, so no finer tolerance is meaningful; 2 for
a grain count. With only a few seeds σ itself is uncertain by ~50 %, which the factor 4 covers.

``twin regress`` runs seed 0 of each ci study (deterministic: an unchanged code gives the
baseline values exactly) and exits 1 with a table of the figures that moved beyond their
tolerance. ``--update`` measures the scatter over ``--seeds`` seeds and rewrites the baseline;
it never happens without being asked.

Studies come from the modules of :data:`STUDY_MODULES`, each with ``CI_STUDIES`` (name -> ci
scenario), ``run_ci_study(name, seed, overrides)`` (the seed varies the bed) and
``regression_figures(results)``; they are imported when a study is first looked up, so that
``twin`` commands other than regress do not load them.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import statistics
import time
from pathlib import Path

from dem.errors import InputError

STUDY_MODULES = ("twin.studies", "twin.collection_studies")
"""Modules whose ``CI_STUDIES`` twin regress runs (scoop chain; Dual-Rasp collection)."""

BASELINE_FILE = Path(__file__).resolve().parents[1] / "regress" / "baseline.json"

SIGMA_FACTOR = 4.0
FLOOR_GRAINS = 2.0
EXIT_REGRESSION = 1


def add_regress_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``regress`` subcommand to the ``twin`` argument parser's `subparsers`."""
    p = subparsers.add_parser("regress", help="run the ci studies and compare with the baseline")
    p.add_argument("--update", action="store_true",
                   help="measure the seed scatter and rewrite the baseline figures of the studies "
                        "run (the others are kept; only when asked)")
    p.add_argument("--seeds", type=int, default=4, metavar="N",
                   help="seeds for the scatter of --update (default 4)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="study runs in parallel processes (default 1)")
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
        if args.baseline.is_file():  # keep the figures of the studies not run now
            kept = load_baseline(args.baseline)["figures"]
            run = tuple(f"{name}." for name in names)
            baseline["figures"] = {**{k: v for k, v in kept.items() if not k.startswith(run)},
                                   **baseline["figures"]}
        args.baseline.parent.mkdir(parents=True, exist_ok=True)
        args.baseline.write_text(json.dumps(baseline, indent=2) + "\n")
        print(f"wrote {args.baseline} ({len(baseline['figures'])} figures, {args.seeds} seeds)")
        return 0
    baseline = load_baseline(args.baseline)
    started = time.perf_counter()
    measured = {}
    for figures in run_points([(name, 0, args.overrides) for name in names], args.jobs):
        measured.update(figures)
    print(f"twin regress: {len(names)} studies in {time.perf_counter() - started:.1f} s")
    rows = compare(baseline, measured)
    print(format_table(rows))
    failed = [r for r in rows if not r["ok"]]
    if failed:
        print(f"twin regress: {len(failed)} figure(s) moved beyond tolerance")
        return EXIT_REGRESSION
    return 0


def registry() -> dict[str, object]:
    """Study name -> the module running it, over :data:`STUDY_MODULES`; InputError if two
    modules register the same name."""
    found: dict[str, object] = {}
    for module_name in STUDY_MODULES:
        module = importlib.import_module(module_name)
        for name in module.CI_STUDIES:
            if name in found:
                raise InputError(f"{module_name}.CI_STUDIES", f"study {name!r} is registered "
                                 f"by {found[name].__name__} too")
            found[name] = module
    return found


def _selected(only: list[str]) -> list[str]:
    known = registry()
    for name in only:
        if name not in known:
            raise InputError("--only", f"unknown study {name!r}; known: {list(known)}")
    return list(only) or list(known)


def run_study(name: str, seed: int, overrides: list[str] = ()) -> dict:
    """The results of ci study `name` run with `seed` and ``--set``-style `overrides`."""
    module = registry()[name]
    started = time.perf_counter()
    results = module.run_ci_study(name, seed, list(overrides))
    print(f"{name} seed {seed}: {time.perf_counter() - started:.1f} s", flush=True)
    return results


def figures_of(name: str, results: dict) -> dict[str, float]:
    """The regression figures of study `name`'s `results`: ``{"<name>.<figure>": value}``."""
    module = registry()[name]
    return {f"{name}.{k}": float(v) for k, v in module.regression_figures(results).items()}


def study_figures(name: str, seed: int, overrides: list[str] = ()) -> dict[str, float]:
    """The regression figures of ci study `name` run with `seed`."""
    return figures_of(name, run_study(name, seed, overrides))


def run_points(points: list[tuple[str, int, list[str]]], jobs: int = 1,
               function=study_figures) -> list:
    """`function` (:func:`study_figures` or :func:`run_study`) of every (study, seed, overrides)
    point, `jobs` at a time in separate processes, each with its share of the cores for numba.
    The processes are spawned, not forked: a fork of a process whose numba kernels already ran on
    the OpenMP threading layer is killed by GNU OpenMP ("fork() called from a process already
    using GNU OpenMP")."""
    if jobs <= 1:
        return [function(*point) for point in points]
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    threads = max(1, (os.cpu_count() or 1) // jobs)
    with ProcessPoolExecutor(max_workers=jobs, initializer=_set_threads, initargs=(threads,),
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(function, *zip(*points)))


def _set_threads(threads: int) -> None:
    import numba

    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))


def measure_baseline(names: list[str], seeds: int, overrides: list[str] = (),
                     jobs: int = 1) -> dict:
    """Run every study with seeds 0..seeds-1 (`jobs` at a time in separate processes); value
    (seed 0), mean, σ and tolerance per figure."""
    if seeds < 2:
        raise InputError("--seeds", f"{seeds}: need at least 2 seeds to measure a scatter")
    points = [(name, seed) for name in names for seed in range(seeds)]
    done = run_points([(name, seed, list(overrides)) for name, seed in points], jobs)
    return baseline_from(dict(zip(points, done)), names, seeds)


def baseline_from(by_point: dict[tuple[str, int], dict[str, float]], names: list[str],
                  seeds: int) -> dict:
    """The baseline of the figures of every (study, seed) point: value (seed 0), mean, σ and
    tolerance max(4 σ, two grains of the study's sample) per figure."""
    figures = {}
    for name in names:
        runs = [by_point[(name, seed)] for seed in range(seeds)]
        sample = runs[0].get(f"{name}.sample_particles", 0.0)
        for key in runs[0]:
            values = [r[key] for r in runs]
            sigma = statistics.stdev(values)
            # two grains: of the sample for a percentage, themselves for a grain count
            floor = FLOOR_GRAINS * (1.0 if key.endswith("_particles") else 100.0 / max(sample, 1.0))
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
    """One row per figure measured now: baseline, value, change, tolerance, within it or not; a
    figure the baseline lacks fails (a new study needs ``--update --only STUDY`` first)."""
    rows = []
    for key, value in measured.items():
        entry = baseline["figures"].get(key)
        if entry is None:
            rows.append({"figure": key, "baseline": math.nan, "value": value,
                         "delta": math.nan, "tolerance": math.nan, "ok": False})
            continue
        delta = value - entry["value"]
        ok = math.isfinite(value) and abs(delta) <= entry["tolerance"]
        rows.append({"figure": key, "baseline": entry["value"], "value": value, "delta": delta,
                     "tolerance": entry["tolerance"], "ok": ok})
    return rows


def format_table(rows: list[dict]) -> str:
    """The comparison as a fixed-width table; moved figures are flagged ``MOVED``, figures not
    in the baseline ``NEW``."""
    lines = [f"{'figure':44s} {'baseline':>9s} {'now':>9s} {'change':>9s} {'tol':>8s}  status"]
    for r in rows:
        lines.append(f"{r['figure']:44s} {r['baseline']:9.3f} {r['value']:9.3f} "
                     f"{r['delta']:+9.3f} {r['tolerance']:8.3f}  "
                     f"{'ok' if r['ok'] else 'MOVED' if math.isfinite(r['baseline']) else 'NEW'}")
    return "\n".join(lines)


if __name__ == "__main__":  # python -m twin.regress [--update] (until twin.cli wires it)
    import sys

    _parser = argparse.ArgumentParser(prog="python -m twin.regress")
    _args = add_regress_parser(_parser.add_subparsers(dest="command", required=True)).parse_args(
        sys.argv[1:])
    sys.exit(run_regress(_args))
