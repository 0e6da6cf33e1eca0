"""Ci-size studies and ``twin regress``: trends of §4.4, accounting, mutation checks.

The scoop chain's ci studies run once for the module, seed 0: the same runs ``twin regress``
makes, so `test_regress_passes_on_the_committed_baseline` is ``twin regress`` inside the test
command (the Dual-Rasp collection studies, also registered, are run and compared by their own
test module). The two mutation runs are the 1 g scoop chain (:data:`MUTATED`) with a changed
particle-tool restitution (must move the figures) and with a changed output interval (must not).
All of them share one pool of :data:`JOBS` processes.
"""

import math

import pytest
import yaml

from twin import regress, studies

JOBS = 2
"""Study runs in parallel (CI has 2 cores)."""

MUTATED = "scoop_1g"
"""The scoop chain of the mutation checks."""

needs_baseline = pytest.mark.skipif(
    not regress.BASELINE_FILE.is_file(),
    reason="regress/baseline.json not measured yet (twin regress --update)")


MUTATIONS = {"restitution": "dem.pairs.1.restitution=0.9",  # e_pt 0.5 -> 0.9 (table 4.40 top)
             "record_every": "twin.coupling.record_every=7"}  # recording every 7 steps, not 10


@pytest.fixture(scope="module")
def runs():
    # the scoop studies at seed 0 and the two mutations, all in one pool of JOBS processes (the
    # collection studies run in tests/test_collection_studies.py, which compares them)
    names = list(studies.CI_STUDIES)
    points = [(name, 0, []) for name in names] + [(MUTATED, 0, [o]) for o in MUTATIONS.values()]
    results = regress.run_points(points, JOBS, regress.run_study)
    return dict(zip(names + list(MUTATIONS), results))


@pytest.fixture(scope="module")
def chains(runs):
    return {name: runs[name] for name in studies.CI_STUDIES}


@pytest.fixture(scope="module")
def mutated(runs):
    return {kind: regress.figures_of(MUTATED, runs[kind]) for kind in MUTATIONS}


@pytest.fixture(scope="module")
def baseline():
    return regress.load_baseline(regress.BASELINE_FILE)


def test_generated_scenarios_are_up_to_date(tmp_path):
    # The library files are the generator's output (one template per study, explicit files).
    for path in studies.write_scenarios(tmp_path):
        committed = studies.SCENARIO_DIR / path.name
        assert committed.is_file(), f"{path.name} not in scenarios/: run python -m twin.studies"
        assert yaml.safe_load(committed.read_text()) == yaml.safe_load(path.read_text()), path.name


def test_ci_scenarios_keep_resolution_gamma():
    # eq. 4.22: Γ = L_min / D_max >= 2.5 with L_min the 6 mm scoop height (table 4.38).
    for size in studies.SCOOP_SIZES.values():
        assert 0.006 / (2 * size.radius_m) >= 2.5 - 1e-12


def test_walls_never_cut_the_scoop():
    # The bed channel's and the chamber's walls must never cut the scoop (they would crush the
    # grains it carries): over the whole MuJoCo-only chain at 0.01 g (the largest disturbances)
    # the scoop mesh stays 2 grain radii off every wall plate's box and inside the two planes,
    # and the domain reaches 2 cm behind it and beside it (towards the chamber).
    import mujoco
    import numpy as np

    from dem import geometry
    from dem.schema import load
    from twin.twin_config import TwinConfig
    from twin.twin_run import TwinRun

    raw = studies.scoop_chain_scenario("0p01g", "ci")
    raw["twin"]["gravity_mps2"] = raw["dem"]["gravity_mps2"]  # scales them without a DEM
    run = TwinRun(load(TwinConfig, raw["twin"], "twin"), None)
    clearance = 2 * studies.SCOOP_SIZES["ci"].radius_m
    boxes = {}
    for wall in raw["dem"]["walls"]:
        if wall["type"] == "mesh":
            rotation = np.zeros(9)
            mujoco.mju_quat2Mat(rotation, np.array(wall["quaternion_wxyz"]))
            world = (geometry.build(wall["generator"], wall["params"]).vertices
                     @ rotation.reshape(3, 3).T + wall["position_m"])
            boxes[wall["name"]] = (world.min(axis=0) - clearance, world.max(axis=0) + clearance)
    assert len(boxes) == 6
    planes = {w["name"]: w for w in raw["dem"]["walls"] if w["type"] == "plane"}
    vertices = geometry.curved_scoop().vertices
    cut, low, high = [], np.full(3, np.inf), np.full(3, -np.inf)

    def hook(time_s, steps, n):
        position, quaternion, _, _ = run.coupler.frames()
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, quaternion[0])
        world = vertices @ rotation.reshape(3, 3).T + position[0]
        np.minimum(low, world.min(axis=0), out=low)
        np.maximum(high, world.max(axis=0), out=high)
        for name, (lo, hi) in boxes.items():
            if np.all((world >= lo) & (world <= hi), axis=1).any():
                cut.append((name, time_s))
        for name, plane in planes.items():
            gap = ((world - plane["point_m"]) @ plane["normal"]).min()
            if gap < clearance and name != "ground":
                cut.append((name, time_s))

    run.run(None, hook)
    assert run.data.time >= studies.CHAIN_END_S - 1e-9  # the whole chain, deposit included
    assert not cut, cut[:5]
    domain = raw["dem"]["domain"]
    assert domain["min_m"][0] <= low[0] - 0.02 and domain["max_m"][1] >= high[1] + 0.02, (
        domain, low, high)


@needs_baseline
def test_every_particle_accounted_in_every_phase(chains):
    for name in studies.CI_STUDIES:
        result = chains[name]
        for label, row in result["accounting"].items():
            classes = ("in_scoop", "delivered", "in_flight", "lost", "in_bed")
            assert sum(row[c] for c in classes) == row["total"] == result["n_particles"], (
                name, label, row)
        # the in-scoop count at the end matches the runner's own mass in the carried volume (an
        # independent computation from the same end state and box): the same grains, so to
        # half a grain (the float sum of the masses).
        grain_kg = 3000.0 * 4.0 / 3.0 * math.pi * studies.SCOOP_SIZES["ci"].radius_m ** 3
        in_scoop = result["accounting"]["end"]["in_scoop"]
        assert abs(result["collected_mass_kg"] / grain_kg - in_scoop) <= 0.5, name
        # per-phase losses add up to the total loss
        assert math.isclose(sum(result["loss_pct"].values()), result["total_loss_pct"],
                            abs_tol=1e-6)


@needs_baseline
def test_scoop_loss_rises_as_gravity_falls(chains):
    # §4.4.2: total loss < 5 % at 1 g, ~25 % at 0.1 g, > 95 % at 0.01 g. What the ci chain
    # resolves (docs/studies.md, measured): at 1 g and 0.1 g the disturbance accelerates the
    # scoop at most 1.5 % and 15 % of g (tests/test_studies.py), so no grain is thrown out and
    # both lose at most two grains of their ~20-grain sample (0 over 3 beds each in the
    # working pose since session 5, 0-1 before the deploy-rate change, 0-2 in the home pose);
    # the rise from 1 g to 0.1 g is not resolved at ci size: the 0.1 g loss may fall below
    # the 1 g loss by those two grains at most. At 0.01 g the deposit line (130 % of g) throws
    # grains out: its loss is at least 30 points above both (measured at 1 % stiffness in the
    # working pose: 95.2, 100, 95.8 % over 3 beds; 63-76 % at 1.15 % in the home pose).
    names = ("scoop_1g", "scoop_0p1g", "scoop_0p01g")
    lost = {n: chains[n]["total_loss_pct"] * chains[n]["sample_particles"] / 100 for n in names}
    loss = {n: chains[n]["total_loss_pct"] for n in names}
    for name in names:
        assert chains[name]["sample_particles"] >= 10, name  # the scoop did collect a sample
    for name in names[:2]:
        assert lost[name] <= 2 + 1e-3, (name, lost[name])  # (percentages are rounded)
        assert loss["scoop_0p01g"] - loss[name] >= 30.0, loss
    two_grains = 200.0 / chains["scoop_0p1g"]["sample_particles"]
    assert loss["scoop_0p1g"] >= loss["scoop_1g"] - two_grains - 1e-9, loss


@needs_baseline
def test_regress_passes_on_the_committed_baseline(chains, baseline):
    # twin regress: every scoop figure is in the baseline and within tolerance.
    measured = {}
    for name, result in chains.items():
        measured.update(regress.figures_of(name, result))
    rows = regress.compare(baseline, measured)
    print(regress.format_table(rows))
    assert rows and all(r["ok"] for r in rows), regress.format_table(rows)


@needs_baseline
def test_mutation_of_particle_tool_restitution_fails_regress(mutated, baseline):
    # e_pt 0.5 -> 0.9 (top of the table 4.40 range): grains bounce off the scoop instead of
    # settling in it; the figures must move beyond the seed-scatter tolerance.
    rows = regress.compare(baseline, mutated["restitution"])
    assert rows and any(not r["ok"] for r in rows), regress.format_table(rows)


@needs_baseline
def test_output_interval_does_not_move_regress(mutated, baseline):
    # Recording every 7 MuJoCo steps instead of 10 changes no physics: every figure stays.
    rows = regress.compare(baseline, mutated["record_every"])
    assert rows and all(r["ok"] for r in rows), regress.format_table(rows)


def test_regress_table_flags_a_moved_figure():
    # A figure 50 points off a baseline whose tolerance is 5: MOVED, with the signed change.
    baseline = {"figures": {"scoop_1g.total_loss_pct": {"value": 52.0, "tolerance": 5.0},
                            "scoop_1g.collection_pct": {"value": 30.0, "tolerance": 5.0}}}
    rows = regress.compare(baseline, {"scoop_1g.total_loss_pct": 2.0,
                                      "scoop_1g.collection_pct": 33.0})
    moved = {r["figure"]: r for r in rows}
    assert not moved["scoop_1g.total_loss_pct"]["ok"]
    assert math.isclose(moved["scoop_1g.total_loss_pct"]["delta"], -50.0)
    assert moved["scoop_1g.collection_pct"]["ok"]  # 3 points within a tolerance of 5
    assert regress.format_table(rows).count("MOVED") == 1
    # a figure the baseline lacks (a study registered after it was measured) fails as NEW
    rows = regress.compare(baseline, {"scoop_1g.total_loss_pct": 52.0, "new_study.x_pct": 1.0})
    assert [r["ok"] for r in rows] == [True, False]
    assert regress.format_table(rows).count("NEW") == 1


def test_bad_baseline_is_a_clear_error(tmp_path):
    from dem.errors import InputError

    bad = tmp_path / "baseline.json"
    bad.write_text("{\"figures\": {\"x\": {}}}")
    with pytest.raises(InputError, match="not a baseline file"):
        regress.load_baseline(bad)
    with pytest.raises(InputError, match="no such file"):
        regress.load_baseline(tmp_path / "missing.json")
