"""DEM throughput benchmark (issue case a): a settled 1 mm bed in a box, table 4.16 materials.

The bed is read from ``bed_file`` (``position_m[N,3]``, ``radius_m[N]``, ``box_m`` = [xmin, xmax,
ymin, ymax, zmin], e.g. a ``dem.beds`` cache file, so another engine can be timed on the same
state) or, by default, is the settled benchmark bed of ``dem.beds.benchmark_bed_file`` when it is
cached (``python -m dem.beds --particles 20000``), or k copies of the cached 20,000 bed side by
side along x for k x 20,000 particles, every other one mirrored (``tile``: a settled state of any
size without an hour of settling per size). Particles are renumbered in cell order for memory
locality (LIGGGHTS sorts its atoms likewise). Without a cached bed the benchmark falls back to
touching columns (square lattice, 6 contacts per particle) sagging under gravity onto the floor,
and says so in ``bed``. Timing covers stepping only, after a warm-up call that includes the JIT
compilation (``warmup_s``).
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from dem.beds import box_walls
from dem.simulation import Simulation

TABLE_4_16 = {
    "materials": {
        "particle": {"youngs_modulus_Pa": 1.0e8, "poisson_ratio": 0.35, "density_kgm3": 3000.0},
        "al6061": {"youngs_modulus_Pa": 6.89e10, "poisson_ratio": 0.33, "density_kgm3": 2700.0},
    },
    "pairs": [
        {"materials": ["particle", "particle"], "restitution": 0.5, "static_friction": 0.5,
         "rolling_friction": 0.005},
        {"materials": ["particle", "al6061"], "restitution": 0.5, "static_friction": 0.5,
         "rolling_friction": 0.005},
    ],
}
DT_S = 5.0e-6
"""Table 4.4 time step."""

RADIUS_M = 0.5e-3

TILE_PARTICLES = 20_000
"""Size of the cached settled bed that larger benchmark beds are tiled from."""


def lattice_bed(n: int, radius_m: float = RADIUS_M, height_layers: int = 30):
    """n spheres in touching vertical columns on a square grid, bottom layer on the floor.

    Returns:
        (position_m[n, 3], radius_m[n], box_m[5]) with the box fitted around the columns.
    """
    layers = min(height_layers, n)
    per_layer = math.ceil(n / layers)
    side = math.ceil(math.sqrt(per_layer))
    pitch = 2.0 * radius_m * (1.0 - 1e-4)  # slight overlap: contacts exist from the start
    k = np.arange(n)
    layer, rest = np.divmod(k, side * side)
    row, col = np.divmod(rest, side)
    position = np.stack([col * pitch, row * pitch, radius_m * (1 - 1e-4) + layer * pitch], axis=1)
    position[:, :2] += radius_m
    box = np.array([0.0, side * pitch + 0.2 * radius_m, 0.0, side * pitch + 0.2 * radius_m, 0.0])
    return position, np.full(n, radius_m), box


def cell_order(position_m: np.ndarray, cell_m: float) -> np.ndarray:
    """Permutation listing particles cell by cell (z, then y, then x), so that neighbours in
    space are near in memory; a poured bed is ordered by height only."""
    cells = np.floor((position_m - position_m.min(axis=0)) / cell_m).astype(np.int64)
    return np.lexsort((position_m[:, 0], cells[:, 0], cells[:, 1], cells[:, 2]))


def settled_bed(n: int):
    """The cached settled benchmark bed of about `n` particles (``dem.beds.benchmark_bed_file``),
    or `n` / 20,000 copies of the cached 20,000 bed side by side along x (``tile``).

    Returns:
        (position_m[N, 3], radius_m[N], box_m[5], label), or None if neither is cached.
    """
    from dem.beds import BedConfig, cache_file

    for size, copies in ((n, 1), (TILE_PARTICLES, n // TILE_PARTICLES)):
        file = cache_file(BedConfig(scale=size / 187_500), None)
        if copies >= 1 and size * copies == n and file.is_file():
            break
    else:
        return None
    with np.load(file) as bed:
        position, radius, box = tile(bed["position_m"], bed["radius_m"], bed["box_m"], copies)
    label = f"settled {file.name[:12]}" + (f" x {copies} along x" if copies > 1 else "")
    return position, radius, box, label


def tile(position_m, radius_m, box_m, copies: int):
    """`copies` copies of a bed settled in the box side by side along x in one box, every other
    copy mirrored in x, so that each seam has the same wall layer on both sides.

    Plain copies (each a translate of the first) put a copy's +x wall layer against the next
    one's -x layer: the grains that leaned on the two walls meet at random points, the seams
    give way and the bed slumps (5 plain copies of the 20,000 bed: 4.4 -> 2.4 contacts per
    particle within 500 steps, the inner copies 1.8, a third of the contacts sliding); the
    mirrored seams hold it (4.38 -> 4.40 over 1000 steps, as the single bed's 4.43 -> 4.51), so
    the larger bed is as settled as the tile.

    Returns:
        (position_m[copies N, 3], radius_m[copies N], box_m[5]).
    """
    position_m, box = np.asarray(position_m, dtype=np.float64), np.array(box_m, dtype=np.float64)
    length = box[1] - box[0]
    mirrored = position_m.copy()
    mirrored[:, 0] = box[0] + box[1] - position_m[:, 0]
    position = np.concatenate([(mirrored if k % 2 else position_m) + [k * length, 0.0, 0.0]
                               for k in range(copies)])
    box[1] = box[0] + copies * length
    return position, np.tile(radius_m, copies), box


def build(position_m, radius_m, box_m, dt_s: float = DT_S,
          restitution_mode: str = "exact") -> Simulation:
    """Simulation of the bed with table 4.16 materials in the box's floor and four side walls."""
    with tempfile.TemporaryDirectory() as tmp:
        file = Path(tmp) / "bed.npz"
        np.savez(file, position_m=position_m, radius_m=radius_m,
                 material=np.full(len(radius_m), "particle"))
        return Simulation.from_dict({
            "gravity_mps2": [0.0, 0.0, -9.81], "dt_s": dt_s, "restitution_mode": restitution_mode,
            **TABLE_4_16, "particles": {"file": str(file)}, "walls": box_walls(box_m, "al6061"),
            "initial_overlap_ratio": 0.05})


def run_bench(particles: int = 20_000, threads: int = 1, steps: int = 200,
              bed_file: str | None = None, restitution_mode: str = "exact") -> dict:
    """Time `steps` steps of the resting bed on `threads` threads.

    ``restitution_mode`` ``tsuji`` is the damping LIGGGHTS's ``hertz`` model uses (for timing
    both engines on the same physics); ``exact`` is the default of ``dem.config``.

    Returns:
        JSON-ready dict: particles, threads, steps, wall_s (stepping only, after warm-up),
        particle_steps_per_s, cpu_s (process CPU time of the stepping), particle_steps_per_cpu_s
        (the rate of one fully busy core, less sensitive to other jobs than wall_s), warmup_s,
        neighbour_rebuilds, dt_s, restitution_mode, bed (the file, the cached settled bed, or
        "lattice").
    """
    if bed_file is not None:
        with np.load(bed_file) as data:
            position, radius, box = data["position_m"], data["radius_m"], data["box_m"]
        label = bed_file
    else:
        bed = settled_bed(particles)
        if bed is None:
            position, radius, box = lattice_bed(particles)
            label = (f"lattice (no settled bed cached: python -m dem.beds --particles "
                     f"{min(particles, TILE_PARTICLES)})")
        else:
            position, radius, box, label = bed
    order = cell_order(position, 2.0 * float(np.max(radius)))
    position, radius = position[order], radius[order]
    numba.set_num_threads(int(threads))
    started = time.perf_counter()
    sim = build(position, radius, box, restitution_mode=restitution_mode)
    sim.step(5)
    warmup_s = time.perf_counter() - started
    rebuilds = sim.neighbours.rebuilds
    started, cpu_started = time.perf_counter(), time.process_time()
    sim.step(int(steps))
    wall_s = time.perf_counter() - started
    cpu_s = time.process_time() - cpu_started
    return {
        "particles": sim.n_particles, "threads": int(threads), "steps": int(steps),
        "wall_s": wall_s, "particle_steps_per_s": sim.n_particles * int(steps) / wall_s,
        "cpu_s": cpu_s, "particle_steps_per_cpu_s": sim.n_particles * int(steps) / cpu_s,
        "warmup_s": warmup_s, "neighbour_rebuilds": sim.neighbours.rebuilds - rebuilds,
        "dt_s": sim.dt_s, "restitution_mode": restitution_mode, "bed": label,
    }


def run_bench_cutter(particles: int = 20_000, threads: int = 1, steps: int = 200,
                     speed_rpm: float = 2000.0, plunge_mps: float = 0.002) -> dict:
    """Issue case (b): a Dual-Rasp pair (table 4.3) spinning and plunging into a resting bed.

    The bed is the lattice of case (a) laid 15 layers deep; the two counter-rotating cutters stand
    vertically, axes 15 mm apart (2 mm gap between the 13 mm tooth circles), their tips 8 mm into
    the bed, which has no particles inside their swept cylinders above the tips (they have already
    bored in), so the tips cut into the bed below. Same timing and keys as ``run_bench``, plus
    ``particles_touching``.
    """
    from dem.geometry import dual_rasp_cutter

    position, radius, box = lattice_bed(particles, height_layers=15)
    centre = 0.5 * (box[0] + box[1]), 0.5 * (box[2] + box[3])
    top = float(position[:, 2].max()) + RADIUS_M
    cutter = dual_rasp_cutter()
    outer = 0.0065
    axes = [(centre[0] - 0.0075, centre[1]), (centre[0] + 0.0075, centre[1])]
    layers = np.unique(np.round(position[:, 2], 9))
    tip_z = float(layers[np.searchsorted(layers, top - 0.008)]) + RADIUS_M  # touches a layer
    inside = np.zeros(len(radius), bool)
    for axis in axes:
        inside |= ((np.hypot(position[:, 0] - axis[0], position[:, 1] - axis[1])
                    < outer + RADIUS_M) & (position[:, 2] > tip_z))
    position, radius = position[~inside], radius[~inside]
    numba.set_num_threads(int(threads))
    started = time.perf_counter()
    sim = build(position, radius, box)
    omega = speed_rpm * 2.0 * math.pi / 60.0
    flip = [0.0, 1.0, 0.0, 0.0]  # 180 degrees about x: cutter axis +z -> -z, tip down
    for name, axis, spin in (("left", axes[0], omega), ("right", axes[1], -omega)):
        sim.add_mesh(name, cutter.vertices, cutter.faces, "al6061")
        sim.set_mesh_motion(name, [axis[0], axis[1], tip_z + 0.030], flip,
                            [0.0, 0.0, -plunge_mps], [0.0, 0.0, spin])
    sim.step(5)
    warmup_s = time.perf_counter() - started
    started, cpu_started = time.perf_counter(), time.process_time()
    sim.step(int(steps))
    wall_s = time.perf_counter() - started
    cpu_s = time.process_time() - cpu_started
    touching = int((sim.mesh_set.history[0] > 0).any(axis=0).sum())
    return {
        "particles": sim.n_particles, "threads": int(threads), "steps": int(steps),
        "wall_s": wall_s, "particle_steps_per_s": sim.n_particles * int(steps) / wall_s,
        "cpu_s": cpu_s, "particle_steps_per_cpu_s": sim.n_particles * int(steps) / cpu_s,
        "warmup_s": warmup_s, "dt_s": sim.dt_s, "speed_rpm": speed_rpm,
        "particles_touching": touching,
    }
