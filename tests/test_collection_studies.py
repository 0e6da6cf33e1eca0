"""Dual-Rasp collection studies (§4.3.2): generated library, sizes, cup cavity, ray casting,
and the ci-size trends (accounting, grid cup vs plain cup at 1 % g, Earth vs Enceladus).

The trend tests run the three ``CI_STUDIES`` (seed 0, two at a time; about 2-3 minutes on 2
idle cores, 20 minutes on the loaded shared machine), the same runs ``twin regress`` makes.
"""

import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
import yaml

from dem.beds import BedConfig
from twin import collection_studies as cs
from twin import regress


@pytest.fixture(scope="module")
def ci_runs():
    names = list(cs.CI_STUDIES)
    with ProcessPoolExecutor(max_workers=2) as pool:
        return dict(zip(names, pool.map(cs.run_ci_study, names)))


def test_generated_scenarios_are_up_to_date(tmp_path):
    # The library files are the generator's output (python -m twin.collection_studies).
    written = cs.write_scenarios(tmp_path)
    assert len(written) == 13 * 3  # 2 collection + 5 retention + 2 free flow + 4 speed, 3 sizes
    for path in written:
        committed = cs.SCENARIO_DIR / path.name
        assert committed.is_file(), f"{path.name} missing: run python -m twin.collection_studies"
        assert yaml.safe_load(committed.read_text()) == yaml.safe_load(path.read_text()), path.name


def test_sizes_keep_resolution_and_full_is_the_dissertation_bed():
    # eq. 4.22: Γ = tooth length 3 mm / grain diameter >= 2.5; table 4.31: 187,500 grains.
    for size in cs.SIZES.values():
        assert 0.003 / (2 * size.radius_m) >= 2.5 - 1e-12
    full = cs.scenario(cs.file_name("retention", "full", retention="grid"))
    bed = full["dem"]["particles"]["bed"]
    assert BedConfig(**bed).n_particles == 187_500
    assert full["dem"]["materials"]["ysz"]["youngs_modulus_Pa"] == 1.0e8


def test_softening_keeps_the_tooth_impact_overlap_of_the_measured_grain():
    # Hertz peak overlap of a grain struck by the tooth tip (6.5 mm radius) at speed v:
    # δ = (15 m v² / (16 E* √R))^(2/5). E ∝ RPM² keeps δ/R that of E = 0.1 GPa at 10000 RPM
    # (exact up to float rounding), and the DEM step turns the cutter by the same angle.
    def overlap_ratio(speed_rpm, size):
        radius = size.radius_m
        mass = 3000.0 * 4.0 / 3.0 * math.pi * radius**3
        e_star = 1.0 / ((1 - 0.35**2) / cs.youngs_modulus_Pa(size, speed_rpm)
                        + (1 - 0.33**2) / 6.89e10)
        v = speed_rpm * 2 * math.pi / 60 * 0.0065
        return (15 * mass * v**2 / (16 * e_star * math.sqrt(radius))) ** 0.4 / radius

    size = cs.SIZES["ci"]
    reference = overlap_ratio(10000, size)
    assert reference < 0.15  # below dem.blowup_overlap_ratio 0.25 with margin for rebounds
    for rpm in (6000, 2000):
        # within 2 %: the Al wall term of E* is not scaled (E_wall / E_grain > 600)
        assert overlap_ratio(rpm, size) == pytest.approx(reference, rel=0.02)
        angle = rpm * 2 * math.pi / 60 * cs.dem_dt_s(size, rpm)
        assert angle == pytest.approx(10000 * 2 * math.pi / 60 * size.dt_10000rpm_s, rel=1e-12)


def test_cup_cavity_is_the_semi_ellipse_of_table_4_34():
    # Cup frame: x across the 95 mm width, y from the flat wall to the 61 mm apex, z up to the
    # 37 mm inlet; 1 mm walls.
    points = np.array([
        [0.0, 0.030, 0.020],     # middle of the cavity: inside
        [0.0, 0.0595, 0.020],    # 0.5 mm short of the inner apex: inside
        [0.0, 0.0605, 0.020],    # in the apex wall: outside
        [0.046, 0.0015, 0.020],  # corner by the flat wall: inside
        [0.046, 0.030, 0.020],   # beyond the arc at mid length: outside
        [0.0, 0.030, 0.0375],    # above the inlet: outside
        [0.0, 0.030, 0.0005],    # in the floor: outside
    ])
    assert cs.cup_cavity(points).tolist() == [True, True, False, True, False, False, False]


def test_ray_hits_distance_to_a_triangle():
    # Unit right triangle in the plane z = 1, rays from (-0.5, 0.1, 0): at 45° in x-z it hits
    # (0.5, 0.1, 1) at √2, towards (0.2, 0.1, 1) at √1.49; straight up (lands at x = -0.5) and
    # down miss.
    vertices = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    faces = np.array([[0, 1, 2]])
    rays = np.array([[math.sqrt(0.5), 0, math.sqrt(0.5)], [0.7, 0, 1.0], [0, 0, 1.0],
                     [0, 0, -1.0]])
    rays /= np.linalg.norm(rays, axis=1)[:, None]
    hits = cs.ray_hits(np.array([-0.5, 0.1, 0.0]), rays, vertices, faces)
    assert hits[:2] == pytest.approx([math.sqrt(2.0), math.sqrt(1.49)], rel=1e-12)
    assert np.isinf(hits[2:]).all()


def test_every_particle_accounted(ci_runs):
    # collected + in flight + lost + in bed = total, each grain in exactly one class, and the
    # total is the run's particle count; the lost include every grain that left the domain.
    for name, r in ci_runs.items():
        acc = r["accounting"]
        assert acc["collected"] + acc["in_flight"] + acc["lost"] + acc["in_bed"] == acc["total"]
        assert acc["classified_once"] == acc["total"] == r["n_particles"], name
        assert acc["out_of_domain"] <= acc["lost"], name
        assert acc["mobilised"] > 50, name  # the cutters threw grains
        assert r["entered_particles"] >= acc["collected"] > 0, name


def test_grid_cup_retains_more_than_the_plain_cup_at_enceladus_gravity(ci_runs):
    # §4.3.2: the grid retains ~2.3 x the plain cup's share (+130 %). Retention = grains still in
    # the cup at the end over those that entered it. At ci size tens of grains enter, so a grain
    # is worth a few %: demand only the order, not the size of the gain.
    grid = ci_runs["dual_rasp_retention_grid"]["retained_pct"]
    plain = ci_runs["dual_rasp_retention_none"]["retained_pct"]
    assert grid > plain


@pytest.mark.xfail(strict=True, reason=(
    "not resolved at ci size: seed 0 collects 1 of 114 mobilised grains at 1 g (0.88 %) against "
    "6 of 722 at 1 % g (0.83 %), less than one grain apart (on an older bed cache: 1 of 231, "
    "0.43 %); the 10000 RPM flow reaches the cup at 5-10 m/s and bounces out, most "
    "guide-deflected grains land on the terrain in front of the cup: docs/dual_rasp_studies.md. "
    "strict: a pass means the docs must be updated"))
def test_earth_collection_exceeds_enceladus_collection_without_retention_features(ci_runs):
    # §4.3.2: at 1 g the grains settle in the cup; at 1 % g they bounce out of the plain cup.
    # The trend counts only if it is resolved: Earth above Enceladus by more than one grain of
    # the Earth run (a collection of a few grains moves in steps of one grain).
    earth_run = ci_runs["dual_rasp_collection_1g"]
    earth = earth_run["collection_pct"]
    enceladus = ci_runs["dual_rasp_retention_none"]["collection_pct"]
    one_grain_pct = 100.0 / max(earth_run["accounting"]["mobilised"], 1)
    assert earth - enceladus > one_grain_pct


def test_collection_figures_pass_regress_on_the_committed_baseline(ci_runs):
    # twin regress for the Dual-Rasp studies, on the runs above: every figure is in
    # regress/baseline.json and within its seed-scatter tolerance (max(4 sigma, 2 grains)).
    measured = {}
    for name, result in ci_runs.items():
        measured.update(regress.figures_of(name, result))
    rows = regress.compare(regress.load_baseline(regress.BASELINE_FILE), measured)
    assert rows and all(r["ok"] for r in rows), regress.format_table(rows)
