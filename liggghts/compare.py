"""Side by side with LIGGGHTS 3.8 on the same inputs (issue 3): COR, settled bed, stepping speed.

Usage (from the repository root; LIGGGHTS on PATH as ``liggghts``)::

    python liggghts/compare.py cor                     # 150 mm YSZ drop, both engines (seconds)
    python liggghts/compare.py bed [--particles 20000] # pour + settle, both engines (long)
    python liggghts/compare.py bench --bed FILE.npz [--steps 2000] [--np 1] [--tile 5]
    python liggghts/compare.py all

Our solver runs in ``tsuji`` restitution mode (eq. 4.9, what LIGGGHTS's ``hertz`` implements).
Both engines start from the same state: the drop from ``liggghts/drop.in``'s state, the bed
from the same poured column (``dem.beds.pour``, exported as a LIGGGHTS data file), the
benchmark from the same settled bed (``--bed``: ``position_m[N,3]``, ``radius_m[N]``,
``box_m`` = [xmin, xmax, ymin, ymax, zmin]). Run output goes to ``liggghts/out/`` (ignored).
Targets: COR within 1 %, bed height and packing fraction within 2 %.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "out"
sys.path.insert(0, str(HERE.parent))

from dem import beds, experiments  # noqa: E402
from dem.schema import load  # noqa: E402

DROP_E = 0.6424  # YSZ on Al 6061-T6, table 4.29 average
DROP_MU = 0.154
DROP_HEIGHT_M = 0.150
DT_S = 5e-6
PARTICLE_DENSITY = 3000.0  # table 4.16


def liggghts(deck: str, variables: dict, np_: int = 1, log: str = "log.lammps") -> str:
    """Run a deck in liggghts/ with ``-var`` settings; returns its screen output."""
    exe = shutil.which("liggghts")
    if exe is None:
        raise RuntimeError("liggghts is not on PATH")
    OUT.mkdir(exist_ok=True)
    command = [exe, "-in", deck, "-log", str(OUT / log)]
    for key, value in variables.items():
        command += ["-var", key, str(value)]
    if np_ > 1:
        command = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(np_)] + command
    done = subprocess.run(command, cwd=HERE, capture_output=True, text=True)
    if done.returncode != 0 or "ERROR" in done.stdout:
        tail = "\n".join((done.stdout + done.stderr).splitlines()[-15:])
        raise RuntimeError(f"liggghts {deck} failed:\n{tail}")
    return done.stdout


# ------------------------------------------------------------------------------------ COR


def cor_liggghts(restitution: float = DROP_E, dt_s: float = DT_S) -> float:
    """Realised COR of the 150 mm drop in LIGGGHTS (liggghts/drop.in)."""
    trace = OUT / "drop.txt"
    liggghts("drop.in", {"e": restitution, "mu": DROP_MU, "dt": dt_s,
                         "vimpact": math.sqrt(2 * experiments.G * DROP_HEIGHT_M),
                         "out": trace}, log="log.drop")
    t_s, z_m, vz_mps = np.loadtxt(trace, skiprows=1, unpack=True)
    z_m = np.concatenate([[0.0005 + 1e-5], z_m])
    vz_mps = np.concatenate([[-math.sqrt(2 * experiments.G * DROP_HEIGHT_M)], vz_mps])
    return experiments.rebound_restitution(z_m, vz_mps, 0.0005)[0]


def cor_ours(restitution: float = DROP_E, dt_s: float = DT_S) -> float:
    """Realised COR of the same drop with our solver in tsuji mode."""
    return experiments.drop_test(restitution, DROP_HEIGHT_M, "ysz", DROP_MU,
                                 restitution_mode="tsuji", dt_s=dt_s).restitution


# ------------------------------------------------------------------------------------ beds


def write_data_file(file: Path, position_m: np.ndarray, radius_m: np.ndarray, box_m,
                    top_m: float) -> None:
    """A LIGGGHTS ``read_data`` file (atom_style granular: id type diameter density x y z)."""
    xmin, xmax, ymin, ymax, zmin = box_m
    lines = ["LIGGGHTS data file written by liggghts/compare.py", "",
             f"{len(radius_m)} atoms", "2 atom types", "",
             f"{xmin:.10g} {xmax:.10g} xlo xhi", f"{ymin:.10g} {ymax:.10g} ylo yhi",
             f"{zmin:.10g} {top_m:.10g} zlo zhi", "", "Atoms", ""]
    lines += [f"{i + 1} 1 {2 * r:.10g} {PARTICLE_DENSITY:g} {x:.12g} {y:.12g} {z:.12g}"
              for i, ((x, y, z), r) in enumerate(zip(position_m, radius_m))]
    file.write_text("\n".join(lines) + "\n")


def box_variables(box_m, data: Path) -> dict:
    xmin, xmax, ymin, ymax, zmin = (float(v) for v in box_m)
    return {"data": data, "xmin": xmin, "xmax": xmax, "ymin": ymin, "ymax": ymax, "zmin": zmin,
            "dt": DT_S}


def read_dump(file: Path) -> tuple[np.ndarray, np.ndarray]:
    """Positions and radii from a LIGGGHTS ``dump custom id type x y z radius ...`` file."""
    lines = file.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS")) + 1
    table = np.array([line.split() for line in lines[start:]], dtype=float)
    return table[:, 2:5], table[:, 5]


def bed_measures(position_m, radius_m, box_m) -> tuple[float, float]:
    return (beds.bed_height_m(position_m, box_m),
            beds.packing_fraction(position_m, radius_m, box_m))


def bed_both(n_particles: int, seed: int = 0) -> dict:
    """Pour the same column in both engines, settle, measure; also saves our bed for ``bench``."""
    config = load(beds.BedConfig, {"scale": n_particles / 187_500, "seed": seed})
    column = beds.pour(config)
    box = config.box_m
    OUT.mkdir(exist_ok=True)
    data = OUT / f"column_{n_particles}.data"
    write_data_file(data, column, np.full(len(column), config.radius_m), box,
                    float(column[:, 2].max()) + 0.01)
    mass = PARTICLE_DENSITY * 4 / 3 * math.pi * config.radius_m**3 * len(column)
    settled = OUT / f"settled_{n_particles}.dump"
    fall_s = math.sqrt(2 * (column[:, 2].max() - box[4]) / experiments.G)
    started = time.perf_counter()
    liggghts("settle.in", {**box_variables(box, data), "out": settled, "t_min": fall_s,
                           "t_max": config.max_settle_s,
                           "ke_stop": beds.settle_energy_J(config, mass)}, log="log.settle")
    liggghts_s = time.perf_counter() - started
    theirs = bed_measures(*read_dump(settled), box)

    from dem.simulation import Simulation

    started = time.perf_counter()
    raw = beds.settle_block(config, column, str(OUT / f"column_{n_particles}.npz"),
                            {**beds.settling_physics(None), "restitution_mode": "tsuji"})
    sim = Simulation.from_dict({**raw, "dt_s": DT_S})
    beds.settle(sim, config)
    ours_s = time.perf_counter() - started
    bed_file = OUT / f"bed_{n_particles}.npz"
    np.savez(bed_file, position_m=sim.state.position_m, radius_m=sim.state.radius_m,
             material=np.full(sim.n_particles, config.material), box_m=box)
    ours = bed_measures(sim.state.position_m, sim.state.radius_m, box)
    return {"height_m": (ours[0], theirs[0]), "packing": (ours[1], theirs[1]),
            "wall_s": (ours_s, liggghts_s), "bed_file": bed_file}


# ------------------------------------------------------------------------------------ bench


def tile_bed(bed_file: Path, copies: int) -> Path:
    """`copies` side-by-side copies of a settled bed along x in one box, every other one mirrored
    (``dem.bench.tile``: a larger bed as settled as the copy, for timing: 5 copies of the 20,000
    bed give the 100,000 case)."""
    from dem.bench import tile

    with np.load(bed_file) as bed:
        tiled, radius, box = tile(bed["position_m"], bed["radius_m"], bed["box_m"], copies)
    out = OUT / f"{bed_file.stem}_m{copies}.npz"
    np.savez(out, position_m=tiled, radius_m=radius,
             material=np.full(len(tiled), "particle"), box_m=box)
    return out


def bench_liggghts(bed_file: Path, steps: int, np_: int = 1) -> tuple[float, float]:
    """Particle-steps per second of LIGGGHTS stepping the settled bed (bench.in): per second of
    its "Loop time", and per CPU second (the CPU time of the LIGGGHTS processes for `steps`
    steps less that of the same deck with none: setup and warm-up cancel; with ranks that
    busy-wait in MPI this counts their waiting too)."""
    with np.load(bed_file) as bed:
        position, radius, box = bed["position_m"], bed["radius_m"], bed["box_m"]
    data = OUT / f"{bed_file.stem}.data"
    write_data_file(data, position, radius, box, float(position[:, 2].max()) + 0.01)
    cpu_s = []
    for n_steps in (0, steps):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        screen = liggghts("bench.in", {**box_variables(box, data), "steps": n_steps}, np_=np_,
                          log="log.bench")
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu_s.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+)",
                       screen)
    wall_s, n_steps, atoms = float(loops[-1][0]), int(loops[-1][1]), int(loops[-1][2])
    return atoms * n_steps / wall_s, atoms * n_steps / (cpu_s[1] - cpu_s[0])


def bench_ours(bed_file: Path, steps: int, threads: int = 1) -> tuple[float, float]:
    """Particle-steps per second of our solver stepping the same bed in tsuji mode (the
    ``twin bench dem --bed`` timing: after a warm-up, stepping only), per second of wall time and
    per CPU second of the process."""
    from dem.bench import run_bench

    result = run_bench(threads=threads, steps=steps, bed_file=str(bed_file),
                       restitution_mode="tsuji")
    return result["particle_steps_per_s"], result["particle_steps_per_cpu_s"]


# ------------------------------------------------------------------------------------ main


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case", choices=["cor", "bed", "bench", "all"])
    parser.add_argument("--particles", type=int, default=20_000)
    parser.add_argument("--bed", type=Path, help="settled bed npz for bench")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--np", type=int, default=1, dest="np_",
                        help="LIGGGHTS MPI ranks and our numba threads")
    parser.add_argument("--tile", type=int, default=1,
                        help="bench on this many copies of the bed side by side along x, "
                             "every other one mirrored (dem.bench.tile)")
    args = parser.parse_args(argv)
    rows = []
    if args.case in ("cor", "all"):
        ours, theirs = cor_ours(), cor_liggghts()
        rows.append(("COR, 150 mm YSZ drop (input 0.6424)", ours, theirs, "1 %"))
    bed_file = args.bed
    if args.case in ("bed", "all"):
        result = bed_both(args.particles)
        rows.append((f"bed height, {args.particles} particles [mm]",
                     result["height_m"][0] * 1e3, result["height_m"][1] * 1e3, "2 %"))
        rows.append(("packing fraction", *result["packing"], "2 %"))
        rows.append(("settling wall time [s]", *result["wall_s"], ""))
        bed_file = bed_file or result["bed_file"]
    if args.case in ("bench", "all"):
        if bed_file is None:
            parser.error("bench needs --bed FILE.npz (or run 'all')")
        if args.tile > 1:
            bed_file = tile_bed(bed_file, args.tile)
        load = os.getloadavg()[0]
        ours = bench_ours(bed_file, args.steps, args.np_)
        theirs = bench_liggghts(bed_file, args.steps, args.np_)
        note = f"load {load:.1f} -> {os.getloadavg()[0]:.1f}"
        where = f"{args.steps} steps, {args.np_} thread(s)/rank(s)"
        rows.append((f"particle-steps/s, {where}", ours[0], theirs[0], note))
        rows.append((f"particle-steps per CPU-s, {where}", ours[1], theirs[1], note))
    print(f"{'quantity':<56} {'ours':>12} {'LIGGGHTS':>12} {'diff':>8}  target")
    for name, ours, theirs, target in rows:
        diff = (ours - theirs) / theirs * 100
        print(f"{name:<56} {ours:>12.6g} {theirs:>12.6g} {diff:>7.2f}%  {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
