"""The scoop-disturbance sweeps (scenarios/sensitivity_scoop_disturbance_*.yaml): the phase φ of
eq. 4.31 and the envelope ramp of the ci scoop chains, one at a time (docs/studies.md, "What the
disturbance leaves open"). The chains themselves are not run here (about 2 CPU-min a point):
`twin.studies.run_scoop_chain` is replaced by a stand-in that returns chain results."""

import json
import math

import pytest

from dem.errors import InputError
from twin import studies, sweep
from twin.scenario import load_raw, validate

CHAINS = {"1g": "scoop_sample_chain_1g_ci", "0p1g": "scoop_sample_chain_0p1g",
          "0p01g": "scoop_sample_chain_0p01g"}
PHASES = ("scooping", "ascend", "move_to_lander", "deposit")
DISTURBANCES = "twin.effects.disturbances"


def _scenario(chain):
    return validate(load_raw(f"sensitivity_scoop_disturbance_{chain}"), deep=True)


@pytest.mark.parametrize("chain", CHAINS)
def test_the_sweep_plans_the_phases_and_ramps_of_its_ci_chain(chain):
    # Its base is the chain `twin regress` runs (twin.studies.CI_STUDIES), with φ = π on every
    # line and 0.5 s ramps; the points are that chain itself (the baseline of both sets), φ = 0,
    # π/2, 3π/2 on all four lines at once, and ramps of 0.05 s and 2.0 s: the keys that the
    # session-7 runs set by --set (docs/studies.md).
    config = _scenario(chain).blocks["sweep"]
    assert studies.CI_STUDIES[f"scoop_{chain}"] == f"{CHAINS[chain]}.yaml"
    assert config.base == load_raw(CHAINS[chain])
    assert sweep.POINT_RUNNERS[config.runner] is sweep.run_scoop_point
    base = config.base["twin"]["effects"]["disturbances"]
    assert base["envelope_ramp_s"] == 0.5
    assert all(base["phases"][p]["phase_rad"] == math.pi for p in PHASES)
    points = {" ".join(p.labels): p.overrides for p in sweep.plan(config)}
    phase = {label: {f"{DISTURBANCES}.phases.{p}.phase_rad": value for p in PHASES}
             for label, value in (("PH1", 0.0), ("PH2", math.pi / 2), ("PH4", 3 * math.pi / 2))}
    assert points == {"baseline PH3 RA2": {}, **phase,
                      "RA1": {f"{DISTURBANCES}.envelope_ramp_s": 0.05},
                      "RA3": {f"{DISTURBANCES}.envelope_ramp_s": 2.0}}


def fake_chain(raw, seed=0, out_dir=None):
    """Stand-in for twin.studies.run_scoop_chain: results that name the point (loss = 10 x the
    deposit phase's φ + the ramp, %) and the seed (sample grains = 20 + seed)."""
    disturbances = raw["twin"]["effects"]["disturbances"]
    loss = 10.0 * disturbances["phases"]["deposit"]["phase_rad"] + disturbances["envelope_ramp_s"]
    return {"total_loss_pct": loss, "delivered_pct": 100.0 - loss, "retained_pct": 100.0 - loss,
            "collection_pct": 1.0, "sample_particles": 20 + seed,
            "loss_pct": {"ascend": 0.0, "move_to_lander": 0.0, "deposit": loss}}


def test_the_sweep_runs_each_point_as_a_scoop_chain_seeded_by_the_sweep(tmp_path, monkeypatch):
    # Run through `twin sweep`'s own path (an embedded cluster, one worker) with the chain
    # replaced: each point's results are the regress figures of its chain run with the bed
    # seeded by sweep.seed, and the points table lists them per point; the directory is then
    # refused to a sweep of another seed (point ids name the overrides only).
    monkeypatch.setattr(studies, "run_scoop_chain", fake_chain)
    raw = load_raw("sensitivity_scoop_disturbance_0p1g", ["sweep.seed=2", "sweep.workers=1"])
    summary = sweep.run_sweep(validate(raw), tmp_path)
    assert summary["finished"] == summary["points"] == 6 and summary["failed"] == 0
    records = [json.loads(p.read_text()) for p in (tmp_path / "points").glob("*.json")]
    by_label = {" ".join(r["labels"]): r["results"] for r in records}
    assert by_label["RA1"]["total_loss_pct"] == pytest.approx(10 * math.pi + 0.05)
    assert by_label["PH1"]["loss_deposit_pct"] == pytest.approx(0.5)
    assert all(r["sample_particles"] == 22 for r in by_label.values())
    point = next(r for r in records if r["labels"] == ["PH2"])
    written = json.loads((tmp_path / "points" / point["id"] / "results.json").read_text())
    assert written == point["results"]
    table = (tmp_path / "points.md").read_text()
    assert "| RA3 |" in table and f"{10 * math.pi + 2.0:.4f}" in table
    # the same directory with another bed seed: its finished points are not this sweep's
    raw = load_raw("sensitivity_scoop_disturbance_0p1g", ["sweep.seed=1", "sweep.workers=1"])
    with pytest.raises(InputError, match="run with seed 2, scale None; this sweep has seed 1"):
        sweep.run_sweep(validate(raw), tmp_path)


@pytest.mark.parametrize("override, lacks", [
    ("sweep.base=dual_rasp_free_flow_1g_10000rpm_ci.yaml", "motion phases"),
    ("sweep.base.twin.collection_volume=null", "collection_volume"),
])
def test_a_scoop_chain_runner_refuses_a_base_that_is_no_scoop_chain(override, lacks):
    # Each point would otherwise fail only when run (chain_figures reads the scoop phases, the
    # collection volume is the cavity): validate names sweep.runner and what the base lacks.
    raw = load_raw("sensitivity_scoop_disturbance_1g", [override])
    if override.startswith("sweep.base="):
        from twin.scenario import inline_sweep_base
        from twin.studies import SCENARIO_DIR

        inline_sweep_base(raw, SCENARIO_DIR)
    with pytest.raises(InputError) as err:
        validate(raw, deep=True)
    assert err.value.path == "sweep.runner" and lacks in err.value.message
