"""Coupled-study observables of the gap diagnosis: validation, prediction over seeds or from the
regress baseline, per phase and region rows, and the diagnosis of the example records."""

import json
import math
import statistics
from pathlib import Path

import numpy as np
import pytest

from dem.errors import BlowUpError, InputError
from twin import regress
from twin.cli import EXIT_USER_ERROR, main
from twin.gap import coupled, report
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
    # one more realisation, s sqrt(1 + 1/n), floored by the binomial scatter sqrt(c (1 - c/N))
    # grains (c, N: the seeds' mean lost and sample grains) and one grain, times the seeds' mean
    # 1/N (the samples differ between beds, so this is not sqrt(p (1 - p) / N))
    lost = statistics.fmean(s / 100 * g for s, g in zip(seeds, grains))
    per_grain = statistics.fmean(1 / g for g in grains)
    expected = max(statistics.stdev(seeds) / 100 * math.sqrt(1 + 1 / n),
                   max(math.sqrt(lost * (1 - lost / sample)), 1.0) * per_grain)
    assert loss_sigma == pytest.approx(expected, rel=1e-12)
    grain_g = 1e3 * 3000.0 * 4 / 3 * math.pi * 0.0012**3  # bed grain of the ci chain
    assert mass == pytest.approx(statistics.fmean(grains) * grain_g, rel=1e-12)
    # the sample's mass has no pool: its floor is one grain (the session-5 baseline's samples,
    # 21/24/24 grains, scatter more than that: 1.7 grains x sqrt(4/3) = 2.0)
    assert mass_sigma == pytest.approx(
        max(statistics.stdev(grains) * math.sqrt(1 + 1 / n), 1.0) * grain_g, rel=1e-12)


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
    u, h, note = _coarse_fit(lambda x: 5.0 + (x - centre) @ hess @ (x - centre), 2)
    np.testing.assert_allclose(u, centre, atol=1e-9)
    np.testing.assert_allclose(h, 2 * hess, rtol=1e-9)
    assert note is None
    u, h, note = _coarse_fit(lambda x: 2.0 + 800.0 * (x[0] - 0.81) ** 2, 1)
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
    # 11 of 23 grains lost in the deposit (working pose; 20 of 23 in the former home pose)
    # against 0 of 21-23 in the baseline's seeds: the twin sigma is the one-grain floor
    # 1/22 and the record's 0.02, so z = 0.478 / 0.050 = 9.5 (measured; > 5 with margin)
    assert (top["observable"], top["phase"], top["region"]) == ("loss_by_phase", "deposit", "-")
    assert top["z"] > 5.0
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


def _quadratic_failing(centre, hess, failing):
    """D quadratic in unit space, +inf (a failed twin run) where `failing(u)`."""
    def f(u):
        return math.inf if failing(u) else 5.0 + (u - centre) @ hess @ (u - centre)
    return f


def test_coarse_fit_ignores_failed_points():
    hess = np.array([[300.0, 40.0], [40.0, 90.0]])
    centre = np.array([0.37, 0.62])
    # one corner of the 3 x 3 grid fails (the soft, low-frequency arm): the 8 finite points
    # still hold an exact quadratic, so the vertex and Hessian to round-off
    u, h, note = _coarse_fit(_quadratic_failing(centre, hess, lambda x: x[0] == 0 and x[1] == 1),
                             2)
    np.testing.assert_allclose(u, centre, atol=1e-9)
    np.testing.assert_allclose(h, 2 * hess, rtol=1e-9)
    assert "8 finite of 9" in note
    # 1-D, the best grid point's right neighbour fails: the parabola through the best point
    # and its nearest finite grid points (1.0, 0.5, 0.25 of the 5-point grid) is still exact
    u, h, note = _coarse_fit(lambda x: math.inf if x[0] == 0.75 else
                             2.0 + 800.0 * (x[0] - 0.81) ** 2, 1)
    np.testing.assert_allclose(u, [0.81], atol=1e-9)
    np.testing.assert_allclose(h, [[1600.0]], rtol=1e-9)
    # 4 of 9 finite, fewer than the 6 coefficients: the best finite grid point, no Hessian
    u, h, note = _coarse_fit(_quadratic_failing(centre, hess, lambda x: x[1] > 0 and
                                                not (x[0] == 0.5 and x[1] == 0.5)), 2)
    np.testing.assert_array_equal(u, [0.5, 0.5])
    assert h is None and "best finite grid point" in note
    u, h, note = _coarse_fit(lambda x: math.inf, 2)
    assert u is None and h is None and "all 9 grid points" in note


def _disturbance(raw):
    d = raw["twin"]["effects"]["disturbances"]
    return d["natural_frequency_hz"], d["stiffness_scaling_exponent"]


def _fake_runs(monkeypatch, fails):
    """Replace the study runs by canned figures of the soft-arm record's observables: the
    deposit loss grows as the arm softens at 0.1 g (stiffness ratio (f_n / 3.5)^2 0.1^n), the
    run blows up where `fails(f_n, n, seed)`; returns the (f_n, n, seed) of every call."""
    calls = []

    def run_figures(raw, seed):
        f_n, n = _disturbance(raw)
        calls.append((f_n, n, seed))
        if fails(f_n, n, seed):
            raise BlowUpError(150346, 18.7933, 873, "overlap of 0.821 of the smaller radius")
        ratio = (f_n / 3.5) ** 2 * 0.1**n
        loss = min(100.0, 2.75 / ratio) + 4.0 * (seed - 1)  # 87 % at the true (3.5 Hz, 1.5)
        return {"collection_pct": 36.0 + seed, "sample_particles": 23.0 + seed,
                "loss_ascend_pct": 0.0, "loss_move_to_lander_pct": 0.0,
                "loss_deposit_pct": max(loss, 0.0), "grain_mass_g": 0.0217}

    monkeypatch.setattr(coupled, "run_figures", run_figures)
    return calls


def test_failed_twin_runs_are_reported_and_the_fit_goes_on(monkeypatch, tmp_path):
    # the lead's crash (issue 7): the 2 Hz, n = 1.5 corner of the arm_compliance grid blows up
    # at bed seed 1; the fit must record it and use the other 8 grid points
    calls = _fake_runs(monkeypatch, lambda f_n, n, seed: f_n < 2.5 and n > 1.25 and seed == 1)
    record = load_record(EXAMPLES / "scoop_0p1g_soft_arm")
    result = diagnose([record], effect_names=["arm_compliance"])
    (fit,) = result["effects"]
    (point,) = fit["failed_points"]
    assert point["parameters"] == {"natural_frequency_hz": 2.0,
                                   "stiffness_scaling_exponent": 1.5}
    assert (point["record"], point["scenario"], point["seed"]) == (
        "scoop_0p1g_soft_arm", "scoop_sample_chain_0p1g.yaml", 1)
    assert "blew up at step 150346" in point["error"]
    assert "8 finite of 9" in fit["note"]
    # seed 2 of the failed point is not run: the point has already failed
    assert (2.0, 1.5, 2) not in calls
    assert math.isfinite(fit["deviance"]) and fit["deviance"] < result["nominal"]["deviance"]
    md = report.write(result, tmp_path / "out").read_text()
    assert "Failed twin evaluations" in md
    assert "| arm_compliance | natural_frequency_hz = 2, stiffness_scaling_exponent = 1.5 |" in md
    assert json.loads((tmp_path / "out" / "diagnosis.json").read_text())["effects"][0][
        "failed_points"] == [point]


def test_an_effect_the_twin_cannot_run_is_never_accepted(monkeypatch, tmp_path):
    _fake_runs(monkeypatch, lambda f_n, n, seed: True)
    record = load_record(EXAMPLES / "scoop_0p1g_soft_arm")
    result = diagnose([record], effect_names=["arm_compliance"])
    assert result["verdict"] == "unexplained" and result["effects"] == []
    (e,) = result["unevaluated_effects"]
    assert e["effect"] == "arm_compliance" and "could not be evaluated" in e["reason"]
    assert len(e["failed_points"]) == 9  # every grid point tried once, at its first seed
    assert {p["seed"] for p in e["failed_points"]} == {0}
    md = report.write(result, tmp_path / "out").read_text()
    assert "arm_compliance: could not be evaluated" in md


def test_a_nominal_twin_that_blows_up_is_a_scenario_error(monkeypatch, tmp_path, capsys):
    # conditions away from the ci study: the nominal twin is run, and it blows up
    _fake_runs(monkeypatch, lambda f_n, n, seed: True)
    folder = _record(tmp_path, "scoop_sample_chain_0p1g",
                     "  collected_mass_g: {value: 0.5, sigma: 0.01}\n",
                     "conditions:\n  twin.duration_s: 20.0\n")
    with pytest.raises(InputError) as err:
        diagnose([load_record(folder)], effect_names=["arm_compliance"])
    assert err.value.path.endswith("record.yaml")
    assert "scoop_sample_chain_0p1g.yaml" in err.value.message
    assert "bed seed 0" in err.value.message and "blew up" in err.value.message
    # on the command line: a message and the user-error status, no traceback
    code = main(["gap", "diagnose", str(folder), "--effects", "--out", str(tmp_path / "o")])
    assert code == EXIT_USER_ERROR
    assert "Traceback" not in capsys.readouterr().err


def test_a_run_that_blew_up_is_not_run_again(monkeypatch):
    # run_figures itself: the BlowUpError of the study becomes RunFailed (scenario, seed), and
    # the same scenario and seed is not run again in the session (nor cached on disk)
    count = []

    class Study:
        @staticmethod
        def run_scoop_chain(raw, seed):
            count.append(seed)
            raise BlowUpError(10, 0.5, 3, "NaN in position")

    monkeypatch.setattr(coupled, "_module", lambda kind: Study)
    record = load_record(EXAMPLES / "scoop_0p1g_soft_arm")
    raw = Twin().raw(record, ["twin.effects.disturbances.natural_frequency_hz=2.123"])
    for _ in range(2):
        with pytest.raises(coupled.RunFailed) as err:
            coupled.predict(raw, "scoop_sample_chain_0p1g.yaml", record.observables)
        assert (err.value.scenario, err.value.seed) == ("scoop_sample_chain_0p1g.yaml", 0)
    assert count == [0]
    assert not coupled.cache_file(raw, 0).is_file()
