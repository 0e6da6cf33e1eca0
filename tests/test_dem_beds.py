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
    assert beds.bed_height_m(grid, box) == pytest.approx(10 * d)
    assert beds.packing_fraction(grid, radius, box) == pytest.approx(math.pi / 6)


def test_bad_bed_input_names_the_key():
    with pytest.raises(InputError, match="bed.insert_packing"):
        load(beds.BedConfig, {"insert_packing": 0.5}, "bed")
    with pytest.raises(InputError, match="bed.radius_m"):
        load(beds.BedConfig, {"radius_m": 0}, "bed")



SETTLE = {"length_m": 0.008, "width_m": 0.008, "height_m": 0.006}  # 427 spheres


def test_make_bed_is_seeded_and_cached(tmp_path, monkeypatch):
    config = load(beds.BedConfig, SETTLE)
    first = beds.make_bed(config, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    again = beds.make_bed(config, cache_dir=tmp_path / "elsewhere")  # settles afresh
    for key in ("position_m", "radius_m", "box_m"):
        assert np.array_equal(first[key], again[key])

    def no_settling(*args, **kwargs):
        raise AssertionError("a cache hit must not settle")

    monkeypatch.setattr(beds, "settle", no_settling)
    hit = beds.make_bed(config, cache_dir=tmp_path)
    for key in ("position_m", "radius_m", "material", "box_m"):
        assert np.array_equal(first[key], hit[key])
    with pytest.raises(AssertionError, match="cache hit"):  # another seed is another bed
        beds.make_bed(config, cache_dir=tmp_path, seed=1)


def test_settled_bed_height_and_packing_are_plausible():
    # 1,600 spheres in a 12 mm (12 d) square box. Frictional monodisperse spheres poured under
    # gravity pack between random loose and random close packing, 0.55-0.64 (Onoda & Liniger
    # 1990, Scott 1960): that must hold in the core of the bed, 2 d away from the walls, the
    # floor and the surface. The whole bed is looser because of the ordered, looser layer at
    # each wall (about -0.05 for a 12 d box), so overall 0.50-0.62.
    config = load(beds.BedConfig, {"length_m": 0.012, "width_m": 0.012, "height_m": 0.010})
    bed = beds.make_bed(config, cache_dir=None)
    position, radius, box = bed["position_m"], bed["radius_m"], bed["box_m"]
    height = beds.bed_height_m(position, box)
    packing = beds.packing_fraction(position, radius, box)
    assert 0.50 < packing < 0.62
    assert position[:, 2].max() < 1.3 * height  # no particle left up in the air
    margin = 4 * config.radius_m
    core = ((np.abs(position[:, 0]) < 0.006 - margin) & (np.abs(position[:, 1]) < 0.006 - margin)
            & (position[:, 2] > margin) & (position[:, 2] < height - margin))
    core_volume = (0.012 - 2 * margin) ** 2 * (height - 2 * margin)
    core_packing = core.sum() * 4 / 3 * math.pi * config.radius_m**3 / core_volume
    assert 0.55 < core_packing < 0.64
    assert float(bed["settle_time_s"]) < config.max_settle_s  # it did come to rest


def test_scenario_bed_block_builds_the_simulation(tmp_path, monkeypatch):
    # `particles: bed:` in a dem block: settled with that block's own materials and pairs.
    from dem.simulation import Simulation

    monkeypatch.setattr(beds, "DEFAULT_CACHE_DIR", tmp_path)
    raw = {
        "materials": {"grain": beds.TABLE_4_16_MATERIALS["particle"],
                      "steel": {"youngs_modulus_Pa": 2.0e11, "poisson_ratio": 0.3,
                                "density_kgm3": 7800.0}},
        "pairs": [{"materials": ["grain", "grain"], "restitution": 0.5, "static_friction": 0.5,
                   "rolling_friction": 0.005},
                  {"materials": ["grain", "steel"], "restitution": 0.5, "static_friction": 0.5,
                   "rolling_friction": 0.005}],
        "particles": {"bed": {**SETTLE, "material": "grain", "wall_material": "steel"}},
    }
    sim = Simulation.from_dict(raw)
    assert sim.n_particles == load(beds.BedConfig, SETTLE).n_particles
    assert len(list(tmp_path.glob("*.npz"))) == 1
    raw["particles"]["bed"]["material"] = "sand"
    with pytest.raises(InputError, match="dem.particles.bed.material"):
        Simulation.from_dict(raw)


def test_benchmark_bed_file_is_the_cached_table_4_16_bed(tmp_path, monkeypatch):
    # The benchmark's case (a) (dem.bench --bed): n spheres of table 4.5's bed at scale
    # n/187,500, settled once into the cache and found there afterwards. Settling is replaced
    # by a no-op here (the real one is tested above); what is checked is the wiring.
    settled = []
    monkeypatch.setattr(beds, "settle", lambda sim, config, **kw: settled.append(1) or 0.0)
    file = beds.benchmark_bed_file(2_000, cache_dir=tmp_path)
    assert file == beds.cache_file(load(beds.BedConfig, {"scale": 2_000 / 187_500}),
                                   None, tmp_path)
    with np.load(file) as bed:
        assert bed["position_m"].shape == (2_000, 3)
        half = 0.075 * math.sqrt(2_000 / 187_500) / 2  # 3.87 mm
        assert bed["box_m"] == pytest.approx([-half, half, -half, half, 0.0], abs=1e-9)
    assert beds.benchmark_bed_file(2_000, cache_dir=tmp_path) == file
    assert len(settled) == 1  # the second call read the cache


def test_cache_key_changes_with_the_bed_the_physics_and_the_solver_code(monkeypatch):
    config = load(beds.BedConfig, SETTLE)
    physics = beds.settling_physics(None)
    key = beds.cache_key(config, physics)
    assert beds.cache_key(config, {**physics, "restitution_mode": "tsuji"}) != key
    assert beds.cache_key(load(beds.BedConfig, {**SETTLE, "seed": 1}), physics) != key
    assert beds.cache_key(load(beds.BedConfig, SETTLE), beds.settling_physics(None)) == key
    monkeypatch.setattr(beds, "solver_source_hash", lambda: "edited contact law")
    assert beds.cache_key(config, physics) != key  # a bed of older code is never reused


def test_tiled_benchmark_bed_mirrors_every_other_copy():
    # dem.bench.tile: plain translated copies put a copy's +x wall layer against the next one's
    # -x layer and the seams give way (the bed slumps); mirrored copies meet their own image at
    # each seam, so the tiled bed stays as settled as the copy.
    from dem import bench

    rng = np.random.default_rng(0)
    position = rng.uniform([-1.0, -1.0, 0.0], [1.0, 1.0, 2.0], size=(50, 3))
    radius = rng.uniform(0.05, 0.1, 50)
    tiled, radii, box = bench.tile(position, radius, [-1.0, 1.0, -1.0, 1.0, 0.0], 3)
    assert box == pytest.approx([-1.0, 5.0, -1.0, 1.0, 0.0])
    np.testing.assert_array_equal(radii, np.tile(radius, 3))
    first, second, third = tiled[:50], tiled[50:100], tiled[100:]
    np.testing.assert_array_equal(first, position)
    np.testing.assert_allclose(second[:, 0], 2.0 - first[:, 0])  # the image across x = 1
    np.testing.assert_array_equal(second[:, 1:], first[:, 1:])
    np.testing.assert_allclose(third, first + [4.0, 0.0, 0.0])
