"""Run a ``kind: dem`` scenario and write DIR/particles.npz and DIR/results.json (atomically)."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Callable

import numpy as np

from dem import status as codes
from dem.atomic import atomic_write
from dem.config import OutputConfig
from dem.errors import InputError
from dem.schema import load
from dem.simulation import Simulation

FRAME_KEYS = ("position_m", "velocity_mps", "angular_velocity_radps", "status")
MAX_FRAME_BYTES = 4 * 2**30
"""Frames are kept in memory until the end of the run: refuse outputs larger than this."""


def run_dem_scenario(raw_scenario: dict, out_dir: str | Path, seed: int = 0,
                     progress: Callable[[float, int, int], None] | None = None,
                     checkpointer=None) -> dict:
    """Simulate ``dem.duration_s`` of the scenario's ``dem:`` block and write the outputs.

    Frames are saved at t = 0, every ``output.interval_s`` (rounded to whole steps) and at the
    end: ``particles.npz`` holds ``t_s[T]``, ``position_m[T,N,3]``, ``velocity_mps[T,N,3]``,
    ``angular_velocity_radps[T,N,3]``, ``status[T,N]`` (codes of ``dem.status``) and
    ``material_names``; ``results.json`` the run summary (returned as well).

    Args:
        raw_scenario: the scenario mapping (``dem:`` and optional ``output:`` blocks are read).
        out_dir: output folder (created).
        seed: random seed (beds).
        progress: called as ``progress(time_s, steps_done, n_particles)`` after every frame.
        checkpointer: a ``twin.checkpoint.Checkpointer`` or None.  If it holds a checkpoint the
            run resumes from it (bit for bit: simulation state and the frames saved so far);
            ``poll`` is called after every frame.
    """
    sim = Simulation.from_dict(raw_scenario.get("dem"), seed=seed, path="dem")
    output = load(OutputConfig, raw_scenario.get("output") or {}, "output")
    total = int(math.ceil(sim.config.duration_s / sim.dt_s - 1e-9))
    every = total if output.interval_s is None else max(1, round(output.interval_s / sim.dt_s))
    frame_bytes = sim.n_particles * (3 * 3 * 8 + 1)
    n_frames = total // max(every, 1) + 2
    if n_frames * frame_bytes > MAX_FRAME_BYTES:
        raise InputError("output.interval_s", f"{n_frames} frames of {sim.n_particles} particles "
                         f"need {n_frames * frame_bytes / 2**30:.1f} GiB (limit "
                         f"{MAX_FRAME_BYTES / 2**30:.0f} GiB); save less often")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    frames = {k: [] for k in FRAME_KEYS}
    times = []

    def record():
        times.append(sim.time_s)
        for key in FRAME_KEYS:
            frames[key].append(getattr(sim.state, key).copy())

    saved = checkpointer.load() if checkpointer is not None else None
    if saved is None:
        record()
    else:
        sim.restore({k[4:]: v for k, v in saved.arrays.items() if k.startswith("sim.")})
        times.extend(saved.arrays["frames.t_s"].tolist())
        for key in FRAME_KEYS:
            frames[key].extend(saved.arrays[f"frames.{key}"])

    def snapshot():
        arrays = {f"sim.{k}": v for k, v in sim.checkpoint().items()}
        arrays["frames.t_s"] = np.array(times)
        arrays.update({f"frames.{k}": np.stack(v) for k, v in frames.items()})
        return arrays, {}

    started = time.perf_counter()
    while sim.step_count < total:
        sim.step(min(every, total - sim.step_count) if every else total)
        record()
        if progress is not None:
            progress(sim.time_s, sim.step_count, sim.n_particles)
        if checkpointer is not None:
            checkpointer.poll(sim.time_s, sim.step_count, snapshot)
    wall_s = time.perf_counter() - started
    arrays = {"t_s": np.array(times), **{k: np.stack(v) for k, v in frames.items()},
              "material_names": np.array(sim.material_names)}
    atomic_write(out / "particles.npz", lambda f: np.savez_compressed(f, **arrays))
    results = summary(sim, wall_s)
    results["name"] = raw_scenario.get("name", "")
    results["frames"] = len(times)
    atomic_write(out / "results.json", lambda f: f.write(json.dumps(results, indent=2).encode()))
    return results


def summary(sim: Simulation, wall_s: float) -> dict:
    """Counts per status and region, time step and timing of a simulation, JSON-ready."""
    status = sim.state.status
    return {
        "n_particles": sim.n_particles,
        "steps": sim.step_count,
        "time_s": sim.time_s,
        "dt_s": sim.dt_s,
        "dt_note": sim.dt_note,
        "critical_dt_s": sim.critical_dt_s,
        "restitution_mode": sim.tables.restitution_mode,
        "status_counts": {name: int(np.sum(status == code)) for code, name in enumerate(codes.NAMES)},
        "region_counts": {name: int(np.sum(sim.state.region_id == k))
                          for k, name in enumerate(sim.region_names)},
        "mesh_wrench": {name: {"force_N": f.tolist(), "torque_Nm": t.tolist()}
                        for name in sim.mesh_names for f, t in [sim.mesh_wrench(name)]},
        "wall_s": wall_s,
    }
