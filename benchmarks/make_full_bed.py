"""Settle the dissertation's bed (table 4.5: 187,500 spheres of 1 mm, 75 x 75 x 30 mm, table
4.16 materials) into the bed cache, with a progress bar; prints wall time, height and packing.

    nice -n 10 python benchmarks/make_full_bed.py                  # the full bed (hours)
    python benchmarks/make_full_bed.py --particles 20000           # benchmark case (a) beds

Scenarios with ``particles: {bed: {}}`` and table 4.16 physics, and ``dem.beds.benchmark_bed_file``,
then read it from ``cache/beds/`` instead of settling again.
"""

from dem.beds import main

if __name__ == "__main__":
    main()
