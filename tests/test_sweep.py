"""Sweeps: deduplicated sensitivity matrices, eq. 4.23-4.27 scoring against the dissertation's
tables, Dask execution with a retried / failing point, and restart without recomputation."""

import json
from pathlib import Path

import numpy as np
import pytest

from dem.schema import load
from twin import sweep
from twin.scenario import load_raw, validate
from twin.sweep_config import SweepConfig

# Rounding: the dissertation prints scores with two decimals, so a correct score is within 0.005
# of the printed one; 0.0051 allows for the binary representation of the printed deltas.
PRINTED = 0.0051

# Table 4.11 (np) and tables 4.8 (velocity magnitude, m/s), 4.9 (elevation, deg), 4.10 (azimuth,
# deg): delta-values, columns average, p25, p50, p75. Rows E_p, nu_p, rho_p, mu_spp, e_pp,
# mu_rpp, mu_spt, e_pt, mu_rpt.
NP_4_11 = [8, 0, 2, 5, 6, 2, 16, 14, 5]
DELTAS_4_8 = [[0.0307, -0.0105, 0.0139, -0.0440], [0.0441, -0.0096, 0.0311, 0.0322],
              [-0.0059, 0.0239, 0.0185, -0.0152], [-0.0069, 0.0156, 0.0123, 0.0564],
              [0.0468, 0.0224, 0.0175, 0.0411], [-0.0167, 0.0232, -0.0103, -0.0011],
              [-0.0624, 0.0090, -0.0315, -0.0188], [0.5110, 0.2829, 0.5339, 0.7530],
              [0.0, 0.0, 0.0, 0.0]]
DELTAS_4_9 = [[-2.8684, 2.5748, 0.9137, 0.0848], [1.0396, -0.6054, 0.4050, 0.0686],
              [0.5768, 0.1496, 0.2206, 0.9162], [1.7208, -4.0828, -2.8452, -3.6408],
              [-0.7692, 1.7724, 2.6568, 8.4191], [-0.0769, -1.1007, -2.6260, -2.3115],
              [1.9876, 1.2440, 1.4642, 2.6399], [5.0007, 5.0415, 0.8724, -0.6285],
              [0.0, 0.0, 0.0, 0.0]]
DELTAS_4_10 = [[2.9520, 6.1195, 2.1060, 3.4887], [0.5070, -3.1248, -0.6976, -1.2183],
               [-0.4206, -2.1094, 0.9089, 2.3878], [0.2791, 2.1425, 4.3977, 7.5670],
               [-0.0081, 6.2147, 8.6385, 9.9232], [-1.6412, -0.0479, -0.8535, 1.4171],
               [5.7518, -0.1287, 0.3523, -0.3998], [-2.8210, 6.4295, 7.4358, 9.2699],
               [0.0, 0.0, 0.0, 0.0]]
SCORES_4_12 = [[0.35, 0.35, 0.34, 0.35], [0.28, 0.26, 0.27, 0.26], [0.25, 0.28, 0.26, 0.26],
               [0.34, 0.35, 0.34, 0.44], [0.36, 0.36, 0.34, 0.35], [0.26, 0.28, 0.26, 0.17],
               [0.62, 0.51, 0.52, 0.51], [1.00, 0.92, 1.00, 1.00], [0.25, 0.25, 0.25, 0.25]]
SCORES_4_13 = [[0.44, 0.42, 0.36, 0.25], [0.21, 0.21, 0.21, 0.17], [0.19, 0.18, 0.19, 0.20],
               [0.32, 0.52, 0.58, 0.39], [0.28, 0.37, 0.56, 0.58], [0.17, 0.24, 0.47, 0.26],
               [0.50, 0.50, 0.59, 0.52], [0.62, 0.75, 0.52, 0.44], [0.25, 0.25, 0.25, 0.25]]
SCORES_4_14 = [[0.42, 0.57, 0.33, 0.37], [0.20, 0.33, 0.19, 0.21], [0.19, 0.28, 0.20, 0.25],
               [0.27, 0.36, 0.42, 0.50], [0.25, 0.57, 0.58, 0.58], [0.26, 0.17, 0.20, 0.21],
               [0.75, 0.42, 0.43, 0.43], [0.58, 0.75, 0.70, 0.73], [0.25, 0.25, 0.25, 0.25]]

# Tables 4.20-4.22 (deltas) and 4.23-4.25 (scores; no FOM_3):
# rows N_t, L_t, O_t, G_t, I_t, V_t, R_t.
DELTAS_4_20 = [[0.0953, 0.0059, 0.0273, 0.0688], [0.0414, 0.0058, -0.0172, -0.0125],
               [0.613, 0.1721, 0.3702, 0.735], [-0.3095, -0.0215, -0.1233, -0.2207],
               [-0.0872, 0.0288, 0.0555, 0.0695], [0.1204, 0.019, 0.0024, 0.0195],
               [2.2641, 4.0577, 4.8818, 5.4878]]
DELTAS_4_21 = [[4.1744, -4.3775, -7.5446, -11.7818], [-0.6249, -0.6245, 0.1619, -0.4458],
               [4.2002, -4.0420, -6.4313, -13.8326], [-16.5935, 28.0107, 44.7027, 70.8518],
               [-37.5796, 5.0006, 7.9674, 24.6536], [7.3395, -7.5735, -12.0302, -18.8817],
               [-10.4275, 16.0571, 22.8675, 46.0630]]
DELTAS_4_22 = [[0.3162, -2.6202, -4.4562, -3.1930], [-0.0895, 2.8135, 0.4555, -4.8849],
               [0.6404, -9.2377, -13.3109, -18.3265], [2.2339, 13.5991, 23.7275, 38.2175],
               [4.1275, -13.2108, -22.0117, -15.7335], [2.0147, 2.7250, 2.1130, -4.1619],
               [-0.4897, 2.1575, 7.5051, 27.4031]]
SCORES_4_23 = [[0.26, 0.17, 0.17, 0.25], [0.17, 0.17, 0.17, 0.17], [0.42, 0.26, 0.28, 0.38],
               [0.30, 0.17, 0.26, 0.26], [0.26, 0.17, 0.25, 0.25], [0.27, 0.17, 0.08, 0.17],
               [0.67, 0.67, 0.67, 0.67]]
SCORES_4_24 = [[0.12, 0.14, 0.14, 0.14], [0.09, 0.09, 0.08, 0.09], [0.12, 0.13, 0.13, 0.15],
               [0.31, 0.50, 0.58, 0.67], [0.58, 0.14, 0.14, 0.28], [0.15, 0.17, 0.17, 0.26],
               [0.18, 0.36, 0.34, 0.55]]
SCORES_4_25 = [[0.11, 0.15, 0.15, 0.11], [0.09, 0.15, 0.09, 0.13], [0.14, 0.31, 0.27, 0.33],
               [0.26, 0.42, 0.50, 0.58], [0.42, 0.41, 0.48, 0.30], [0.25, 0.15, 0.11, 0.12],
               [0.12, 0.14, 0.19, 0.41]]


def _score_table(deltas, kind, nps):
    deltas = np.array(deltas)
    return np.column_stack([sweep.scores(deltas[:, s], kind, nps, (1.0, 1.0, 1.0))
                            for s in range(deltas.shape[1])])


@pytest.mark.parametrize("deltas, kind, printed", [
    (DELTAS_4_8, "velocity", SCORES_4_12),
    (DELTAS_4_9, "angle", SCORES_4_13),
    (DELTAS_4_10, "angle", SCORES_4_14),
], ids=["table_4.12", "table_4.13", "table_4.14"])
def test_scores_reproduce_dem_parameter_tables(deltas, kind, printed):
    computed = _score_table(deltas, kind, NP_4_11)
    if printed is SCORES_4_13:
        # Table 4.13's "average" column is not consistent with table 4.9 under eq. 4.23-4.27:
        # rows 2-8 fit max|Δ| ≈ 8.4 (the largest delta of the whole table, 75th percentile of
        # e_pp) but row 1 (E_p) fits the column's own max 5.0007, so no single FOM_1
        # denominator reproduces it. Every other column of tables 4.12-4.14 and 4.23-4.25
        # matches with the column's max, which is what eq. 4.23 says.
        computed, printed = computed[:, 1:], np.array(printed)[:, 1:]
    np.testing.assert_allclose(computed, printed, atol=PRINTED)


@pytest.mark.parametrize("deltas, kind, printed", [
    (DELTAS_4_20, "velocity", SCORES_4_23),
    (DELTAS_4_21, "angle", SCORES_4_24),
    (DELTAS_4_22, "angle", SCORES_4_25),
], ids=["table_4.23", "table_4.24", "table_4.25"])
def test_scores_reproduce_sampling_system_tables(deltas, kind, printed):
    nps = [None] * len(deltas)  # FOM_3 not used in §4.3.1.4, still W_3 = 1 in eq. 4.27
    np.testing.assert_allclose(_score_table(deltas, kind, nps), printed, atol=PRINTED)


def test_global_tables_are_the_average_columns():
    # table 4.15's velocity column is table 4.12's "average" column; 4.26's is 4.23's
    assert [row[0] for row in SCORES_4_12] == [0.35, 0.28, 0.25, 0.34, 0.36, 0.26, 0.62, 1.00, 0.25]
    assert [row[0] for row in SCORES_4_23] == [0.26, 0.17, 0.42, 0.30, 0.26, 0.27, 0.67]


def test_delta_value_is_trend_change_across_range():
    x = np.array([1e8, 1e9, 1e10])
    # exactly linear -> delta = slope * range
    assert sweep.delta_value(x, 2.0 + 3e-10 * x) == pytest.approx(3e-10 * (1e10 - 1e8), rel=1e-9)
    # least squares, not end points: y = [0, 1, 0] over [0, 1, 2] has zero slope
    assert sweep.delta_value([0, 1, 2], [0, 1, 0]) == pytest.approx(0.0, abs=1e-12)
    assert np.isnan(sweep.delta_value([0, 1, 2], [0, np.nan, 1]))


def _oat(codes_values, base_values):
    return [{"code": code, "field": f"p.{code}", "values": values}
            for code, values in codes_values.items()]


@pytest.mark.parametrize("n_sets, unique", [(9, 19), (7, 15)], ids=["table_4.6", "table_4.18"])
def test_matrix_dedup_counts(n_sets, unique):
    # every set: baseline value first, then two others (tables 4.6-4.7, 4.18-4.19)
    base = {"kind": "dem", "name": "b", "p": {f"S{i}": 0.5 for i in range(n_sets)}}
    sets = [{"code": f"S{i}", "field": f"p.S{i}", "values": [0.5, 0.1, 1.0]} for i in range(n_sets)]
    config = load(SweepConfig, {"base": base, "one_at_a_time": sets}, "sweep")
    points = sweep.plan(config, check=False)
    assert len(points) == unique
    assert points[0].id == "baseline"
    assert points[0].labels == ["baseline"] + [f"S{i}1" for i in range(n_sets)]


# --- end to end on a tiny Dask cluster with MISTRAL points (cheap, deterministic) ---------------

FAIL_ONCE_MASS = 400.0  # this point fails on its first attempt only
ALWAYS_FAIL_MASS = 450.0


def flaky_point(base, overrides, out_dir, seed, scale):
    """run_point, but the mass-400 point fails once and the mass-450 one always; counts calls."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    calls = out / "calls"
    calls.write_text(str(int(calls.read_text()) + 1 if calls.exists() else 1))
    mass = overrides.get("lander.mass_kg")
    if mass == ALWAYS_FAIL_MASS:
        raise RuntimeError("injected permanent failure")
    if mass == FAIL_ONCE_MASS and calls.read_text() == "1":
        raise RuntimeError("injected transient failure")
    return sweep.run_point(base, overrides, out_dir, seed, scale)


@pytest.fixture(scope="module")
def cluster_client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                           dashboard_address=None)
    client = Client(cluster)
    yield client
    client.close()
    cluster.close()


def _sweep_scenario(tmp_path):
    base = load_raw("mistral_enceladus_3leg")
    del base["sweep"]  # the design point only: fast
    raw = {
        "kind": "sweep", "name": "mistral_sensitivity", "reference": "test",
        "sweep": {
            "base": base,
            "one_at_a_time": [
                {"code": "MU", "label": "footpad mu", "field": "lander.footpad_mu",
                 "values": [0.5, 0.75, 1.0], "np": 12},
                {"code": "M", "label": "mass", "field": "lander.mass_kg",
                 "values": [500.0, FAIL_ONCE_MASS, ALWAYS_FAIL_MASS]},
            ],
            "metrics": [{"name": "max sampling force", "kind": "other",
                         "statistics": {"average": "fs_max_N"}}],
        },
    }
    return validate(raw)


def test_sweep_runs_retries_reports_and_resumes(tmp_path, cluster_client):
    scenario = _sweep_scenario(tmp_path)
    out = tmp_path / "sweep"
    summary = sweep.run_sweep(scenario, out, point_function=flaky_point, client=cluster_client)
    # baseline (mu 0.5, 500 kg) + 2 mu + 2 mass = 5 unique points
    assert summary["points"] == 5
    assert summary["finished"] == 4
    assert summary["failed"] == 1
    (failed_id, message), = summary["errors"].items()
    assert "injected permanent failure" in message
    error = json.loads((out / "points" / f"{failed_id}.error.json").read_text())
    assert error["overrides"] == {"lander.mass_kg": ALWAYS_FAIL_MASS}
    # the transient failure was retried once and then stored
    records = {p.name: json.loads(p.read_text()) for p in (out / "points").glob("*.json")
               if not p.name.endswith(".error.json")}
    retried = [r for r in records.values() if r["overrides"] == {"lander.mass_kg": FAIL_ONCE_MASS}]
    assert retried[0]["attempts"] == 2
    # figures come from each point's results.json: F_s,max rises with mu (fig. 2.23: 2 N -> 8 N)
    baseline = json.loads((out / "points" / "baseline.json").read_text())
    assert baseline["results"]["fs_max_N"] == pytest.approx(2.353, abs=0.01)
    scores = (out / "scores_max_sampling_force.csv").read_text().splitlines()
    assert scores[0] == "Parameter,average"
    assert scores[2] == "mass,n/a"  # a missing point makes the trend undefined, not a number

    calls_before = {p.parent.name: p.read_text() for p in out.glob("points/*/calls")}
    again = sweep.run_sweep(scenario, out, point_function=flaky_point, client=cluster_client)
    calls_after = {p.parent.name: p.read_text() for p in out.glob("points/*/calls")}
    # finished points are not recomputed; only the failed one is tried again (twice)
    changed = {k for k in calls_after if calls_after[k] != calls_before[k]}
    assert changed == {failed_id}
    assert int(calls_after[failed_id]) == int(calls_before[failed_id]) + 2
    assert again["finished"] == 4


def test_parameter_expressions_move_several_fields():
    from twin.sweep_config import evaluate

    assert evaluate("(6.5 + x / 2) / 1000", 2) == pytest.approx(0.0075)
    rpm = evaluate("-x * 2 * pi / 60 * cos(radians(45))", 2000)
    assert rpm == pytest.approx(-148.096, abs=1e-3)
    assert evaluate("x", 6) == 6 and isinstance(evaluate("x", 6), int)  # kept as given
    with pytest.raises(Exception, match="only numbers"):
        evaluate("__import__('os').getcwd()", 1)
    base = {"kind": "dem", "name": "b", "w": [{"y": 0.0075}, {"y": -0.0075}]}
    gap = {"code": "DT", "set": {"w.0.y": "(6.5 + x / 2) / 1000", "w.1.y": "-(6.5 + x / 2) / 1000"},
           "values": [2, 6, 10], "baseline": 2}
    config = load(SweepConfig, {"base": base, "one_at_a_time": [gap]}, "sweep")
    points = sweep.plan(config, check=False)
    assert [p.labels for p in points] == [["baseline", "DT1"], ["DT2"], ["DT3"]]
    assert points[1].overrides == {"w.0.y": pytest.approx(0.0095), "w.1.y": pytest.approx(-0.0095)}
    with pytest.raises(Exception, match="exactly one of field, set"):
        load(SweepConfig, {"base": base, "one_at_a_time": [{**gap, "field": "w.0.y"}]}, "sweep")


def test_sweep_on_an_existing_scheduler(tmp_path, cluster_client, capsys):
    from twin import cli

    base = load_raw("mistral_enceladus_3leg")
    del base["sweep"]
    import yaml

    (tmp_path / "s.yaml").write_text(yaml.safe_dump({
        "kind": "sweep", "name": "on_scheduler", "reference": "fig. 2.23",
        "sweep": {"base": base, "factorial": [
            {"field": "lander.footpad_mu", "values": [0.5, 1.0]},
            {"field": "lander.mass_kg", "values": [300.0, 500.0]}]}}))
    address = cluster_client.scheduler.address
    status = cli.main(["sweep", str(tmp_path / "s.yaml"), "--scheduler", address,
                       "--out", str(tmp_path / "out")])
    assert status == 0, capsys.readouterr().err
    # full factorial 2 x 2; (0.5, 500) is the base itself -> 4 unique points, one the baseline
    summary = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert summary["points"] == 4 and summary["finished"] == 4
    assert "4 of 4 points finished" in capsys.readouterr().out
