"""Blind selftest of the sim-to-real diagnosis (issue 7 acceptance) and its statistics."""

import json
import math

import numpy as np
import pytest

from twin.cli import main
from twin.gap import observables, selftest
from twin.gap.records import Signals, Tracks


def test_whittle_deviance_is_calibrated_on_noise():
    # Noise-only record against a silent twin: per bin the deviance has mean 2γ and variance
    # 4(π²/6 - 1) (observables docstring). 40 windows x ~150 bins: the mean of the total is
    # known to ~0.2 %; 3 % allows for the Hann window's residual bin correlation.
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 400.0, 0.01)
    sig = Signals(t, {"scoop_acc_z_mps2": rng.normal(0, 0.01, t.size)},
                  {"scoop_acc_z_mps2": 0.01}, (0.2, 30.0))
    phases = {f"w{k}": (10.0 * k, 10.0 * (k + 1)) for k in range(40)}
    terms = observables.spectrum_terms("r", sig, phases, {"scoop_acc_z_mps2": np.zeros(t.size)})
    dev = sum(x.deviance for x in terms)
    null = sum(x.null_mean for x in terms)
    assert dev == pytest.approx(null, rel=0.03)


def test_track_chi2_is_calibrated_on_noise():
    # Straight ballistic tracks plus position noise σ: the velocity-change χ² of record vs the
    # exact track has 3N degrees of freedom; N = 200 gives a 1σ spread of √(2/600) = 6 %.
    rng = np.random.default_rng(2)
    t = np.arange(41) * 1e-3
    truth, noisy = [], []
    for _ in range(200):
        v = rng.normal(0, 2, 3)
        p = np.outer(t, v) + np.outer(0.5 * t**2, [0, 0, -9.81])
        truth.append(p)
        noisy.append(p + rng.normal(0, 1e-5, p.shape))
    term = observables.tracks_term("r", Tracks([t] * 200, noisy, np.full(200, 1e-3), [], 1e-5),
                                   truth)
    assert term.deviance / term.n_points == pytest.approx(1.0, abs=0.2)


def test_selftest_identifies_every_hidden_truth_blind():
    # One trial per hidden truth (none, each available library effect, outside the library;
    # the two-effect truth, last in the cycle, costs a joint fit and runs in the benchmark):
    # issue 7 asks for >= 90 % identification, "none" >= 90 %, parameters within 20 % and a
    # held-out gap reduction >= 50 % where the effect was found; with one trial each, every
    # trial must pass.
    assert selftest.kinds()[-1] == selftest.TWO
    result = selftest.selftest(trials=len(selftest.kinds()) - 1, seed=3)
    bad = [r for r in result["rows"] if not r["correct"]]
    assert not bad, bad
    assert result["effect_accuracy"] == 1.0 and result["none_accuracy"] == 1.0
    assert result["unexplained_accuracy"] == 1.0
    assert result["max_parameter_error"] < 0.2
    assert result["min_heldout_gap_reduction"] >= 0.5


def test_cli_selftest_json(capsys):
    assert main(["gap", "selftest", "--trials", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("trials", "effect_accuracy", "none_accuracy", "median_parameter_error",
                "median_heldout_gap_reduction"):
        assert key in out
    assert out["trials"] == 1 and out["none_accuracy"] == 1.0
    assert out["effect_accuracy"] is None or math.isfinite(out["effect_accuracy"])


def test_selftest_arm_phases_are_the_scenario_motion_plan():
    # The synthetic accelerometer records carry the phase windows of scoop_sample_chain_1g's
    # motion plan, written to 1 ms.
    from dem.schema import load
    from twin.scenario import load_raw
    from twin.twin_config import TwinConfig
    from twin.twin_run import TwinRun

    raw = load_raw(selftest.ARM_SCENARIO)
    run = TwinRun(load(TwinConfig, raw["twin"], "twin"), None)
    windows = {w.name: [w.start_s, w.end_s] for w in run.plan.windows}
    assert windows.keys() == selftest.ARM_PHASES.keys()
    for name, (start, end) in windows.items():
        assert selftest.ARM_PHASES[name] == pytest.approx([start, end], abs=1e-3)
