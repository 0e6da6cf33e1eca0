"""Dual-Rasp collection studies (§4.3.2): generated library, sizes, ray casting, the free-flow
shell crossings and guide shares, and the ci-size trends
(accounting, grid cup vs plain cup at 1 % g, the plain cup at 1 g, Earth vs Enceladus).

The trend tests run the three ``CI_STUDIES`` (seed 0, two at a time; about 4.5 CPU-minutes, the
1 g run 2.5 of them), the same runs ``twin regress`` makes; the 1 g and the 1 % g plain-cup runs
then run on as their steady cases (``CI_STEADY``, resting grains frozen) for Earth vs Enceladus.
"""

import math
from functools import partial

import numpy as np
import pytest
import yaml

from dem.beds import BedConfig
from twin import collection_studies as cs
from twin import regress


@pytest.fixture(scope="module")
def ci_runs():
    # the 1 g and the 1 % g plain-cup runs then run on as their steady cases (under "then")
    names = list(cs.CI_STUDIES)
    points = [(name, 0, []) for name in names]
    return dict(zip(names, regress.run_points(points, 2, partial(cs.run_ci_study, steady=True))))


def test_generated_scenarios_are_up_to_date(tmp_path):
    # The library files are the generator's output (python -m twin.collection_studies).
    written = cs.write_scenarios(tmp_path)
    # 2 collection + 5 retention + 2 free flow + 4 speed, 3 sizes; the steady cases: 2 ci
    # collections, 5 ci retention cups, the study 1 g collection and the 5 study retention cups
    assert len(written) == 13 * 3 + 2 + 5 + 1 + 5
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


def test_the_tray_is_the_box_the_bed_settled_in_flush_with_its_nominal_top():
    # dem.beds settles the bed against the planes of BedConfig.box_m; the tray's inner faces
    # are those planes and its tops the nominal bed top (float rounding of the 9-decimal
    # positions only), for every size.
    import mujoco

    from dem import geometry

    for size in cs.SIZES:
        raw = cs.scenario(cs.file_name("retention", size, retention="none"))
        bed = raw["dem"]["particles"]["bed"]
        xmin, xmax, ymin, ymax, floor_z = BedConfig(**bed).box_m
        top = floor_z + bed["height_m"]
        walls = {w["name"]: w for w in raw["dem"]["walls"] if w["name"].startswith("tray_")}
        inner = {"tray_x_min": (0, "max", xmin), "tray_x_max": (0, "min", xmax),
                 "tray_y_min": (1, "max", ymin), "tray_y_max": (1, "min", ymax)}
        assert sorted(walls) == sorted(inner)
        for name, (axis, side, face) in inner.items():
            wall = walls[name]
            rotation = np.zeros(9)
            mujoco.mju_quat2Mat(rotation, np.array(wall["quaternion_wxyz"]))
            vertices = (geometry.build(wall["generator"], wall["params"]).vertices
                        @ rotation.reshape(3, 3).T + wall["position_m"])
            assert getattr(vertices[:, axis], side)() == pytest.approx(face, abs=1e-8), name
            assert vertices[:, 2].max() == pytest.approx(top, abs=1e-8), name
            assert vertices[:, 2].min() < floor_z, name  # reaches under the terrain
            # closed corners: each plate runs past the two plates across it
            other = 1 - axis
            assert vertices[:, other].min() < (xmin, ymin)[other] - 0.001, name
            assert vertices[:, other].max() > (xmax, ymax)[other] + 0.001, name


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
    # The steady continuations too (their frozen grains keep their status).
    runs = {**ci_runs, **{f"{k} then": r["then"] for k, r in ci_runs.items() if "then" in r}}
    for name, r in runs.items():
        acc = r["accounting"]
        assert acc["collected"] + acc["in_flight"] + acc["lost"] + acc["in_bed"] == acc["total"]
        assert acc["classified_once"] == acc["total"] == r["n_particles"], name
        assert acc["out_of_domain"] <= acc["lost"], name
        # the grains in the cup are the retained (collected) and those in transit (in flight)
        assert acc["in_cup"] == acc["collected"] + acc["in_transit"], name
        assert acc["in_transit"] <= acc["in_flight"], name
        assert acc["mobilised"] > 50, name  # the cutters threw grains
        assert r["entered_particles"] >= max(acc["collected"], 1), name  # some reached the cup


def test_the_tray_keeps_the_bed_the_cutters_do_not_throw(ci_runs):
    # Without the tray (terrain plane only) the cutters shook the loose bed over the terrain:
    # of the grains never thrown, 2338 of 2387 (1 % g, 0.55 s) and 2317 of 2898 (1 g, 0.30 s)
    # ended outside the bed's footprint (seed 0, measured). In the tray a grain leaves only over
    # the wall tops, flush with the nominal bed top, which the settled bed overtops (bed height
    # 5.33-5.36 mm of the nominal 5 mm; its highest centres 0.7-0.9 mm above the tops, bed
    # seeds 0-2): surface grains the cutters stir roll over the rim without rising a diameter
    # (measured, seed 0: 179 of 3086 at 1 % g, 117 at 1 g). Demand at most 10 % of the bed
    # (308 grains): room for the seed scatter of a spill of 4-6 %, and a seventh of the
    # terrain-only spread, which fails it 7-fold.
    for name, r in ci_runs.items():
        assert r["accounting"]["off_footprint"] <= 0.10 * r["accounting"]["total"], name


def test_twin_run_collects_what_the_cup_retains(ci_runs):
    # One rule: twin run's collected mass is the mass of the grains the studies count as
    # collected (cannot_leave at the end), its mobilised mass that of their thrown grains
    # (monodisperse grains: count x grain mass); the cup box's mass is reported apart and
    # holds the retained grains and those in transit (the box is the cavity's bounding box,
    # so it may hold a few more).
    grain_kg = 3000.0 * 4.0 / 3.0 * math.pi * cs.SIZES["ci"].radius_m ** 3
    for name, r in ci_runs.items():
        acc = r["accounting"]
        assert r["collected_rule"] == "retained by the cup (cannot_leave)", name
        assert r["collected_mass_kg"] == pytest.approx(acc["collected"] * grain_kg, rel=1e-9)
        assert r["mobilised_mass_kg"] == pytest.approx(acc["mobilised"] * grain_kg, rel=1e-9)
        assert r["in_cup_box_mass_kg"] >= acc["in_cup"] * grain_kg * (1 - 1e-9), name
        assert r["collection_efficiency"] == pytest.approx(acc["collected"] / acc["mobilised"])


def test_grid_cup_holds_more_than_the_plain_cup_at_enceladus_gravity(ci_runs):
    # §4.3.2: the grid retains ~2.3 x the plain cup's share (+130 %). At the ci end (0.55 s, the
    # flow in suspension) no grain in either cup is retained yet by cannot_leave (bed seeds 0-2,
    # the bed in its tray: 0 of 39 / 49 / 54 in the plain cup, 0 of 61 / 71 / 58 in the grid),
    # which bounds what a cup keeps from below (run on until steady, seed 0, the unwalled bed of
    # session 5: the plain cup keeps 14 grains, 10.9 % of the entered, the grid 25, 27.8 %:
    # +154 %; docs/dual_rasp_studies.md). So the cups are compared as the ci run can compare
    # them, by the share of the entered grains each holds at the same instant (held %, in transit
    # included; the order agrees with the steady one, held +123 / +93 / +48 %). At ci size 100-200
    # grains enter, so a grain is worth about 0.7 %: demand only the order, not the size.
    grid, plain = (ci_runs[f"dual_rasp_retention_{cup}"] for cup in ("grid", "none"))
    assert grid["held_pct"] > plain["held_pct"]
    # and the retained grains are a part of the held ones in both cups (the rule's bound)
    for run in (grid, plain):
        assert run["retained_pct"] <= run["held_pct"]


def test_the_cup_entries_are_the_tracked_first_entries(ci_runs):
    # cup_entries lists each entered grain once, at the check that first found it inside: the
    # entries up to each 2 ms check are that check's entered count, the retained entries are
    # the collected of the entered (retained %), and each speed is its velocity's magnitude (6
    # decimals each), in every run with a cup and its run-on.
    runs = [r for run in ci_runs.values() for r in (run, run.get("then")) if r and
            "cup_entries" in r]
    assert len(runs) == 5  # 1 g, the plain and grid cups at 1 % g, and two run-ons
    for run in runs:
        entries, history = run["cup_entries"], np.array(run["cup_history"])
        times = np.array(entries["time_s"])
        assert len(set(entries["grain"])) == len(times) == run["entered_particles"] > 0
        assert np.all(np.diff(times) >= 0) and set(times) <= set(history[:, 0])
        np.testing.assert_array_equal(np.searchsorted(times, history[:, 0], side="right"),
                                      history[:, 2])
        kept = round(run["retained_pct"] * run["entered_particles"] / 100)
        assert sum(entries["retained"]) == kept
        assert min(entries["speed_mps"]) > 0.0  # a grain comes in moving
        velocity = np.array(entries["velocity_mps"])
        np.testing.assert_allclose(np.linalg.norm(velocity, axis=1), entries["speed_mps"],
                                   rtol=0, atol=2e-6)
        # on the cup's axes a grain comes in through the inlet, the cavity's top face, so at its
        # first check, at most 2 ms later, it is still going down: in that time it cannot reach
        # the floor 36 mm below the inlet (6.8 m/s tooth tip: 14 mm) and the side walls, whose
        # normals have no z, do not turn it up; only a strike on another grain could (measured,
        # seed 0: all 169 / 198 / 222 / 150 entries of the runs, the highest -0.017 m/s)
        assert np.mean(velocity[:, 2] < 0.0) >= 0.99


def test_at_earth_gravity_the_plain_cup_keeps_few_of_the_grains_that_enter(ci_runs):
    # Measured (docs/dual_rasp_studies.md). On the unwalled bed (sessions 4-5, seed 0) the
    # guide delivered 55 grains into the plain cup at 1 g, at 3.4-7.0 m/s; each left 15-50 ms
    # later at 1.7-4.3 m/s (e = 0.64), far above the sqrt(2 g Δh) = 0.74 m/s that lifts a grain
    # from the lowest corner over the lowest inlet rim point (27.6 mm higher: the inlet is
    # inclined 40°). With the bed in its tray (session 6, bed seeds 0 / 1 / 2) 162 / 153 / 156
    # grains enter; seed 0 (10 ms samples of the same run, runs/dual_rasp6/long_1g_s0): at most
    # 64 inside at 0.09 s, the last first entry at 0.24 s, 18 inside from 0.23 s to the 0.30 s
    # end, 1 of them retained; a smaller share of the entered held than at 1 % g in every seed
    # (held 11.1 / 8.5 / 10.3 % against 20.9 / 24.3 / 28.4 %). Asserted on seed 0:
    run = ci_runs["dual_rasp_collection_1g"]
    history = run["cup_history"]  # (t, inside, entered so far, retained) every 2 ms
    # the stream into the cup is over: no grain entered first in the last 0.05 s of the run
    # (measured: none in the last 0.06 s)
    end_s = history[-1][0]
    assert max(e for t, _, e, _ in history if t <= end_s - 0.05) == run["entered_particles"]
    # the guide delivers: at least 100 grains (seeds 153-162, mean less 4 sigma = 138; the
    # unwalled bed delivered 47-63, the former quarter-ellipsoid patch 5)
    assert run["entered_particles"] >= 100
    # most leave: the end count is at most a third of the most held at once (measured 18 of at
    # least 64, 28 %; unwalled 4-14 %)
    assert run["accounting"]["in_cup"] <= max(inside for _, inside, _, _ in history) / 3
    assert run["held_pct"] < ci_runs["dual_rasp_retention_none"]["held_pct"]
    # why: they come in far too fast to stay. A grain leaves the cup at rest from its lowest
    # corner from sqrt(2 g 27.6 mm) = 0.74 m/s up; the guide passes on the teeth's throw (6.8 m/s
    # tip) less its bounce: entry speeds relative to the cup, seed 0 (cup_entries, session 18),
    # quartiles 3.76 / 5.18 / 6.19 m/s, the slowest of 169 0.84 m/s. Asserted with room for the
    # seed: nine in ten entries above 0.74 m/s, the median between 3 x that and the tip speed.
    speeds = np.array(run["cup_entries"]["speed_mps"])
    rim_mps = math.sqrt(2 * 9.81 * 0.0276)
    assert np.mean(speeds > rim_mps) >= 0.9
    assert 3 * rim_mps < np.median(speeds) < 6.8


def test_the_steady_cases_are_their_cases_run_on_with_resting_grains_frozen():
    # Each steady case is the library case it continues (every dem and twin key) with a later
    # end and dem.freeze from that case's end at the bed's settle speed, so continuing a run of
    # the case (the fixture: the ci plain cups) is running the steady file from the start.
    # the fixture's steady cases continue its ci studies (retention_none: the 1 % g collection)
    for name, file in cs.CI_STEADY.items():
        ci, base = cs.scenario(cs.CI_STUDIES[name]), cs.scenario(cs.STEADY[file])
        assert (ci["dem"], ci["twin"]) == (base["dem"], base["twin"]), name
    for file, base_file in cs.STEADY.items():
        base, steady = cs.scenario(base_file), cs.scenario(file)
        freeze = steady["dem"].pop("freeze")
        assert steady["dem"] == base["dem"], file
        assert freeze["enabled"] and freeze["start_s"] == base["twin"]["duration_s"], file
        assert freeze["speed_mps"] == base["dem"]["particles"]["bed"]["settle_speed_mps"], file
        assert steady["twin"].pop("duration_s") > base["twin"].pop("duration_s"), file
        assert steady["twin"] == base["twin"], file


def test_earth_collection_exceeds_enceladus_collection_without_retention_features(ci_runs):
    # §4.3.2 (figures 4.42, 4.46): at 1 g the grains settle in the cup, at 1 % g they bounce
    # out of the plain cup. At the ci ends the cups are not steady (1 g retains 1 / 0 / 1 grain,
    # 1 % g none; bed seeds 0-2), so the ci runs run on as their steady cases, the resting
    # grains frozen from the ci end (dem.freeze), to 0.8 s and 5.0 s (fixture, seed 0).
    earth, enceladus = (ci_runs[name]["then"] for name in (
        "dual_rasp_collection_1g", "dual_rasp_retention_none"))
    # steady: no grain entered or left either cup in the last 0.1 s (1 g) / 0.5 s (1 % g)
    # (unfrozen runs, seeds 0-2: the count is final from 0.38-0.42 s and 3.3-4.3 s)
    for run, last_s in ((earth, 0.1), (enceladus, 0.5)):
        end_s = run["cup_history"][-1][0]
        counts = {inside for t, inside, _, _ in run["cup_history"] if t >= end_s - last_s}
        assert counts == {run["accounting"]["in_cup"]}
    # Earth's figure is a lower bound, the grains retained by cannot_leave; Enceladus's an
    # upper bound: every grain in its cup, retained or still rolling (at 1 % g the rule
    # retains them only seconds later: 27 / 20 / 28 of the 31 / 27 / 31 in the cup at 5 s,
    # 29 / 27 / 31 at 8 s, unfrozen, seeds 0-2; no grain entered after 2 s). Counted in
    # grains of the Earth run: Earth above Enceladus by more than one grain (the ci resolution).
    # Measured unfrozen (1 g to 0.8 s, 1 % g at 5 s): 25 retained of 604 thrown against 31 of
    # 1446 in the cup, a gap of 12.0 grains (seed 0), 14 / 526 against 27 / 1429: 4.1 (seed 1),
    # 20 / 616 against 31 / 1431: 6.7 (seed 2); the steady cases, seed 0: 25 / 605 against
    # 29 / 1449, 12.9 grains (docs/dual_rasp_studies.md).
    e, n = earth["accounting"], enceladus["accounting"]
    assert e["collected"] - n["in_cup"] / n["mobilised"] * e["mobilised"] > 1.0


def test_collection_figures_pass_regress_on_the_committed_baseline(ci_runs):
    # twin regress for the Dual-Rasp studies, on the runs above: every figure is in
    # regress/baseline.json and within its seed-scatter tolerance (max(4 sigma, 2 grains)).
    measured = {}
    for name, result in ci_runs.items():
        measured.update(regress.figures_of(name, result))
    rows = regress.compare(regress.load_baseline(regress.BASELINE_FILE), measured)
    assert rows and all(r["ok"] for r in rows), regress.format_table(rows)


def _plate_guide():
    # A flat "guide" facing the focus (origin) at x = -0.05 m, y -0.1..0.1 m, z 0..0.05 m;
    # vertex columns at y = 0.002 m (within 5 mm of the symmetry plane) and rows at z = 0.03 m.
    ys, zs = (-0.1, 0.002, 0.1), (0.0, 0.03, 0.05)
    vertices = np.array([[-0.05, y, z] for y in ys for z in zs])
    faces = []
    for i in range(2):
        for j in range(2):
            a, b, c, d = 3 * i + j, 3 * i + j + 1, 3 * (i + 1) + j, 3 * (i + 1) + j + 1
            faces += [[a, c, b], [b, c, d]]
    return vertices, np.array(faces)


def test_free_flow_counts_each_grain_once_at_its_shell_crossing():
    # 18 grains fly straight out of the focus at 1 m/s, elevations -87..83° every 10° in the
    # symmetry plane (forward = -x); a slow grain hovers across the 20 mm shell (7 crossings
    # outwards) moving straight up; one grain crosses inwards, one is not eligible, one stays
    # inside. Checks every 3 ms: the rays cross at 20 ms between two checks.
    theta = np.radians(np.arange(-87.0, 84.0, 10.0))
    rays = np.stack([-np.cos(theta), np.zeros_like(theta), np.sin(theta)], axis=1)
    n = len(rays) + 4
    crossings = cs.ShellCrossings(n, radius_m=0.020)
    eligible = np.ones(n, bool)
    eligible[-2] = False
    focus = np.zeros(3)
    for t in np.arange(31) * 0.003:
        position = np.zeros((n, 3))
        velocity = np.zeros((n, 3))
        position[:18], velocity[:18] = rays * t, rays
        position[18] = [0.0, 0.0, 0.020 + 0.005 * math.sin(2 * math.pi * t / 0.0125)]
        velocity[18] = [0.0, 0.0, 0.1]
        position[19] = [0.0, 0.0, max(0.030 - t, 0.005)]                      # inwards
        velocity[19] = [0.0, 0.0, -1.0]
        position[20], velocity[20] = rays[9] * t, rays[9]                # not eligible
        position[21] = [0.0, 0.0, 0.010]                                 # stays inside
        crossings.update(position, velocity, focus, eligible)
    assert crossings.counted.tolist() == [True] * 19 + [False] * 3
    # back along the straight path onto the shell: exactly R (float rounding only)
    assert np.linalg.norm(crossings.point_m[:19], axis=1) == pytest.approx(0.020, rel=1e-12)
    assert crossings.velocity_mps[:18] == pytest.approx(rays)

    # The plate subtends elevations 0..45° from the focus in the symmetry plane: the rays at
    # 3, 13, 23, 33, 43° hit it, the hovering grain (90°) does not: 5 of 19 grains, however
    # many checks the hovering grain spent near the shell. With the inlet at (-0.05, 0, 0.08)
    # the 33° and 43° rays hit nearer the inlet (48, 33 mm) than the focus (60, 68 mm); the 23°
    # ray's hit is 4.5 mm nearer the focus. The near-inlet vertices of the plane span 31-45°.
    vertices, faces = _plate_guide()
    counted = crossings.counted
    shares = cs.guide_shares(crossings.point_m[counted], crossings.velocity_mps[counted],
                             vertices, faces, focus, np.array([-0.05, 0.0, 0.08]))
    assert shares["intercepted_pct"] == pytest.approx(100 * 5 / 19, abs=1e-3)
    assert shares["elevation_span_deg"] == pytest.approx((0.0, 45.0))
    assert shares["elevation_plane_pct"] == pytest.approx(100 * 5 / 19, abs=1e-3)
    assert shares["near_inlet_pct"] == pytest.approx(100 * 2 / 19, abs=1e-3)
    assert shares["near_inlet_elevation_span_deg"] == pytest.approx(
        (math.degrees(math.atan2(0.03, 0.05)), 45.0))
    assert shares["near_inlet_elevation_plane_pct"] == pytest.approx(100 * 2 / 19, abs=1e-3)


@pytest.mark.parametrize("argv, words", [
    (["report", "huge", "out"], "invalid choice: 'huge'"),
    (["report", "ci", "out", "two"], "SEEDS must be a whole number >= 1, got 'two'"),
    (["report", "ci", "out", "0"], "got '0'"),
    (["report", "ci", "out", "2", "retentoin"], "'retentoin' is not a study; allowed:"),
])
def test_report_arguments_give_one_line_errors(argv, words, capsys):
    # A bad size, seed count or study name stops before anything runs, with argparse's usage
    # and one error line that names the argument and what is allowed (exit 2), no traceback.
    with pytest.raises(SystemExit) as stop:
        cs.main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert words in err[-1] and "Traceback" not in "".join(err), err
