"""Seeded bed generation: pour, settle with the core solver, cache on disk."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from dem import beds
from dem.errors import InputError
from dem.schema import load

SMALL = {"scale": 600 / 187_500, "height_m": 0.006}  # 4.2 mm square, 6 mm: ~100 spheres


def test_default_bed_is_the_dissertation_bed():
    # Table 4.5: 187,500 spheres of 1 mm in 75 x 75 x 30 mm; at 20,000 the footprint is 24.5 mm.
    assert beds.BedConfig().n_particles == 187_500
    assert beds.PACKING_TABLE_4_5 == pytest.approx(0.5818, abs=1e-4)
    small = beds.BedConfig(scale=20_000 / 187_500)
    assert small.n_particles == 20_000
    assert small.footprint_m == pytest.approx((0.0245, 0.0245), abs=1e-4)


def test_pour_is_seeded_non_overlapping_and_inside_the_box():
    config = load(beds.BedConfig, SMALL)
    first = beds.pour(config)
    assert np.array_equal(first, beds.pour(config))
    assert not np.array_equal(first, beds.pour(load(beds.BedConfig, {**SMALL, "seed": 1})))
    gaps, _ = cKDTree(first).query(first, k=2)
    assert gaps[:, 1].min() >= 2 * config.radius_m
    xmin, xmax, ymin, ymax, zmin = config.box_m
    r = config.radius_m
    assert first[:, 0].min() >= xmin + r and first[:, 0].max() <= xmax - r
    assert first[:, 1].min() >= ymin + r and first[:, 1].max() <= ymax - r
    assert first[:, 2].min() >= zmin + r


def test_height_and_packing_of_a_simple_cubic_lattice():
    # Spheres on a simple cubic lattice of spacing d fill π/6 = 0.5236 of the box they tile.
    d = 1e-3
    grid = (np.stack(np.meshgrid(*[np.arange(10)] * 3, indexing="ij"), -1).reshape(-1, 3)
            + 0.5) * d
    radius = np.full(len(grid), d / 2)
    box = [0.0, 10 * d, 0.0, 10 * d, 0.0]
    assert beds.bed_height_m(grid, radius, box, 3 * d) == pytest.approx(10 * d)
    assert beds.packing_fraction(grid, radius, box, 3 * d) == pytest.approx(math.pi / 6)


def test_bad_bed_input_names_the_key():
    with pytest.raises(InputError, match="bed.insert_packing"):
        load(beds.BedConfig, {"insert_packing": 0.5}, "bed")
    with pytest.raises(InputError, match="bed.radius_m"):
        load(beds.BedConfig, {"radius_m": 0}, "bed")
