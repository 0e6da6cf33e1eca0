"""Lander reaction checks of twin runs (twin.lander_check): static agreement with MISTRAL through
``twin run``, the 4-legged difference and its cause, summaries and bad input."""

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from dem.errors import InputError
from dem.schema import load, load_yaml_file
from twin import cli
from twin.lander_check import LanderCheck, summarise
from twin.mistral import analyse
from twin.mistral_config import load_scenario, to_inputs
from twin.mistral_contacts import check_footpad_contacts
from twin.twin_config import TwinConfig
from twin.twin_run import TwinRun

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
CG_M = (0.1, -0.15, 1.0)  # the static scenarios' off-axis centre of gravity


@pytest.fixture(scope="module")
def static_runs(tmp_path_factory):
    """`twin run lander_static_<legs>leg` for 3 and 4 legs: (results, time series, model)."""
    runs = {}
    for legs in (3, 4):
        out = tmp_path_factory.mktemp(f"lander{legs}") / "run"
        scenario = SCENARIOS / f"lander_static_{legs}leg.yaml"
        assert cli.main(["run", str(scenario), "--out", str(out), "--no-progress"]) == 0
        results = json.loads((out / "results.json").read_text())
        with np.load(out / "timeseries.npz") as data:
            arrays = {k: data[k] for k in data.files}
        config = load(TwinConfig, load_yaml_file(scenario)["twin"], "twin")
        runs[legs] = (out, results, arrays, TwinRun(config, None).model)
    return runs


def recorded_reactions(arrays, legs):
    """MuJoCo's footpad forces of the last recorded row, (legs, 3)."""
    return np.stack([arrays[f"footpad.footpad{n}_geom.force_N"][-1] for n in range(1, legs + 1)])


def mistral_static(legs):
    """MISTRAL's reactions without sampling force for the static scenarios (table 2.5 lander,
    10 deg slope, the off-axis C_G), from the MISTRAL scenario files, (legs, 3)."""
    raw = load_yaml_file(SCENARIOS / f"mistral_enceladus_{legs}leg.yaml")
    inputs = to_inputs(load_scenario(raw)).replace(cg_x_m=CG_M[0], cg_y_m=CG_M[1], cg_z_m=CG_M[2])
    return analyse(inputs).reactions_zero_N


def spring_split(pads_m, weight_N, cg_m, stiffness):
    """Vertical reactions of a rigid lander on vertical springs `stiffness` (n,) at `pads_m`
    (n, 3, ground plane z = 0) under the weight at `cg_m`: R_n = k_n (a + b y_n - c x_n) with
    ΣR_z = -W_z, Σ y R_z = -M_x, Σ x R_z = M_y (M = C_G × W; pads at z = 0)."""
    k, x, y = np.asarray(stiffness), pads_m[:, 0], pads_m[:, 1]
    moment = np.cross(cg_m, weight_N)
    rows = np.array([[k.sum(), (k * y).sum(), -(k * x).sum()],
                     [(k * y).sum(), (k * y * y).sum(), -(k * x * y).sum()],
                     [(k * x).sum(), (k * x * y).sum(), -(k * x * x).sum()]])
    a, b, c = np.linalg.solve(rows, [-weight_N[2], -moment[0], moment[1]])
    return k * (a + b * y - c * x)


def test_static_three_legs_twin_run_matches_mistral_within_two_percent(static_runs):
    out, results, arrays, model = static_runs[3]
    check = results["lander_check"]
    measured = recorded_reactions(arrays, 3)
    predicted = mistral_static(3)  # independent of the run: the dissertation's footpad layout
    # Issue 5: within 2 % for 3 legs (vertical statically determinate); measured ~5e-7.
    np.testing.assert_allclose(measured[:, 2], predicted[:, 2], rtol=0.02)
    assert np.abs(measured[:, 2] - predicted[:, 2]).max() < 1e-5 * predicted[:, 2].sum()
    assert check["max_vertical_difference_rel"] < 0.02
    # The tangential split is indeterminate for friction (path-dependent static friction after
    # settling): MuJoCo differs from MISTRAL's equal-spring closure by up to 0.35 N of ~3.3 N;
    # the sum balances the downslope weight (sin 10 deg m g = 9.81 N) either way.
    np.testing.assert_allclose(measured[:, :2].sum(0), predicted[:, :2].sum(0), atol=1e-4)
    assert check["violations"]["rows"] == 0 and check["binding"]["limit"] == "slide"
    assert (out / "lander_check.png").stat().st_size > 10_000


def test_static_four_legs_difference_is_the_contact_compliance(static_runs):
    _, results, arrays, model = static_runs[4]
    measured = recorded_reactions(arrays, 4)
    weight = -float(results["lander_check"]["weight_N"][2])
    pads = arrays["lander.pad_point_m"][-1]
    cg = arrays["lander.cg_m"][-1]
    gravity = np.array(results["lander_check"]["weight_N"])
    equal = spring_split(pads, gravity, cg, np.ones(4))
    # = MISTRAL's eq. 2.12 on the nominal layout; 1e-4: the settled pose and C_G (micrometre
    # penetration) are not exactly the nominal ones (measured 1.2e-5).
    np.testing.assert_allclose(equal, mistral_static(4)[:, 2], rtol=1e-4)
    # MuJoCo's soft contact: each contact's regulariser R is proportional to the footpad body's
    # inverse weight (body_invweight0), so a pad acts as a spring of stiffness ~ 1/invweight0;
    # with the off-axis C_G these differ by up to 35 % between the four footpads.
    geoms = [model.geom(f"footpad{n}_geom").id for n in range(1, 5)]
    stiffness = 1 / model.body_invweight0[model.geom_bodyid[geoms], 0]
    compliant = spring_split(pads, gravity, cg, stiffness)
    equal_error = np.abs(measured[:, 2] - equal).max() / weight
    compliant_error = np.abs(measured[:, 2] - compliant).max() / weight
    # Measured: equal springs (MISTRAL) 8.8e-4 of the weight, MuJoCo's compliance 1.7e-5.
    assert 2e-4 < equal_error < 2e-3
    assert compliant_error < 0.2 * equal_error
    assert results["lander_check"]["max_vertical_difference_rel"] == pytest.approx(
        np.abs(measured[:, 2] - equal).max() / weight, rel=0.2)


def test_time_series_hold_margins_and_predictions_per_footpad(static_runs):
    _, results, arrays, _ = static_runs[3]
    rows = len(arrays["time_s"])
    assert results["lander_check"]["rows"] == rows
    for n in (1, 2, 3):
        pad = f"footpad{n}_geom"
        for key in ("slide_N", "lift_N", "slide_mistral_N", "lift_mistral_N"):
            assert arrays[f"margin.{pad}.{key}"].shape == (rows,)
        assert arrays[f"mistral.{pad}.force_N"].shape == (rows, 3)
    # Margins by eq. 2.13-2.14 with mu = 0.5, M_xy = M_z = 1, K_z = 0.
    r = arrays["footpad.footpad1_geom.force_N"]
    np.testing.assert_allclose(arrays["margin.footpad1_geom.slide_N"],
                               0.5 * r[:, 2] / 2 - np.hypot(r[:, 0], r[:, 1]), rtol=1e-12)
    np.testing.assert_allclose(arrays["margin.footpad1_geom.lift_N"], r[:, 2], rtol=1e-12)
    assert arrays["lander.violated"].shape == (rows, 3)


def test_summary_reports_violation_intervals_and_binding_footpad():
    pads = np.array([[0.75, 1.3, 0.0], [0.75, -1.3, 0.0], [-1.5, 0.0, 0.0]])
    weight = np.array([0.0, 0.0, -60.0])
    times = np.arange(10) * 0.1
    tool = np.zeros((10, 3))
    tool[3:6, 0] = -30.0  # pushes the lander towards -X: footpads 1 and 2 slide
    # "measured" = MISTRAL statics of the same load
    probe = check_footpad_contacts(np.zeros((10, 3, 3)), tool, [2.0, 0.0, 0.0], pads, weight,
                                   [0, 0, 1], 0.5, 1.0, 1.0, time_s=times)
    check = check_footpad_contacts(probe.predicted_reactions_N, tool, [2.0, 0.0, 0.0], pads,
                                   weight, [0, 0, 1], 0.5, 1.0, 1.0, time_s=times)
    names = ["p1", "p2", "p3"]
    summary = summarise(check, names, weight)
    assert summary["violations"]["intervals_s"] == [[pytest.approx(0.3), pytest.approx(0.5)]]
    assert summary["violations"]["rows"] == 3
    assert summary["binding"]["limit"] == "slide" and summary["binding"]["footpad"] in ("p1", "p2")
    assert summary["min_slide_margin_N"]["value"] < 0
    assert summary["max_difference_N"]["value"] < 1e-12  # measured = predicted
    assert summary["peak_tool_force"]["utilisation"] > 1
    later = summarise(check, names, weight, start_s=0.55)  # judged from 0.55 s: no violation
    assert later["violations"]["intervals_s"] == [] and later["rows"] == 4
    with pytest.raises(InputError) as error:
        summarise(check, names, weight, start_s=2.0)
    assert error.value.path == "twin.lander_check.start_s"


def test_arm_base_wrench_replaces_the_arm_by_its_load(tmp_path):
    # The Dual-Rasp arm held on the 3-legged lander: with the arm-base F/T wrench as the load
    # (arm mass out of the weight) MISTRAL's statics match MuJoCo as with the arm's weight in.
    raw = {"model": {"file": "models/lander3/scene_dual_rasp.xml"}, "duration_s": 0.004,
           "hold_joints": ["shoulder_yaw_joint", "shoulder_pitch_joint", "plunge_joint",
                           "guide_crank_joint", "door_joint"],
           "lander_check": {"settle_s": 0.3, "sampling_wrench": "arm_base_ft"}}
    run = TwinRun(load(TwinConfig, raw, "twin"), None)
    results = run.run(tmp_path)["lander_check"]
    arm = run.model.body_subtreemass[run.model.body("arm_base_link").id]
    assert results["weight_N"][2] == pytest.approx(-500.0 * 0.113, rel=1e-9)
    assert arm > 10  # 13.7 kg of arm, carried as a measured load, not as weight
    # measured 1.5e-6 (the settled lander's residual motion)
    assert results["max_vertical_difference_rel"] < 1e-4


@pytest.mark.parametrize("override, key", [
    ({"footpad_geoms": ["footpad1_geom", "nope"]}, "twin.lander_check.footpad_geoms.1"),
    ({"footpad_geoms": ["footpad1_geom", "footpad2_geom"]}, "twin.lander_check.footpad_geoms"),
    ({"footpad_mu": 0.0}, "twin.lander_check.footpad_mu"),
    ({"margin_xy": -1.0}, "twin.lander_check.margin_xy"),
    ({"sampling_wrench": "wrist"}, "twin.lander_check.sampling_wrench"),
    ({"tool_meshes": ["cutter"]}, "twin.lander_check.tool_meshes.0"),
    ({"settle": 1.0}, "twin.lander_check.settle"),
])
def test_bad_input_names_the_key(override, key):
    raw = {"model": {"builder": "lander_model", "params": {"legs": 3}},
           "coupling": {"servo_frequency_hz": 50.0}, "lander_check": override}
    with pytest.raises(InputError) as error:
        TwinRun(load(TwinConfig, raw, "twin"), None)
    assert error.value.path.startswith(key)


def test_models_without_footpads_have_no_check():
    raw = {"model": {"file": "models/dual_rasp_arm/scene.xml"}}
    run = TwinRun(load(TwinConfig, raw, "twin"), None)
    assert run.lander is None
    lander = {"model": {"builder": "lander_model", "params": {"legs": 4}},
              "coupling": {"servo_frequency_hz": 50.0}, "lander_check": {"enabled": False}}
    assert TwinRun(load(TwinConfig, lander, "twin"), None).lander is None
    found = LanderCheck.for_run(load(TwinConfig, {**lander, "lander_check": {}}, "twin"),
                                mujoco.MjModel.from_xml_path(
                                    str(SCENARIOS.parent / "models/lander4/scene.xml")))
    assert found.footpads == [f"footpad{n}_geom" for n in (1, 2, 3, 4)]  # by number


def test_killed_lander_run_resumes_to_the_same_check(tmp_path):
    """A lander run killed after its first checkpoint and resumed: the settling is redone, then
    replaced by the checkpointed state, so the check and its time series equal a clean run's."""
    import signal
    import subprocess
    import sys
    import time

    def twin(*args):
        return subprocess.Popen([sys.executable, "-m", "twin.cli", *args, "--no-progress"],
                                stderr=subprocess.PIPE, text=True)

    args = [str(SCENARIOS / "lander_static_3leg.yaml"), "--set", "twin.duration_s=4.0",
            "--checkpoint-every", "0.05"]
    clean, killed = tmp_path / "clean", tmp_path / "killed"
    assert twin("run", *args, "--out", str(clean)).wait(timeout=600) == 0
    process = twin("run", *args, "--out", str(killed))
    deadline = time.monotonic() + 300
    while not (killed / "checkpoint" / "checkpoint.npz").exists():
        assert time.monotonic() < deadline and process.poll() is None
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=60)
    if (killed / "results.json").exists():
        pytest.skip("the run finished before it could be killed")
    assert twin("run", "--resume", str(killed)).wait(timeout=600) == 0
    checks = [json.loads((d / "results.json").read_text())["lander_check"] for d in (clean, killed)]
    assert checks[0] == checks[1]
    with np.load(clean / "timeseries.npz") as a, np.load(killed / "timeseries.npz") as b:
        for key in [k for k in a.files if k.startswith(("margin.", "mistral.", "lander."))]:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_steep_slope_violates_the_slide_margin_not_the_friction(tmp_path):
    # 20 deg slope: tan 20 deg = 0.36 < mu = 0.5, so the lander stands, but above
    # mu / (1 + M_xy) = 0.25 (M_xy = 100 %). MISTRAL's equal springs load every footpad at
    # |R_xy| / R_z = tan 20 deg: all three violate the slide margin. MuJoCo's friction
    # saturates the lightly loaded uphill footpad 1 at the cone (|R_xy| = mu R_z) and leaves the
    # downhill footpad 3 below 0.25 (measured 0.248): footpads 1 and 2 violate, 3 does not.
    raw = load_yaml_file(SCENARIOS / "lander_static_3leg.yaml")["twin"]
    raw["model"]["params"]["slope_deg"] = [0.0, -20.0]
    raw["duration_s"] = 0.1
    run = TwinRun(load(TwinConfig, raw, "twin"), None)
    check = run.run(tmp_path)["lander_check"]
    with np.load(tmp_path / "timeseries.npz") as data:
        arrays = {k: data[k] for k in data.files}
    times = arrays["time_s"]
    assert check["violations"]["intervals_s"] == [[times[0], times[-1]]]
    assert check["binding"]["limit"] == "slide" and check["binding"]["value"] < 0
    counts = check["violations"]["per_footpad"]
    assert [counts[f"footpad{n}_geom"]["slide"] for n in (1, 2, 3)] == [len(times), len(times), 0]
    assert all(v["lift"] == 0 for v in counts.values()) and check["min_lift_margin_N"]["value"] > 0
    for n in (1, 2, 3):
        assert (arrays[f"margin.footpad{n}_geom.slide_mistral_N"] < 0).all()
    pad1 = arrays["footpad.footpad1_geom.force_N"]
    ratio = np.hypot(pad1[:, 0], pad1[:, 1]) / pad1[:, 2]
    np.testing.assert_allclose(ratio, 0.5, rtol=1e-3)  # on the friction cone
    # yet the lander stands: the other pads hold it (measured 6e-8 m/s; 1e-6 m/s is a creep of
    # 0.1 um over the 0.1 s)
    assert np.abs(arrays["joint_qvel"][:, :3]).max() < 1e-6


def test_run_makes_its_output_folder_before_stepping(tmp_path):
    # run_case and other callers pass folders that do not exist yet: the outputs must land
    # there, not fail after the whole run (a study run lost 40 CPU-min that way)
    raw = {"model": {"file": "models/lander3/scene_dual_rasp.xml"}, "duration_s": 0.004}
    out = tmp_path / "not" / "there"
    TwinRun(load(TwinConfig, raw, "twin"), None).run(out)
    assert (out / "timeseries.npz").is_file()

