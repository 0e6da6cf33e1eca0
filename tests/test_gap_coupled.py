"""Coupled-study observables of the gap diagnosis: validation, prediction over seeds or from the
regress baseline, per phase and region rows, and the diagnosis of the example records."""

import json
import math
import statistics
from pathlib import Path

import numpy as np
import pytest

from twin import regress
from twin.gap import coupled
from twin.gap.diagnose import Twin, _coarse_fit, diagnose
from twin.gap.records import RecordError, load_record

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "records" / "examples"


def _record(tmp_path, scenario: str, observables: str, conditions: str = "") -> Path:
    folder = tmp_path / "r"
    folder.mkdir(exist_ok=True)
    (folder / "record.yaml").write_text(f"scenario: {scenario}\n{conditions}observables:\n"
                                        f"{observables}")
    return folder


def _error(folder) -> RecordError:
    with pytest.raises(RecordError) as err:
        load_record(folder)
    return err.value


def test_phase_and_region_entries_become_rows(tmp_path):
    folder = _record(tmp_path, "scoop_sample_chain_1g_ci", (
        "  collection_efficiency: {value: 0.4, sigma: 0.05}\n"
        "  loss_by_phase:\n"
        "    ascend: {value: 0.05, sigma: 0.02}\n"
        "    deposit: {value: 0.0, sigma: 0.02}\n"
        "  mass_in_region_g:\n"
        "    chamber: {value: 0.5, sigma: 0.05}\n"))
    obs = load_record(folder).observables
    assert [(o.name, o.phase, o.region) for o in obs] == [
        ("collection_efficiency", "", ""), ("loss_by_phase", "ascend", ""),
        ("loss_by_phase", "deposit", ""), ("mass_in_region_g", "", "chamber")]
    assert {o.probe for o in obs} == {"scoop_chain"}


@pytest.mark.parametrize("scenario, observables, node, words", [
    # unknown observable name for a scoop chain: the entry's line and column (the YAML node
    # at fault, as every record error)
    ("scoop_sample_chain_1g_ci", "  loss_by_region: {value: 0.1, sigma: 0.1}\n", (3, 19),
     "not an observable of scoop_sample_chain_1g_ci.yaml"),
    # the Dual-Rasp study has no phases of loss
    ("dual_rasp_collection_1g_10000rpm_ci",
     "  loss_by_phase:\n    ascend: {value: 0.1, sigma: 0.1}\n", (4, 5),
     "observables: collection_efficiency, collected_mass_g, retention"),
    # scooping is a phase of the chain but no sample is lost in it (the sample is its end)
    ("scoop_sample_chain_1g_ci", "  loss_by_phase:\n    scooping: {value: 0.1, sigma: 0.1}\n",
     (4, 15), "'scooping' is not a phase of this observable"),
    ("dual_rasp_collection_1g_10000rpm_ci",
     "  mass_in_region_g:\n    chamber: {value: 0.1, sigma: 0.1}\n", (4, 14),
     "regions: cup, spilled, bed"),
    # a share is a fraction
    ("scoop_sample_chain_1g_ci", "  total_loss: {value: 6.2, sigma: 0.1}\n", (3, 23),
     "outside [0, 1]"),
    ("scoop_sample_chain_1g_ci", "  total_loss: {value: 0.06, sigma: 0.1, unit: pct}\n", (3, 47),
     "unknown key 'unit'"),
    # no probe and not a coupled study
    ("drop_ysz_150mm", "  collection_efficiency: {value: 0.4, sigma: 0.1}\n", (3, 26),
     "is not a coupled study"),
])
def test_bad_coupled_observables_name_file_line_column(tmp_path, scenario, observables, node,
                                                        words):
    err = _error(_record(tmp_path, scenario, observables))
    assert err.path.endswith(f"record.yaml:{node[0]}:{node[1]}"), err.path
    assert words in err.message, err.message


def test_nominal_conditions_take_the_regress_baseline_seeds(tmp_path):
    # conditions that leave the ci study unchanged (the bed seed is the run's): no run at all
    folder = _record(tmp_path, "scoop_sample_chain_0p01g", (
        "  loss_by_phase:\n    deposit: {value: 0.5, sigma: 0.05}\n"
        "  collected_mass_g: {value: 0.8, sigma: 0.1}\n"),
        "conditions:\n  dem.particles.bed.seed: 5\n")
    record = load_record(folder)
    raw = Twin().raw(record, [])
    runs_before = len(coupled._RUNS)
    (loss, loss_sigma), (mass, mass_sigma) = coupled.predict(raw, record.scenario_path.name,
                                                             record.observables)
    assert len(coupled._RUNS) == runs_before
    stored = regress.load_baseline(regress.BASELINE_FILE)["figures"]
    seeds = stored["scoop_0p01g.loss_deposit_pct"]["seeds"]
    n = len(seeds)
    grains = stored["scoop_0p01g.sample_particles"]["seeds"]
    p, sample = statistics.fmean(seeds) / 100, statistics.fmean(grains)
    assert loss == pytest.approx(p, rel=1e-12)
    # one more realisation, s sqrt(1 + 1/n), floored by the binomial scatter and one grain
    expected = max(statistics.stdev(seeds) / 100 * math.sqrt(1 + 1 / n),
                   math.sqrt(p * (1 - p) / sample), 1 / sample)
    assert loss_sigma == pytest.approx(expected, rel=1e-12)
    grain_g = 1e3 * 3000.0 * 4 / 3 * math.pi * 0.0012**3  # bed grain of the ci chain
    assert mass == pytest.approx(statistics.fmean(grains) * grain_g, rel=1e-12)
    assert mass_sigma == pytest.approx(statistics.stdev(grains) * grain_g * math.sqrt(1 + 1 / n),
                                       rel=1e-12)


def test_changed_conditions_run_the_study_over_seeds(tmp_path):
    # a 20 ms Dual-Rasp run (8 s each): the approach has not reached the bed, the cup is empty
    folder = _record(tmp_path, "dual_rasp_collection_1g_10000rpm_ci", (
        "  collected_mass_g: {value: 0.0, sigma: 0.001}\n"
        "  mass_in_region_g:\n    bed: {value: 8.3, sigma: 0.1}\n"),
        "conditions:\n  twin.duration_s: 0.02\n")
    record = load_record(folder)
    raw = Twin().raw(record, [])
    for seed in range(coupled.SEEDS):  # run them: a cached figure would skip run_figures' work
        coupled.cache_file(raw, seed).unlink(missing_ok=True)
    (cup, cup_sigma), (bed, bed_sigma) = coupled.predict(raw, record.scenario_path.name,
                                                         record.observables)
    runs = [coupled.run_figures(raw, seed) for seed in range(coupled.SEEDS)]  # memoised
    grain_g = runs[0]["grain_mass_g"]
    assert grain_g == pytest.approx(1e3 * 3000.0 * 4 / 3 * math.pi * 0.0006**3, rel=1e-12)
    counts = np.array([r["region_bed_particles"] for r in runs])
    total = np.mean([r["total_particles"] for r in runs])
    assert bed == pytest.approx(counts.mean() * grain_g, rel=1e-12)
    # the bed's grains of all grains: binomial floor sqrt(c (1 - c / N)), at least one grain
    floor = max(math.sqrt(counts.mean() * (1 - counts.mean() / total)), 1.0)
    assert bed_sigma == pytest.approx(max(counts.std(ddof=1) * math.sqrt(4 / 3), floor)
                                      * grain_g, rel=1e-12)
    # nothing reached the cup: the twin's sigma is the one-grain floor, not zero
    assert cup == 0.0 and cup_sigma == pytest.approx(grain_g, rel=1e-12)
    # different beds: the seeds are not one run repeated
    assert len({json.dumps(r, sort_keys=True) for r in runs}) > 1
    # every run is cached on disk under its scenario and seed; another seed has another file
    for seed, figures in enumerate(runs):
        assert json.loads(coupled.cache_file(raw, seed).read_text()) == figures
    assert coupled.cache_file(raw, 0) != coupled.cache_file(raw, 1)


def test_coarse_fit_recovers_a_quadratic_minimum_and_its_curvature():
    # D quadratic in unit space: the model is exact, so vertex and Hessian to round-off
    hess = np.array([[300.0, 40.0], [40.0, 90.0]])
    centre = np.array([0.37, 0.62])
    u, h = _coarse_fit(lambda x: 5.0 + (x - centre) @ hess @ (x - centre), 2)
    np.testing.assert_allclose(u, centre, atol=1e-9)
    np.testing.assert_allclose(h, 2 * hess, rtol=1e-9)
    u, h = _coarse_fit(lambda x: 2.0 + 800.0 * (x[0] - 0.81) ** 2, 1)
    np.testing.assert_allclose(u, [0.81], atol=1e-9)
    np.testing.assert_allclose(h, [[1600.0]], rtol=1e-9)


def test_soft_arm_record_shows_a_significant_gap_in_the_deposit():
    # a twin run with the hidden softer arm (k ∝ g^1.5) against the nominal (k ∝ g) at 0.1 g;
    # the nominal comes from the regress baseline: nothing is run
    record = load_record(EXAMPLES / "scoop_0p1g_soft_arm")
    result = diagnose([record], effect_names=[])
    assert result["nominal"]["significant"]
    assert result["verdict"] == "significant gap (no effect fitted)"
    top = result["where"][0]
    # 20 of 23 grains lost in the deposit against 0-1 of ~22 in the baseline's seeds: the
    # twin sigma is the one-grain floor 1/21.7, so z ~ 0.85 / 0.05 ~ 17 (> 10 with margin)
    assert (top["observable"], top["phase"], top["region"]) == ("loss_by_phase", "deposit", "-")
    assert top["z"] > 10.0
    # the sample itself (how much the scoop took) is within the scatter: the gap is in the
    # deposit, not in the scooping
    rest = {r["observable"]: r["z"] for r in result["where"][1:]}
    assert rest["collected_mass_g"] < 2.0 and rest["collection_efficiency"] < 2.0


def test_nominal_record_gives_no_significant_gap():
    # a nominal twin run on a bed seed the baseline has not seen (seed 3)
    record = load_record(EXAMPLES / "scoop_0p1g_nominal")
    result = diagnose([record])
    assert result["verdict"] == "no significant gap"
    assert result["effects"] == []  # nothing fitted: the effects are not even tried
