"""Memory of the dissertation's bed (issue 3): 187,500 particles with their neighbour structures
fit in 1 GB."""

import math
import os
from pathlib import Path

import numpy as np

from dem.beds import TABLE_4_16_MATERIALS, TABLE_4_16_PAIRS, box_walls
from dem.simulation import Simulation

N = 187_500
R = 0.5e-3


def lattice(n: int, footprint_m: float = 0.075):
    """n spheres in touching columns on a square grid over the footprint (table 4.5's 75 mm),
    overlapping by 1e-4 of the radius so that every lattice contact carries history."""
    pitch = 2 * R * (1 - 1e-4)
    side = int(footprint_m // pitch)
    k = np.arange(n)
    layer, rest = np.divmod(k, side * side)
    row, col = np.divmod(rest, side)
    position = np.stack([col, row, layer], axis=1) * pitch + R * (1 - 1e-4)
    box = [0.0, side * pitch + 0.2 * R, 0.0, side * pitch + 0.2 * R, 0.0]
    return position, box


def arrays_of(obj, seen=None, depth=0):
    """Every numpy array reachable from `obj` through attributes, tuples, lists and dicts of
    objects defined in the dem package, each counted once (by its memory)."""
    seen = {} if seen is None else seen
    if isinstance(obj, np.ndarray):
        base = obj if obj.base is None else obj.base
        if isinstance(base, np.ndarray):
            seen[id(base)] = base.nbytes
        else:
            seen[id(obj)] = obj.nbytes
    elif depth < 6 and isinstance(obj, (tuple, list)):
        for item in obj:
            arrays_of(item, seen, depth + 1)
    elif depth < 6 and isinstance(obj, dict):
        for item in obj.values():
            arrays_of(item, seen, depth + 1)
    elif depth < 6 and type(obj).__module__.startswith("dem."):
        for item in getattr(obj, "__dict__", {}).values():
            arrays_of(item, seen, depth + 1)
        for name in getattr(type(obj), "_fields", ()):  # NamedTuple
            arrays_of(getattr(obj, name), seen, depth + 1)
    return seen


def resident_bytes() -> int:
    """Current resident set size of this process (Linux /proc), bytes."""
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE")


def test_full_bed_with_neighbour_structures_fits_in_1_gb(tmp_path):
    # Issue 3: "the 187,500-particle bed with its neighbour structures fits in 1 GB". The bed
    # is a touching lattice over table 4.5's 75 mm footprint (34 layers: the same count, the
    # same 6 contacts per particle as a settled bed, and seconds to build), with table 4.16
    # materials in its box (floor + 4 walls). Two measures, both after one step:
    # (1) the bytes of every array the Simulation holds (state, neighbour list and reverse
    #     index, pair and plane histories, pair table, scratch), measured 0.166 GB;
    # (2) the growth of the process's resident memory from before the build (the JIT is warmed
    #     up first by a small bed, so compiled code is not counted), measured 0.169 GB, which
    #     also holds the temporaries of the build and numpy's free lists.
    # Bar 1 GB for both (the figure).
    def simulation(n):
        position, box = lattice(n)
        file = tmp_path / f"lattice_{n}.npz"
        np.savez(file, position_m=position, radius_m=np.full(n, R),
                 material=np.full(n, "particle"))
        return Simulation.from_dict({
            "gravity_mps2": [0.0, 0.0, -9.81], "dt_s": 5.0e-6, "materials": TABLE_4_16_MATERIALS,
            "pairs": TABLE_4_16_PAIRS, "particles": {"file": str(file)},
            "walls": box_walls(box, "al6061"), "initial_overlap_ratio": 0.05})

    simulation(5_000).step(2)  # compile (and the parallel path: above 4096 particles)
    before = resident_bytes()
    sim = simulation(N)
    sim.step(1)
    grown = resident_bytes() - before
    held = sum(arrays_of(sim).values())
    assert sim.n_particles == N
    assert sim.state.contact_count.sum() > 5 * N  # ~6 lattice contacts and the walls: a real bed
    print(f"\n187,500 particles: arrays {held / 1e9:.3f} GB, resident growth {grown / 1e9:.3f} GB")
    assert held > N * (3 * 3 * 8)  # at least position, velocity, spin: the count is not empty
    assert held < 1e9
    assert grown < 1e9
    assert math.isfinite(float(sim.state.velocity_mps.sum()))
