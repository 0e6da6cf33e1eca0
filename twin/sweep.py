"""Sensitivity sweeps on Dask distributed, scored by delta values and figures of merit (§4.3.1.3).

A ``kind: sweep`` scenario varies fields of a base scenario one at a time (tables 4.6-4.7 and
4.18-4.19) and/or over a full factorial. Points that coincide (every set's baseline run) are run
once: the 27 runs of table 4.6 are 19 unique ones, the 21 of table 4.18 are 15. Each point runs as
an ordinary scenario in ``<sweep dir>/points/<id>/``; its figures are stored atomically in
``points/<id>.json`` and never recomputed when the sweep is restarted. A failed point is logged
with its error and retried (once by default); if it fails again its error goes to
``points/<id>.error.json`` and the sweep reports it.

Scoring (one-at-a-time sets): for each parameter the metric is fitted with a linear trend over the
tried values and the delta-value is the trend's change across the range (tables 4.8-4.10,
4.20-4.22). Figures of merit: FOM_1 = |Δ_i| / max|Δ| (eq. 4.23), FOM_2 by the size of |Δ| (eq. 4.24
for velocities in m/s, eq. 4.25 for angles in degrees), FOM_3 by the number of publications on
measuring the parameter (eq. 4.26), and the score S_i = Σ W_n FOM_n / Σ W_n (eq. 4.27), giving
tables in the form of 4.12-4.15 and 4.23-4.26 (markdown and CSV). Tables 4.23-4.26 use only FOM_1
and FOM_2 but still divide by 3 (their largest score is 0.67): a parameter without ``np`` gets
FOM_3 = 0 with weight W_3, which reproduces them; set ``weights: [1, 1, 0]`` to normalise to 1.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import io
import itertools
import json
import logging
import math
import traceback
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from dem.errors import InputError
from dem.schema import apply_override
from twin.rundir import RunDir, atomic_write_json, atomic_write_text
from twin.scenario import Scenario, scale_scenario, validate
from twin.sweep_config import Parameter, SweepConfig, evaluate

log = logging.getLogger("twin.sweep")

POINTS_DIR = "points"


@dataclass
class Point:
    """One unique run of the sweep: its overrides (field -> value) and the set codes naming it."""

    id: str
    overrides: dict[str, Any]
    labels: list[str] = field(default_factory=list)


def get_dotted(raw: Any, path: str) -> Any:
    """The value at dotted key `path` in nested dicts/lists (None where absent)."""
    node = raw
    for part in path.split("."):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            return None
    return node


def _same(a: Any, b: Any) -> bool:
    numbers = (int, float)
    if isinstance(a, numbers) and isinstance(b, numbers) and not isinstance(a, bool):
        return float(a) == float(b)
    return a == b


def parameter_overrides(parameter: Parameter, value: Any, base: dict) -> dict[str, Any]:
    """The fields a one-at-a-time set changes for `value` (none at its baseline value)."""
    if parameter.baseline is not None and _same(value, parameter.baseline):
        return {}
    if parameter.field is not None:
        return {parameter.field: value}
    return {key: evaluate(expression, value, f"set.{key}")
            for key, expression in parameter.set.items()}


def point_id(overrides: dict[str, Any]) -> str:
    """Stable id of a set of overrides (the baseline, with none, is ``baseline``)."""
    if not overrides:
        return "baseline"
    text = json.dumps(sorted(overrides.items()), default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def apply_point(base: dict, overrides: dict[str, Any]) -> dict:
    """A copy of the base scenario with the point's overrides applied (values as JSON/YAML)."""
    raw = copy.deepcopy(base)
    for key, value in overrides.items():
        apply_override(raw, f"{key}={json.dumps(value)}")
    return raw


def plan(config: SweepConfig, check: bool = True) -> list[Point]:
    """The unique points of the sweep, baseline first; with `check` each point is validated.

    Overrides equal to the base scenario's value are dropped, so every set's baseline run (and
    any other coincidence) collapses into one point carrying all its labels.

    Raises:
        InputError: a point scenario is invalid (path names the sweep entry and the field).
    """
    base = config.base
    points: dict[str, Point] = {}

    def add(overrides: dict[str, Any], label: str, where: str) -> None:
        kept = {k: v for k, v in overrides.items() if not _same(get_dotted(base, k), v)}
        pid = point_id(kept)
        if pid not in points and check:
            try:
                validate(apply_point(base, kept))
            except InputError as exc:
                raise InputError(where, f"point {label}: {exc}") from None
        if pid not in points:
            points[pid] = Point(pid, kept)
        points[pid].labels.append(label)

    add({}, "baseline", "sweep.base")
    if check:
        check_runner(config)
    for i, parameter in enumerate(config.one_at_a_time):
        for j, value in enumerate(parameter.values):
            add(parameter_overrides(parameter, value, base), f"{parameter.code}{j + 1}",
                f"sweep.one_at_a_time.{i}.values.{j}")
    if config.factorial:
        axes = [factor.values for factor in config.factorial]
        for k, combination in enumerate(itertools.product(*axes)):
            overrides = {f.field: v for f, v in zip(config.factorial, combination)}
            add(overrides, f"F{k + 1}", "sweep.factorial")
    return list(points.values())


def check_runner(config: SweepConfig) -> None:
    """Refuse a base that ``sweep.runner`` cannot run: a ``scoop_chain`` point needs a twin
    scoop sample chain (``dem.particles.bed``, ``twin.collection_volume`` and the motion phases
    ``twin.studies.SCOOP_PHASES``, which ``twin.studies.chain_figures`` reads).

    Raises:
        InputError: at ``sweep.runner``, naming what the base lacks.
    """
    if config.runner != "scoop_chain":
        return
    from twin.studies import SCOOP_PHASES

    base = config.base
    twin = base.get("twin") if base.get("kind") == "twin" else None
    if not isinstance(twin, dict):
        raise InputError("sweep.runner", f"scoop_chain runs a twin scoop sample chain; the base "
                         f"is kind {base.get('kind')!r}: use runner: scenario")
    phases = {m.get("name") for m in twin.get("motions", []) if isinstance(m, dict)}
    lacking = [p for p in SCOOP_PHASES if p not in phases]
    if lacking:
        raise InputError("sweep.runner", f"scoop_chain needs the motion phases "
                         f"{list(SCOOP_PHASES)}; the base lacks {lacking}: use runner: scenario")
    if twin.get("collection_volume") is None:
        raise InputError("sweep.runner", "scoop_chain needs the base's twin.collection_volume "
                         "(the scoop cavity): use runner: scenario")
    if "bed" not in base.get("dem", {}).get("particles", {}):
        raise InputError("sweep.runner", "scoop_chain seeds the base's dem.particles.bed, which "
                         "it lacks: use runner: scenario")


PointFunction = Callable[[dict, dict, str, int, "float | None"], dict]
"""``f(base, overrides, point_dir, seed, scale) -> results`` of one point."""


def _point_dir(base: dict, overrides: dict[str, Any], out_dir: str, seed: int,
               scale: float | None) -> tuple[Scenario, RunDir]:
    """The validated point scenario and its run directory, set up (scenario.yaml, run.json)."""
    raw = apply_point(base, overrides)
    if scale is not None:
        raw = scale_scenario(raw, scale)
    scenario = validate(raw)
    run_dir = RunDir(out_dir)
    results_file = run_dir.file("results.json")
    results_file.unlink(missing_ok=True)  # a failed earlier attempt may have left one
    run_dir.path.mkdir(parents=True, exist_ok=True)
    run_dir.write_setup(raw, {"sweep_point": overrides, "seed": seed, "scale": scale,
                              "overrides": [], "kind": scenario.kind})
    return scenario, run_dir


def run_point(base: dict, overrides: dict[str, Any], out_dir: str, seed: int,
              scale: float | None) -> dict:
    """Run one point as an ordinary scenario into `out_dir`; return its results.json figures."""
    from twin.runners import run_scenario

    scenario, run_dir = _point_dir(base, overrides, out_dir, seed, scale)
    return run_scenario(scenario, run_dir, seed, show_progress=False)


def run_scoop_point(base: dict, overrides: dict[str, Any], out_dir: str, seed: int,
                    scale: float | None) -> dict:
    """Run one point as a scoop sample chain (``twin.studies.run_scoop_chain``, the bed seeded
    by `seed`) into `out_dir`; add the figures ``twin regress`` guards to its results.json and
    return that file's figures (the run's and those)."""
    from twin.studies import regression_figures, run_scoop_chain

    scenario, run_dir = _point_dir(base, overrides, out_dir, seed, scale)
    figures = regression_figures(run_scoop_chain(scenario.raw, seed, run_dir.path))
    return run_dir.update_results(figures)


POINT_RUNNERS: dict[str, PointFunction] = {"scenario": run_point, "scoop_chain": run_scoop_point}
"""``sweep.runner`` -> the point function that runs each point."""


def run_sweep(
    scenario: Scenario,
    out_dir: str | Path,
    scheduler: str | None = None,
    scale: float | None = None,
    point_function: PointFunction | None = None,
    client=None,
) -> dict:
    """Run the sweep of `scenario` into `out_dir` and write the result tables.

    Args:
        scenario: A validated ``kind: sweep`` scenario.
        out_dir: Sweep directory; finished points already there are not run again.
        scheduler: Address of an existing Dask scheduler; None: an embedded LocalCluster
            (``workers`` thread workers, one thread each).
        scale: ``--scale`` for every point (overrides ``point_scale``).
        point_function: ``f(base, overrides, point_dir, seed, scale) -> results`` (tests
            inject a cheap or failing one; it must be importable by the workers); None: the
            one of ``sweep.runner`` (:data:`POINT_RUNNERS`).
        client: An existing ``distributed.Client`` to use (then `scheduler` is ignored).

    Returns:
        Summary: points, finished, failed, errors (id -> message), tables (written files).
    """
    config: SweepConfig = scenario.blocks["sweep"]
    point_function = point_function or POINT_RUNNERS[config.runner]
    out = Path(out_dir)
    (out / POINTS_DIR).mkdir(parents=True, exist_ok=True)
    points = plan(config)
    scale = scale if scale is not None else config.point_scale
    done = {p.id: json.loads(_point_file(out, p.id).read_text())
            for p in points if _point_file(out, p.id).is_file()}
    for record in done.values():  # point ids name the overrides only, not the seed and scale
        made = (record.get("seed", config.seed), record.get("scale", scale))
        if made != (config.seed, scale):
            raise InputError("--out", f"{out}: point {record['id']} there was run with seed "
                             f"{made[0]}, scale {made[1]}; this sweep has seed {config.seed}, "
                             f"scale {scale}: give another directory")
    todo = [p for p in points if p.id not in done]
    log.info("%s: %d unique points, %d already finished", scenario.name, len(points), len(done))
    errors: dict[str, str] = {}
    if todo:
        own_client = client is None
        cluster = None
        if own_client:
            client, cluster = _client(scheduler, config.workers)
        try:
            errors = _execute(client, config, out, todo, done, scale, point_function)
        finally:
            if own_client:
                client.close()
            if cluster is not None:
                cluster.close()
    tables = write_tables(config, points, done, out)
    summary = {"name": scenario.name, "points": len(points), "finished": len(done),
               "failed": len(errors), "errors": errors, "tables": [str(t) for t in tables]}
    atomic_write_json(out / "sweep.json", summary)
    return summary


class SweepIncomplete(RuntimeError):
    """Some points of a sweep failed twice; their errors are in ``points/<id>.error.json``."""


def run_sweep_scenario(scenario: Scenario, out_dir: Path) -> dict:
    """``twin run`` of a sweep scenario: the sweep with an embedded cluster into the run directory.

    Raises:
        SweepIncomplete: if a point failed (the finished ones are kept; run again to retry).
    """
    summary = run_sweep(scenario, out_dir)
    if summary["failed"]:
        first = next(iter(summary["errors"].values()))
        raise SweepIncomplete(f"{summary['failed']} of {summary['points']} points failed (first: "
                              f"{first}); errors in {Path(out_dir) / POINTS_DIR}/*.error.json")
    return summary


def _client(scheduler: str | None, workers: int):
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as exc:
            raise InputError("--scheduler",
                             f"cannot reach Dask scheduler {scheduler}: {exc}") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=False,
                           dashboard_address=None)
    return Client(cluster), cluster


def _point_file(out: Path, pid: str) -> Path:
    return out / POINTS_DIR / f"{pid}.json"


def _execute(client, config, out, todo, done, scale, point_function) -> dict[str, str]:
    """Submit the points, retry failures up to ``config.retries`` times, store each as it ends."""
    from distributed import as_completed

    def submit(point: Point, attempt: int):
        future = client.submit(point_function, config.base, point.overrides,
                               str(out / POINTS_DIR / point.id), config.seed, scale,
                               key=f"point-{point.id}-{attempt}-{uuid.uuid4().hex[:8]}", pure=False)
        by_future[future] = (point, attempt)
        return future

    by_future: dict = {}
    queue = as_completed([submit(p, 1) for p in todo], with_results=False)
    errors: dict[str, str] = {}
    for future in queue:
        point, attempt = by_future.pop(future)
        error_file = out / POINTS_DIR / f"{point.id}.error.json"
        try:
            results = future.result()
        except Exception as exc:  # noqa: BLE001 - any failure of a point is reported, not raised
            message = f"{type(exc).__name__}: {exc}"
            log.warning("point %s (%s) attempt %d failed: %s", point.id, ", ".join(point.labels),
                        attempt, message)
            if attempt <= config.retries:
                queue.add(submit(point, attempt + 1))
                continue
            errors[point.id] = message
            atomic_write_json(error_file, {"id": point.id, "labels": point.labels,
                                           "overrides": point.overrides, "error": message,
                                           "traceback": "".join(traceback.format_exception(exc))})
            continue
        record = {"id": point.id, "labels": point.labels, "overrides": point.overrides,
                  "seed": config.seed, "scale": scale, "attempts": attempt, "results": results}
        atomic_write_json(_point_file(out, point.id), record)
        error_file.unlink(missing_ok=True)
        done[point.id] = record
    return errors


# --- scoring (eq. 4.23-4.27) --------------------------------------------------------------------

def delta_value(values: np.ndarray, figures: np.ndarray) -> float:
    """Change of the linear least-squares trend of `figures` over `values`, across their range.

    ``Δ = b (x_max - x_min)`` with `b` the slope of the fitted line (tables 4.8-4.10, 4.20-4.22).
    NaN if a figure is missing.
    """
    x = np.asarray(values, dtype=np.float64)
    y = np.asarray(figures, dtype=np.float64)
    if not np.all(np.isfinite(y)):
        return math.nan
    slope = np.polyfit(x, y, 1)[0]
    return float(slope * (x.max() - x.min()))


def fom1(deltas: np.ndarray) -> np.ndarray:
    """FOM_1 = |Δ_i| / max_i |Δ_i| (eq. 4.23); 0 where every delta is 0."""
    magnitude = np.abs(np.asarray(deltas, dtype=np.float64))
    largest = np.nanmax(magnitude) if np.any(np.isfinite(magnitude)) else 0.0
    return magnitude / largest if largest > 0 else np.zeros_like(magnitude)


def fom2(delta: float, kind: str) -> float:
    """FOM_2 by the size of |Δ|: eq. 4.24 for velocities (m/s), eq. 4.25 for angles (deg)."""
    magnitude = abs(delta)
    if kind == "velocity":
        steps = (0.5, 0.05, 0.005)  # Δ_V ≅ V_t, V_t/10, V_t/100 with V_t = 1.3146 m/s
    elif kind == "angle":
        steps = (45.0, 30.0, 15.0)
    else:
        return 0.0
    for threshold, merit in zip(steps, (1.0, 0.75, 0.5)):
        if magnitude > threshold:
            return merit
    return 0.25


def fom3(n_publications: int | None) -> float:
    """FOM_3 by the number of publications on measuring the parameter (eq. 4.26); None -> 0."""
    if n_publications is None:
        return 0.0
    if n_publications > 10:
        return 1.0
    return 0.5 if n_publications >= 5 else 0.25


def scores(deltas: np.ndarray, kind: str, n_publications: list[int | None],
           weights: tuple[float, float, float]) -> np.ndarray:
    """Scores S_i (eq. 4.27) of the parameters for one metric statistic, from their deltas."""
    f1 = fom1(deltas)
    f2 = np.array([fom2(d, kind) for d in deltas])
    f3 = np.array([fom3(n) for n in n_publications])
    w1, w2, w3 = weights
    total = (w1 * f1 + w2 * f2 + w3 * f3) / (w1 + w2 + w3)
    return np.where(np.isfinite(np.asarray(deltas, dtype=np.float64)), total, np.nan)


def _figure(record: dict | None, path: str) -> float:
    if record is None:
        return math.nan
    value = get_dotted(record["results"], path)
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    return float(value) if number else math.nan


def sensitivity(config: SweepConfig, points: list[Point], done: dict[str, dict]):
    """Delta-values and scores: ``{metric name: {"deltas": [p][s], "scores": [p][s]}}``."""
    base = config.base
    known = {p.id for p in points}
    table = {}
    for metric in config.metrics:
        stats = list(metric.statistics)
        deltas = np.full((len(config.one_at_a_time), len(stats)), math.nan)
        for i, parameter in enumerate(config.one_at_a_time):
            records = []
            for value in parameter.values:
                overrides = parameter_overrides(parameter, value, base)
                pid = point_id({k: v for k, v in overrides.items()
                                if not _same(get_dotted(base, k), v)})
                records.append(done.get(pid) if pid in known else None)
            x = np.array(parameter.values, dtype=np.float64)
            for s, stat in enumerate(stats):
                y = [_figure(r, metric.statistics[stat]) for r in records]
                deltas[i, s] = delta_value(x, y)
        nps = [p.np for p in config.one_at_a_time]
        score = np.column_stack([scores(deltas[:, s], metric.kind, nps, config.scoring.weights)
                                 for s in range(len(stats))]) if stats else deltas
        table[metric.name] = {"statistics": stats, "deltas": deltas, "scores": score}
    return table


def _markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _csv(header: list[str], rows: list[list[str]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name.lower()).strip("_")


def _write_table(out: Path, stem: str, title: str, header: list[str], rows: list[list[str]]):
    md = out / f"{stem}.md"
    atomic_write_text(md, f"**{title}**\n\n" + _markdown(header, rows))
    csv_path = out / f"{stem}.csv"
    atomic_write_text(csv_path, _csv(header, rows))
    return [md, csv_path]


def _fmt(value: float, digits: int) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.{digits}f}"


def write_tables(config: SweepConfig, points: list[Point], done: dict[str, dict], out: Path):
    """points.csv/md (every point and its figures) and, for one-at-a-time sets, the delta and
    score tables per metric plus the global score table; returns the written paths."""
    written = []
    figure_keys = [(m.name, s, path) for m in config.metrics for s, path in m.statistics.items()]
    fields = sorted({k for p in points for k in p.overrides})
    header = ["id", "labels", *fields, *(f"{m} {s}" for m, s, _ in figure_keys), "status"]
    rows = []
    for p in points:
        record = done.get(p.id)
        rows.append([p.id, " ".join(p.labels), *(str(p.overrides.get(f, "base")) for f in fields),
                     *(_fmt(_figure(record, path), 4) for _, _, path in figure_keys),
                     "finished" if record else "failed"])
    written += _write_table(out, "points", "Sweep points", header, rows)
    if not config.one_at_a_time or not config.metrics:
        return written
    labels = [p.label or p.code for p in config.one_at_a_time]
    table = sensitivity(config, points, done)
    for name, entry in table.items():
        stats = entry["statistics"]
        slug = _slug(name)
        written += _write_table(
            out, f"deltas_{slug}", f"Delta-values across trend lines: {name}",
            ["Parameter", *stats], [[lab, *(_fmt(v, 4) for v in row)]
                                    for lab, row in zip(labels, entry["deltas"])])
        written += _write_table(
            out, f"scores_{slug}", f"Sensitivity scores S_i (eq. 4.27): {name}",
            ["Parameter", *stats], [[lab, *(_fmt(v, 2) for v in row)]
                                    for lab, row in zip(labels, entry["scores"])])
    global_stat = config.scoring.global_statistic
    names = [n for n, e in table.items() if global_stat in e["statistics"]]
    columns = [table[n]["scores"][:, table[n]["statistics"].index(global_stat)] for n in names]
    rows = [[lab, *(_fmt(column[i], 2) for column in columns)] for i, lab in enumerate(labels)]
    written += _write_table(out, "scores_global",
                            f"Global sensitivity scores ({global_stat} of each metric)",
                            ["Parameter", *names], rows)
    return written
