"""Cost of the mesh contacts per step: two Dual-Rasp cutters spinning in a block of particles.

Prints the wall time of ``MeshSet.advance`` + ``MeshSet.add_forces`` per step and per particle,
after a warm-up (JIT compilation timed separately). Usage:

    python benchmarks/bench_mesh_contact.py [--particles 20000] [--steps 200] [--threads 2]
"""

from __future__ import annotations

import argparse
import math
import time

import numba
import numpy as np

from dem.geometry import dual_rasp_cutter
from dem.materials import build_tables
from dem.mesh_contact import MeshSet, MeshWall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=20000)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--threads", type=int, default=numba.config.NUMBA_NUM_THREADS)
    parser.add_argument("--rpm", type=float, default=2000.0)
    args = parser.parse_args()
    numba.set_num_threads(args.threads)
    radius, dt = 5e-4, 5e-6
    tables = build_tables({"ysz": (2.0e11, 0.3, 6000.0), "al6061": (6.9e10, 0.33, 2700.0)},
                          [("ysz", "al6061", 0.6424, 0.154, 0.005)])
    # Simple-cubic block of touching 1 mm spheres, jittered, in a box of side a.
    side = math.ceil(args.particles ** (1 / 3))
    rng = np.random.default_rng(0)
    grid = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = (grid[: args.particles] * 2.0 * radius + rng.uniform(-5e-5, 5e-5, (args.particles, 3)))
    x -= [side * radius, side * radius, side * 2.0 * radius]  # top surface at z = 0
    # The cutters have already bored their way in: no particle inside their swept cylinders.
    outer = 0.0065
    axes = np.array([[-0.005, 0.0], [0.005, 0.0]])
    inside = np.zeros(len(x), bool)
    for axis in axes:
        inside |= (np.hypot(*(x[:, :2] - axis).T) < outer + radius) & (x[:, 2] > -0.008)
    x = x[~inside]
    n = len(x)
    cutter = dual_rasp_cutter()
    walls = [MeshWall.from_trimesh(name, cutter, 1, reach_m=radius) for name in ("left", "right")]
    meshes = MeshSet(walls)
    omega = args.rpm * 2 * math.pi / 60
    # Axes along -z, 10 mm apart, tips 8 mm into the block, counter-rotating, plunging 2 mm/s.
    flip = [0.0, 1.0, 0.0, 0.0]  # 180 degrees about x: cutter axis +z -> -z
    meshes.set_motion("left", [-0.005, 0, 0.022 + 1e-4], flip, [0, 0, -0.002], [0, 0, omega])
    meshes.set_motion("right", [0.005, 0, 0.022 + 1e-4], flip, [0, 0, -0.002], [0, 0, -omega])
    v, w = np.zeros((n, 3)), np.zeros((n, 3))
    r, m = np.full(n, radius), np.full(n, 6000.0 * 4 / 3 * math.pi * radius**3)
    mat, active = np.zeros(n, np.int32), np.ones(n, bool)
    f, t, count, ratio = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n, np.int32), np.zeros(n)

    def step():
        meshes.advance(dt)
        meshes.add_forces(x, v, w, r, m, mat, active, tables.pair_params, dt, f, t, count, ratio)

    start = time.perf_counter()
    step()
    warmup = time.perf_counter() - start
    start = time.perf_counter()
    for _ in range(args.steps):
        step()
    elapsed = time.perf_counter() - start
    touching = int((meshes.history[0] > 0).any(axis=0).sum())
    print(f"particles {n}, cutter faces {len(walls[0].faces)} x 2, threads {args.threads}, "
          f"particles touching a cutter {touching}")
    print(f"warm-up (JIT, first call) {warmup:.2f} s")
    print(f"mesh contacts: {elapsed / args.steps * 1e6:.1f} us/step, "
          f"{elapsed / args.steps / n * 1e9:.2f} ns per particle-step, "
          f"{n * args.steps / elapsed / 1e6:.1f} M particle-steps/s")


if __name__ == "__main__":
    main()
