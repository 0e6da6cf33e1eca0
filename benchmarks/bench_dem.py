"""DEM throughput, issue cases (a) resting 1 mm bed (table 4.16, dt = 5e-6 s, box of five planes)
and (b, ``--cutter``) a Dual-Rasp pair at 2000 RPM plunging at 2 mm/s into a 20,000-particle bed.

Prints particle-steps per second (wall clock, stepping only, after warm-up) and per CPU second of
this process for 20,000 and 100,000 particles on 1 and 2 threads (``--sizes`` for more, e.g.
200000 to check that the cost per particle-step stays flat), plus the JIT warm-up time and the
peak resident memory.  On a machine shared with other jobs the CPU-second figure is the better
estimate of the per-core rate.  Usage:

    python benchmarks/bench_dem.py [--sizes 20000 100000] [--threads 1 2] [--steps 200]
        [--bed FILE.npz] [--cutter] [--mode exact|tsuji]

Without ``--bed`` each size uses the cached settled bed (``dem.bench.settled_bed``: make the
20,000 bed once with ``nice -n 10 python -m dem.beds --particles 20000``; larger sizes are copies
of it side by side) and falls back to a sagging lattice, named in the output, if none is cached.
"""

from __future__ import annotations

import argparse
import json
import resource

from dem.bench import run_bench, run_bench_cutter


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[20_000, 100_000])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--bed", default=None, help="npz with position_m, radius_m, box_m")
    parser.add_argument("--cutter", action="store_true", help="case (b): 20k bed and cutters")
    parser.add_argument("--mode", default="exact", choices=["exact", "tsuji"],
                        help="restitution mode (tsuji: the damping of LIGGGHTS's hertz model)")
    parser.add_argument("--json", action="store_true", help="one JSON object per line")
    args = parser.parse_args()
    if args.cutter:
        for threads in args.threads:
            result = run_bench_cutter(20_000, threads, args.steps)
            print(json.dumps(result) if args.json else
                  f"cutters: {result['particles']:>7} particles  {threads} thread(s)  "
                  f"{result['steps']} steps in {result['wall_s']:.2f} s wall  "
                  f"{result['particle_steps_per_s'] / 1e6:6.2f} M particle-steps/s wall  "
                  f"{result['particle_steps_per_cpu_s'] / 1e6:6.2f} M per CPU-s  warm-up "
                  f"{result['warmup_s']:.1f} s  touching {result['particles_touching']}",
                  flush=True)
        return
    sizes = [None] if args.bed else args.sizes
    for n in sizes:
        for threads in args.threads:
            result = run_bench(n or 0, threads, args.steps, bed_file=args.bed,
                               restitution_mode=args.mode)
            result["peak_rss_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
            if args.json:
                print(json.dumps(result), flush=True)
                continue
            print(f"{result['particles']:>7} particles  {threads} thread(s)  "
                  f"{result['steps']} steps in {result['wall_s']:.2f} s wall  "
                  f"{result['particle_steps_per_s'] / 1e6:6.2f} M particle-steps/s wall  "
                  f"{result['particle_steps_per_cpu_s'] / 1e6:6.2f} M per CPU-s  "
                  f"warm-up {result['warmup_s']:.1f} s  rebuilds {result['neighbour_rebuilds']}  "
                  f"peak RSS {result['peak_rss_MB']:.0f} MB  {args.mode}  bed {result['bed']}",
                  flush=True)


if __name__ == "__main__":
    main()
