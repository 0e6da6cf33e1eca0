"""Seeded, settled particle beds (table 4.5: 75 × 75 × 30 mm of 1 mm spheres), cached on disk.

A bed is made in two stages, both deterministic for a given seed:

1. *Pour*: random sequential insertion of non-overlapping spheres into a column over the
   footprint, at the loose insertion packing ``insert_packing`` (0.30, below the 0.38 jamming
   limit of random sequential addition, so insertion never stalls); the column is
   ``n V_p / (insert_packing A')`` tall (A': the footprint less a radius at each wall), about
   twice the bed.
2. *Settle*: the core :class:`dem.simulation.Simulation` lets the column fall under gravity into
   the box (floor and four side walls) until the kinetic energy per particle drops below
   ``settle_speed_mps`` worth (``½ m v²``) or ``max_settle_s`` is reached, at the auto step with
   ``dt_factor`` :data:`SETTLE_DT_FACTOR` (the largest allowed: a settled bed does not depend
   on resolving each impact of the pour, and it halves the cost).

The particle count is ``round(φ0 L W H / V_p)`` with φ0 = 187500 V_p / (75·75·30 mm³) = 0.5818,
the packing of the dissertation's bed, so the default parameters give exactly 187,500 particles.
``scale`` multiplies the count and shrinks the footprint by √scale (height and particle size kept,
so the bed keeps its depth and its grain): ``scale = 20000/187500`` gives a 24.5 mm square bed.

Settled beds of monodisperse frictional spheres poured under gravity reach random loose to
random close packing, φ ≈ 0.55–0.64 (Onoda & Liniger 1990; Scott 1960); the side walls of a
small box lower it a little (the first layer at a flat wall packs at ~0.5).

The result is cached as ``cache/beds/<sha256 of the parameters>.npz`` (``position_m[N,3]``,
``radius_m[N]``, ``material[N]`` (names), ``box_m`` = [xmin, xmax, ymin, ymax, zmin]), the file
format that ``particles: {file: ...}`` and ``twin bench dem --bed`` read.  The key holds the bed
block, the settling physics and a hash of the solver's source (``dem/*.py``), so a bed cached
before a change of the code (e.g. of the contact law) is settled afresh instead of reused: the
same bed block gives the same bed on every machine whatever its cache holds.

Command line (progress bar, prints wall time, height and packing; ``benchmarks/make_full_bed.py``
runs it for the table 4.5 bed)::

    python -m dem.beds                      # 187,500 spheres, 75 x 75 x 30 mm, table 4.16
    python -m dem.beds --particles 20000    # the benchmark's case (a) beds: 20,000 / 100,000

:func:`benchmark_bed_file` gives the cached file of case (a) to ``dem.bench``.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Literal

import numpy as np
from numba import njit

from dem.atomic import atomic_write
from dem.errors import InputError
from dem.schema import block, dump, spec

PACKING_TABLE_4_5 = 187_500 * math.pi / 6 * 1e-9 / (0.075 * 0.075 * 0.030)
"""Packing fraction of the dissertation's bed: 187,500 spheres of 1 mm in 75 × 75 × 30 mm."""

DEFAULT_CACHE_DIR = Path(__file__).resolve().parent.parent / "cache" / "beds"

SETTLE_DT_FACTOR = 0.4
"""Fraction of the Rayleigh step (eq. 4.21) used while settling."""

TABLE_4_16_MATERIALS = {
    "particle": {"youngs_modulus_Pa": 1.0e8, "poisson_ratio": 0.35, "density_kgm3": 3000.0},
    "al6061": {"youngs_modulus_Pa": 6.89e10, "poisson_ratio": 0.33, "density_kgm3": 2700.0},
}
TABLE_4_16_PAIRS = [
    {"materials": ["particle", "particle"], "restitution": 0.5, "static_friction": 0.5,
     "rolling_friction": 0.005},
    {"materials": ["particle", "al6061"], "restitution": 0.5, "static_friction": 0.5,
     "rolling_friction": 0.005},
]
"""Table 4.16 particle and particle–tool values (box walls of Al 6061-T6, table 4.30)."""


@block
class BedConfig:
    """The ``particles: bed:`` block: a settled bed of monodisperse spheres in an open box."""

    length_m: float = spec("bed footprint along x at scale 1", unit="m", default=0.075, gt=0)
    width_m: float = spec("bed footprint along y at scale 1", unit="m", default=0.075, gt=0)
    height_m: float = spec("nominal bed height (sets the count)", unit="m", default=0.030, gt=0)
    radius_m: float = spec("particle radius", unit="m", default=0.0005, gt=0)
    material: str = spec("particle material name", default="particle")
    wall_material: str = spec("material of the floor and side walls", default="al6061")
    scale: float = spec("particle-count factor (footprint scales by its square root)",
                        default=1.0, gt=0, le=1.0e3)
    origin_m: tuple[float, float, float] = spec(
        "centre of the box floor", unit="m", default=(0.0, 0.0, 0.0))
    seed: int = spec("random seed of the insertion", default=0, ge=0)
    insert_packing: float = spec("packing fraction of the poured column", default=0.30,
                                 gt=0, le=0.35)
    settle_speed_mps: float = spec("settled when the rms speed falls below this", unit="m/s",
                                   default=0.005, gt=0)
    max_settle_s: float = spec("give up settling after this time", unit="s", default=1.0, gt=0)

    @property
    def footprint_m(self) -> tuple[float, float]:
        root = math.sqrt(self.scale)
        return self.length_m * root, self.width_m * root

    @property
    def n_particles(self) -> int:
        length, width = self.footprint_m
        volume = 4.0 / 3.0 * math.pi * self.radius_m**3
        return max(1, round(PACKING_TABLE_4_5 * length * width * self.height_m / volume))

    @property
    def box_m(self) -> np.ndarray:
        """[xmin, xmax, ymin, ymax, zmin] of the open box."""
        length, width = self.footprint_m
        x, y, z = self.origin_m
        return np.array([x - length / 2, x + length / 2, y - width / 2, y + width / 2, z])


def pour(config: BedConfig) -> np.ndarray:
    """Random non-overlapping centres filling a column over the footprint (stage 1).

    Returns:
        ``[n, 3]`` positions, m, sorted bottom-up, each at least a radius from the walls and floor.
    """
    n = config.n_particles
    r = config.radius_m
    length, width = config.footprint_m
    inner_m2 = max(length - 2.0 * r, 0.0) * max(width - 2.0 * r, 0.0)  # where centres may go
    column_m = n * 4.0 / 3.0 * math.pi * r**3 / (config.insert_packing * max(inner_m2, 1e-30))
    lo = config.box_m[[0, 2, 4]] + r
    hi = np.array([config.box_m[1] - r, config.box_m[3] - r, config.box_m[4] + column_m + r])
    if np.any(hi <= lo):
        raise ValueError(f"a footprint of {length} x {width} m cannot hold spheres of radius {r} m")
    rng = np.random.default_rng(config.seed)
    out = np.empty((n, 3))
    cells = np.maximum(((hi - lo) / (2.0 * r)).astype(np.int64), 1)
    grid = np.full((*cells, 8), -1, np.int64)  # a cell of side < 2d holds at most 8 centres
    placed = 0
    for _ in range(40):
        placed = _insert(lo, hi, 2.0 * r, rng.random((4 * n, 3)), out, placed, grid)
        if placed == n:
            break
    if placed < n:
        raise ValueError(f"random insertion placed {placed} of {n} spheres; lower insert_packing")
    return out[np.argsort(out[:, 2], kind="stable")]


@njit(cache=True)
def _insert(lo, hi, diameter, candidates, out, placed, grid):
    """Random sequential addition of `candidates` (unit cube) with a cell grid; returns the count.

    ``grid[cx, cy, cz, slot]`` holds the indices in `out` of the centres in each cell (-1: free).
    """
    cells = np.array(grid.shape[:3])
    capacity = grid.shape[3]
    for c in range(candidates.shape[0]):
        if placed == out.shape[0]:
            break
        p = lo + candidates[c] * (hi - lo)
        cell = np.minimum(((p - lo) / (hi - lo) * cells).astype(np.int64), cells - 1)
        free = True
        for a in range(max(cell[0] - 1, 0), min(cell[0] + 2, cells[0])):
            for b in range(max(cell[1] - 1, 0), min(cell[1] + 2, cells[1])):
                for k in range(max(cell[2] - 1, 0), min(cell[2] + 2, cells[2])):
                    for s in range(capacity):
                        j = grid[a, b, k, s]
                        if j < 0:
                            break
                        d2 = ((out[j] - p) ** 2).sum()
                        if d2 < diameter * diameter:
                            free = False
        slot = 0
        while free and slot < capacity and grid[cell[0], cell[1], cell[2], slot] >= 0:
            slot += 1
        if not free or slot == capacity:
            continue
        grid[cell[0], cell[1], cell[2], slot] = placed
        out[placed] = p
        placed += 1
    return placed


def bed_height_m(position_m: np.ndarray, box_m) -> float:
    """Bed height above the floor from the centroid: ``2 mean(z - zmin)``.

    For a bed of uniform packing and height h the centres are spread evenly over the height,
    so their mean sits at h/2; unlike the highest sphere it ignores a few rattlers on the top.
    """
    return float(2.0 * np.mean(position_m[:, 2] - box_m[4]))


def packing_fraction(position_m: np.ndarray, radius_m: np.ndarray, box_m) -> float:
    """Solid fraction of the bed: total sphere volume over footprint × :func:`bed_height_m`."""
    xmin, xmax, ymin, ymax, _ = box_m
    height = bed_height_m(position_m, box_m)
    solid_m3 = 4.0 / 3.0 * math.pi * np.sum(radius_m**3)
    return float(solid_m3 / ((xmax - xmin) * (ymax - ymin) * height))


def box_walls(box_m, material: str) -> list[dict]:
    """The floor and four side walls of ``box_m`` as ``dem.walls`` planes (inward normals)."""
    xmin, xmax, ymin, ymax, zmin = (float(v) for v in box_m)
    planes = [((0.0, 0.0, zmin), (0.0, 0.0, 1.0)), ((xmin, 0.0, 0.0), (1.0, 0.0, 0.0)),
              ((xmax, 0.0, 0.0), (-1.0, 0.0, 0.0)), ((0.0, ymin, 0.0), (0.0, 1.0, 0.0)),
              ((0.0, ymax, 0.0), (0.0, -1.0, 0.0))]
    return [{"type": "plane", "point_m": list(p), "normal": list(n), "material": material}
            for p, n in planes]


def solver_source_hash() -> str:
    """sha256 of the DEM package's source files (``dem/*.py``, in name order)."""
    digest = hashlib.sha256()
    for path in sorted(Path(__file__).resolve().parent.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def cache_key(config: BedConfig, physics: dict) -> str:
    """sha256 of the bed parameters, the physics that settles it and the solver's source."""
    text = json.dumps({"bed": dump(config), "physics": physics, "solver": solver_source_hash()},
                      sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def settle_block(config: BedConfig, position_m: np.ndarray, particles_file: str,
                 physics: dict) -> dict:
    """The ``dem:`` block that lets the poured column `position_m` (saved to `particles_file`)
    settle in its box, with the ``gravity_mps2``, ``restitution_mode``, ``materials`` and
    ``pairs`` of `physics`."""
    radius = np.full(len(position_m), config.radius_m)
    np.savez(particles_file, position_m=position_m, radius_m=radius,
             material=np.full(len(position_m), config.material))
    return {**physics, "dt_s": "auto", "dt_factor": SETTLE_DT_FACTOR,
            "particles": {"file": str(particles_file)},
            "walls": box_walls(config.box_m, config.wall_material)}


def settling_physics(dem=None) -> dict:
    """Gravity, restitution mode, materials and pairs for settling: those of `dem` (a
    ``DemConfig`` or a plain ``dem:`` mapping) or, if None, table 4.16."""
    if dem is None:
        return {"gravity_mps2": [0.0, 0.0, -9.81], "restitution_mode": "exact",
                "materials": TABLE_4_16_MATERIALS, "pairs": TABLE_4_16_PAIRS}
    raw = dem if isinstance(dem, dict) else dump(dem)
    physics = {k: raw[k] for k in ("materials", "pairs") if k in raw}
    physics["gravity_mps2"] = list(raw.get("gravity_mps2", (0.0, 0.0, -9.81)))
    physics["restitution_mode"] = raw.get("restitution_mode", "exact")
    return physics


def translational_energy_J(state) -> float:
    """Translational kinetic energy of all particles, J (what LIGGGHTS's ``ke`` reports)."""
    return float(0.5 * np.sum(state.mass_kg * np.sum(state.velocity_mps**2, axis=1)))


def settle(sim, config: BedConfig, check_every_s: float = 0.005, progress: bool = False) -> float:
    """Step `sim` until the rms speed (from the translational kinetic energy) is below
    ``settle_speed_mps``, after at least the free-fall time of the column, or until
    ``max_settle_s``; returns the simulated time, s.  `progress`: a tqdm bar over simulated
    time (to ``max_settle_s``) showing the rms speed."""
    state = sim.state
    column_m = float(np.max(state.position_m[:, 2]) - config.box_m[4])
    fall_s = math.sqrt(2.0 * column_m / 9.81)
    mass_kg = float(np.sum(state.mass_kg))
    threshold_J = settle_energy_J(config, mass_kg)
    chunk = max(1, round(check_every_s / sim.dt_s))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(config.max_settle_s * 1e3), unit="ms", desc="settling")
    try:
        while sim.time_s < config.max_settle_s:
            sim.step(chunk)
            energy_J = translational_energy_J(sim.state)
            if bar is not None:
                bar.update(round(sim.time_s * 1e3) - bar.n)
                bar.set_postfix(rms_mps=f"{math.sqrt(2.0 * energy_J / mass_kg):.3g}",
                                target=f"{config.settle_speed_mps:g}")
            if sim.time_s >= fall_s and energy_J < threshold_J:
                break
    finally:
        if bar is not None:
            bar.close()
    return sim.time_s


def settle_energy_J(config: BedConfig, total_mass_kg: float) -> float:
    """Kinetic energy below which the bed counts as settled: ``½ M v_settle²``, J."""
    return 0.5 * total_mass_kg * config.settle_speed_mps**2


def make_bed(config: BedConfig | None = None, dem=None, seed: int | None = None,
             cache_dir: Path | str | None | Literal["default"] = "default",
             path: str = "dem.particles.bed", progress: bool = False) -> dict[str, np.ndarray]:
    """A settled bed: pour, settle with the core solver, cache (see the module docstring).

    Args:
        config: bed parameters (default: table 4.5, 187,500 spheres of 1 mm).
        dem: the scenario's ``DemConfig`` (or plain ``dem:`` mapping) whose gravity, restitution
            mode, materials and pairs settle the bed; they must define ``config.material`` and
            ``config.wall_material``. None: table 4.16 with Al 6061-T6 walls.
        seed: overrides ``config.seed``.
        cache_dir: where settled beds are kept (None: no cache; "default":
            :data:`DEFAULT_CACHE_DIR`, read at call time).
        path: key path of the bed block, for error messages.
        progress: show a progress bar while settling.

    Returns:
        ``{"position_m": [N, 3], "radius_m": [N], "material": [N] names, "box_m": [5],
        "settle_time_s": scalar}``.
    """
    import dataclasses
    import tempfile

    from dem.simulation import Simulation

    config = config or BedConfig()
    if seed is not None:
        config = dataclasses.replace(config, seed=int(seed))
    physics = settling_physics(dem)
    for key in ("material", "wall_material"):
        name = getattr(config, key)
        if name not in physics.get("materials", {}):
            raise InputError(f"{path}.{key}", f"unknown material {name!r}; defined: "
                             f"{', '.join(physics.get('materials', {}))}")
    cached = None if cache_dir is None else cache_file(config, dem, cache_dir)
    if cached is not None:
        if cached.is_file():
            with np.load(cached) as data:
                return {k: data[k] for k in data.files}
    with tempfile.TemporaryDirectory() as tmp:
        raw = settle_block(config, pour(config), str(Path(tmp) / "column.npz"), physics)
        sim = Simulation.from_dict(raw, seed=config.seed, path=f"{path}(settling)")
    settle_time_s = settle(sim, config, progress=progress)
    bed = {
        "position_m": sim.state.position_m.copy(),
        "radius_m": sim.state.radius_m.copy(),
        "material": np.full(sim.n_particles, config.material),
        "box_m": config.box_m,
        "settle_time_s": np.array(settle_time_s),
    }
    if cached is not None:
        # processes settling the same bed at once each write their own temporary file: the
        # last rename leaves a whole bed (the same one: settling is seeded)
        atomic_write(cached, lambda handle: np.savez(handle, **bed))
    return bed


def cache_file(config: BedConfig, dem=None,
               cache_dir: Path | str | Literal["default"] = "default") -> Path:
    """Where :func:`make_bed` keeps the bed of `config` settled with the physics of `dem`."""
    directory = DEFAULT_CACHE_DIR if cache_dir == "default" else Path(cache_dir)
    return directory / f"{cache_key(config, settling_physics(dem))}.npz"


def benchmark_bed_file(n_particles: int, seed: int = 0,
                       cache_dir: Path | str | Literal["default"] = "default",
                       progress: bool = False) -> Path:
    """The cached settled bed of the benchmark's case (a): `n_particles` 1 mm spheres of table
    4.16 in an Al 6061-T6 box 30 mm deep (table 4.5's bed at scale n/187,500), settled first if
    not cached (an hour for 100,000 on two cores: make it with ``python -m dem.beds``).

    Returns:
        The npz (``position_m``, ``radius_m``, ``material``, ``box_m``) for ``--bed``.
    """
    config = BedConfig(scale=n_particles / 187_500, seed=seed)
    file = cache_file(config, None, cache_dir)
    if not file.is_file():
        make_bed(config, cache_dir=file.parent, progress=progress)
    return file


def main(argv: list[str] | None = None) -> dict:
    """``python -m dem.beds``: settle (or find in the cache) a table 4.16 bed; print its figures."""
    import argparse
    import time

    parser = argparse.ArgumentParser(prog="python -m dem.beds", description=main.__doc__)
    parser.add_argument("--particles", type=int, default=187_500,
                        help="particle count (footprint scales with it; default: table 4.5)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cache-dir", default="default",
                        help=f"where beds are cached (default {DEFAULT_CACHE_DIR})")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    file = benchmark_bed_file(args.particles, args.seed, args.cache_dir, progress=True)
    wall_s = time.perf_counter() - started
    with np.load(file) as bed:
        position, radius, box = bed["position_m"], bed["radius_m"], bed["box_m"]
        settle_s = float(bed["settle_time_s"])
    figures = {"file": str(file), "particles": len(radius), "wall_s": wall_s,
               "settle_time_s": settle_s, "bed_height_m": bed_height_m(position, box),
               "packing_fraction": packing_fraction(position, radius, box),
               "footprint_m": [float(box[1] - box[0]), float(box[3] - box[2])]}
    print(json.dumps(figures, indent=1))
    return figures


if __name__ == "__main__":
    main()
