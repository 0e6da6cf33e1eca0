"""Dispatch a validated scenario to the code that runs its kind, inside a run directory."""

from __future__ import annotations

import contextlib
import inspect
import logging
import time
from pathlib import Path
from typing import Any, Callable

from dem.output import run_dem_scenario
from twin.checkpoint import Checkpointer
from twin.mistral_run import run_mistral
from twin.progress import Progress
from twin.rundir import RunDir
from twin.scenario import Scenario
from twin.sweep import run_sweep_scenario
from twin.twin_run import run_twin_scenario

log = logging.getLogger("twin.run")

CHECKPOINT_DIR = "checkpoint"


def run_dem(scenario: Scenario, out_dir: Path, seed: int, progress: Progress,
            checkpointer: Checkpointer | None) -> dict:
    """A ``kind: dem`` run (:func:`dem.output.run_dem_scenario`), then its ``analysis:`` and
    ``experiment:`` blocks, if any, on the saved frames."""
    from twin.analysis import analyse
    from twin.experiment import measure

    results = run_dem_scenario(scenario.raw, out_dir, seed=seed, progress=progress,
                               checkpointer=checkpointer)
    results = {**results, **analyse(scenario.blocks.get("analysis"), out_dir)}
    test = scenario.blocks.get("experiment")
    if test is not None:
        results = {**results, **measure(test, scenario.blocks["dem"], out_dir)}
    return results


#: The function that runs each kind of scenario.
RUNNERS: dict[str, Callable] = {
    "dem": run_dem,
    "mistral": run_mistral,
    "twin": run_twin_scenario,
    "sweep": run_sweep_scenario,
}


def resumable(kind: str) -> bool:
    """Whether runs of `kind` take a checkpointer (write checkpoints, resume, stop on Ctrl-C)."""
    return "checkpointer" in inspect.signature(RUNNERS[kind]).parameters


def duration_s(scenario: Scenario) -> float:
    """Simulated duration of a dem or twin scenario (0 if it has none), s."""
    for key in ("twin", "dem"):
        value = getattr(scenario.blocks.get(key), "duration_s", None)
        if isinstance(value, (int, float)):
            return float(value)
    return 0.0


def run_scenario(
    scenario: Scenario,
    run_dir: RunDir,
    seed: int = 0,
    overrides: tuple[str, ...] = (),
    show_progress: bool = True,
    as_json: bool = False,
    checkpoint_interval_s: float | None = None,
) -> dict[str, Any]:
    """Run `scenario` into `run_dir`; return its ``results.json`` figures (plus ``wall_time_s``).

    The runners write their own outputs into the directory; this adds the run's wall time to
    ``results.json``. Keyword arguments a runner does not take (``progress``, ``checkpointer``)
    are not passed to it.
    """
    run = RUNNERS[scenario.kind]
    started = time.perf_counter()
    log.info("running %s scenario %s (seed %d)", scenario.kind, scenario.name, seed)
    available = {
        "raw_scenario": scenario.raw,
        "scenario": scenario,
        "out_dir": run_dir.path,
        "seed": seed,
        "overrides": [],  # already applied to scenario.raw
        "as_json": as_json,
    }
    duration = duration_s(scenario)
    # Ctrl-C is caught (checkpoint, then stop) only where the runner polls a checkpointer.
    checkpointer = (Checkpointer(run_dir.file(CHECKPOINT_DIR), checkpoint_interval_s)
                    if resumable(scenario.kind) else None)
    with Progress(duration, scenario.name, enabled=show_progress and duration > 0) as progress:
        with checkpointer or contextlib.nullcontext():
            available.update(progress=progress, checkpointer=checkpointer)
            results = run(**_accepted(run, available))
    results = results if isinstance(results, dict) else {}
    if scenario.kind == "twin":
        twin_outputs(run_dir, scenario, results)
    else:
        particle_outputs(run_dir, scenario.name)
    wall = time.perf_counter() - started
    merged = run_dir.update_results({**results, "wall_time_s": wall})
    log.info("finished in %.3f s", wall)
    return merged


PARTICLES_FILE = "particles.npz"
RECORDING_FILE = "recording.rrd"


def particle_outputs(run_dir: RunDir, name: str) -> None:
    """For a run that wrote ``particles.npz`` but no recording: ``recording.rrd`` and
    ``particles.png`` from it (decimated; see :func:`twin.recording.record_particle_file`)."""
    from twin.plots import plot_particle_file
    from twin.recording import record_particle_file

    particles = run_dir.file(PARTICLES_FILE)
    if not particles.is_file():
        return
    if not run_dir.file(RECORDING_FILE).exists():
        frames = record_particle_file(particles, run_dir.file(RECORDING_FILE), f"twin-{name}")
        log.info("recording.rrd: %d particle frames", frames)
    plot_particle_file(particles, run_dir.file("particles.png"), name)


TIMESERIES_FILE = "timeseries.npz"


def twin_outputs(run_dir: RunDir, scenario: Scenario, results: dict) -> None:
    """``recording.rrd`` (body tree, loads, phases from ``timeseries.npz``; particles from
    ``particles.npz`` if the run wrote one) and ``timeseries.png`` for a twin run."""
    import numpy as np

    from twin.plots import plot_timeseries
    from twin.recording import Recorder, key_plot_groups, log_particle_file, record_timeseries
    from twin.twin_run import build_model

    series = run_dir.file(TIMESERIES_FILE)
    if not series.is_file() or run_dir.file(RECORDING_FILE).exists():
        return
    twin = scenario.blocks["twin"]
    model = build_model(twin.model, bodies=twin.coupling.bodies)
    with np.load(series) as data:
        arrays = {k: data[k] for k in data.files}
    with Recorder(run_dir.file(RECORDING_FILE), model, application_id=f"twin-{scenario.name}",
                  plot_groups=key_plot_groups(arrays)) as rec:
        bodies = {b.mesh: b.body for b in twin.coupling.bodies}
        frames = record_timeseries(rec, arrays, results.get("phases"), tool_bodies=bodies)
        if run_dir.file(PARTICLES_FILE).is_file():
            log_particle_file(rec, run_dir.file(PARTICLES_FILE))
    log.info("recording.rrd: %d frames", frames)
    plot_timeseries(series, run_dir.file("timeseries.png"), scenario.name)


def _accepted(function: Callable, available: dict[str, Any]) -> dict[str, Any]:
    """The entries of `available` that `function` takes as parameters (by name)."""
    parameters = inspect.signature(function).parameters
    if any(p.kind is p.VAR_KEYWORD for p in parameters.values()):
        return available
    return {k: v for k, v in available.items() if k in parameters}


def checkpoint_dir(run_dir: Path) -> Path:
    """Folder holding a run's checkpoint."""
    return Path(run_dir) / CHECKPOINT_DIR
