"""Ci-size studies and ``twin regress``: trends of §4.4, accounting, mutation checks.

The three scoop-chain runs (seed 0) are made once for the module; the two mutation runs are
the 0.1 g chain with a changed particle-tool restitution (must move the figures) and with a
changed output interval (must not). The tests that run chains need the measured baseline
``regress/baseline.json`` and are skipped until it is committed (see docs/studies.md: the ci
chain loses 85 % in the move to lander at 1 g and blows up there at 0.1 and 0.01 g).
"""

import math

import pytest
import yaml

from twin import regress, studies


needs_baseline = pytest.mark.skipif(
    not regress.BASELINE_FILE.is_file(),
    reason="regress/baseline.json not measured yet (python -m twin.regress --update)")


@pytest.fixture(scope="module")
def chains():
    return {name: studies.run_ci_study(name, seed=0) for name in studies.CI_STUDIES}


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


def test_channel_covers_the_scoop_path():
    # The bed channel's plane walls must never cut the scoop (they would crush the grains it
    # carries): over the whole MuJoCo-only chain the scoop mesh stays 2 grain radii inside them.
    import mujoco
    import numpy as np

    from dem.geometry import curved_scoop
    from dem.schema import load
    from twin.twin_config import TwinConfig
    from twin.twin_run import TwinRun

    raw = studies.scoop_chain_scenario("0p01g", "ci")  # the largest disturbances
    raw["twin"]["gravity_mps2"] = raw["dem"]["gravity_mps2"]  # scales them without a DEM
    run = TwinRun(load(TwinConfig, raw["twin"], "twin"), None)
    vertices = curved_scoop().vertices
    extent = []

    def hook(time_s, steps, n):
        position, quaternion, _, _ = run.coupler.frames()
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, quaternion[0])
        world = vertices @ rotation.reshape(3, 3).T + position[0]
        extent.append((world[:, 0].min(), world[:, 0].max()))

    run.run(None, hook)
    x0, x1 = studies.CHANNEL_X_M
    clearance = 2 * studies.SCOOP_SIZES["ci"].radius_m
    assert min(e[0] for e in extent) >= x0 + clearance
    assert max(e[1] for e in extent) <= x1 - clearance


@needs_baseline
def test_every_particle_accounted_in_every_phase(chains):
    for name, result in chains.items():
        for label, row in result["accounting"].items():
            classes = ("in_scoop", "delivered", "in_flight", "lost", "in_bed")
            assert sum(row[c] for c in classes) == row["total"] == result["n_particles"], (
                name, label, row)
        # the in-scoop count at the end matches the runner's own carried-volume mass series (an
        # independent computation); to 2 grains, as its last row is 10 MuJoCo steps earlier.
        grain_kg = 3000.0 * 4.0 / 3.0 * math.pi * studies.SCOOP_SIZES["ci"].radius_m ** 3
        in_scoop = result["accounting"]["end"]["in_scoop"]
        assert abs(result["collected_mass_kg"] / grain_kg - in_scoop) <= 2.0, name
        # per-phase losses add up to the total loss
        assert math.isclose(sum(result["loss_pct"].values()), result["total_loss_pct"],
                            abs_tol=1e-6)


@needs_baseline
def test_scoop_loss_rises_as_gravity_falls(chains):
    # §4.4.2: total loss < 5 % at 1 g, ~25 % at 0.1 g, > 95 % at 0.01 g. At ci size the trend must
    # hold: monotonic, and the Enceladus loss far above the Earth loss (by 30 points at least).
    loss = [chains[n]["total_loss_pct"] for n in ("scoop_1g", "scoop_0p1g", "scoop_0p01g")]
    assert loss[0] <= loss[1] <= loss[2], loss
    assert loss[2] - loss[0] >= 30.0, loss
    for result in chains.values():
        assert result["sample_particles"] >= 10  # the scoop did collect a sample


@needs_baseline
def test_regress_passes_on_the_committed_baseline(chains, baseline):
    measured = {}
    for name, result in chains.items():
        measured.update({f"{name}.{k}": v
                         for k, v in studies.regression_figures(result).items()})
    rows = regress.compare(baseline, measured)
    assert rows and all(r["ok"] for r in rows), regress.format_table(rows)


@needs_baseline
def test_mutation_of_particle_tool_restitution_fails_regress(baseline):
    # e_pt 0.5 -> 0.9 (top of the table 4.40 range): grains bounce off the scoop instead of
    # settling in it; the figures must move beyond the seed-scatter tolerance.
    pair = "dem.pairs.1.restitution=0.9"
    measured = regress.study_figures("scoop_0p1g", 0, [pair])
    rows = regress.compare(baseline, measured)
    assert any(not r["ok"] for r in rows), regress.format_table(rows)


@needs_baseline
def test_output_interval_does_not_move_regress(baseline):
    # Recording every 7 MuJoCo steps instead of 10 changes no physics: every figure stays.
    measured = regress.study_figures("scoop_0p1g", 0, ["twin.coupling.record_every=7"])
    rows = regress.compare(baseline, measured)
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


def test_bad_baseline_is_a_clear_error(tmp_path):
    from dem.errors import InputError

    bad = tmp_path / "baseline.json"
    bad.write_text("{\"figures\": {\"x\": {}}}")
    with pytest.raises(InputError, match="not a baseline file"):
        regress.load_baseline(bad)
    with pytest.raises(InputError, match="no such file"):
        regress.load_baseline(tmp_path / "missing.json")
