"""MISTRAL model (§2.1.2) against closed forms and the case studies of §2.1.3 and §2.2."""

from pathlib import Path

import numpy as np
import pytest

from dem.errors import InputError
from dem.schema import load_yaml_file
from twin.mistral import (
    MistralInputs,
    analyse,
    fs_max_minimise,
    influence_matrix,
    stability_margins_N,
)
from twin.mistral_config import load_scenario, to_inputs
from twin.mistral_envelope import compute_envelope, point_checks, point_force_N
from twin.mistral_run import run_mistral

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def raw(name: str) -> dict:
    return load_yaml_file(SCENARIOS / f"{name}.yaml")


def inputs(name: str, **changes) -> MistralInputs:
    return to_inputs(load_scenario(raw(name))).replace(**changes)


def random_inputs(legs: int, seed: int, size: int = 64) -> MistralInputs:
    """Off-axis C_G, both global and local slopes, off-axis spot and arm base."""
    rng = np.random.default_rng(seed)
    u = lambda lo, hi: rng.uniform(lo, hi, size)
    return MistralInputs(
        legs=legs,
        mass_kg=u(100, 800),
        gravity_mps2=u(0.1, 4),
        body_side_m=u(0.5, 1.5),
        leg_projection_m=u(0.1, 0.6),
        footpad_diameter_m=u(0.1, 0.4),
        cg_x_m=u(-0.2, 0.2),
        cg_y_m=u(-0.2, 0.2),
        cg_z_m=u(0.3, 1.5),
        footpad_mu=u(0.4, 1.2),
        delta_g_deg=u(-8, 8),
        gamma_g_deg=u(-8, 8),
        delta_s_deg=u(-20, 20),
        gamma_s_deg=u(-20, 20),
        spot_x_m=u(2, 5),
        spot_y_m=u(-1.5, 1.5),
        arm_base_x_m=u(-0.3, 0.3),
        arm_base_y_m=u(-0.3, 0.3),
        beta_deg=u(-180, 180),
        margin_xy=u(0, 1),
        margin_z=u(0, 1),
        kz_N=u(0, 2),
        force_min_N=np.zeros(size),
        force_max_N=np.full(size, 1e4),
    )


def test_phoenix_table_2_4_points_inside_envelope_at_7_deg():
    scenario = load_scenario(raw("mistral_phoenix"))
    # Table 2.4 lists the converted forces to 0.1 N: F_s,n = F_s,o / sin(33.9 deg).
    converted = [point_force_N(scenario, i) for i in range(3)]
    assert converted == pytest.approx([125.5, 134.5, 100.0], abs=0.05)
    checks = point_checks(scenario, compute_envelope(scenario))
    assert all(c["x"] == 7.0 and c["compared_with"] == "envelope" for c in checks)
    assert all(c["inside"] for c in checks), checks
    # Model value at 7 deg: 188.7 N (slide of the worst workspace spot, mu = 0.65); the points
    # sit well inside, as in fig. 2.17, not marginally.
    assert checks[0]["fs_max_N"] == pytest.approx(188.7, abs=0.5)


@pytest.mark.parametrize("mu, reading_N, model_N", [(0.5, 2.0, 2.353), (0.75, 8.0, 8.021)])
def test_enceladus_3_legs_fig_2_23(mu, reading_N, model_N):
    # 500 kg, spot 2 m in front, 10 deg slope, beta = 175 deg. §2.2 quotes "about 2 N" and
    # "about 8 N", integers read off fig. 2.23: a reading to the nearest newton is within 0.5 N.
    result = analyse(inputs("mistral_enceladus_3leg", footpad_mu=mu))
    assert abs(float(result.fs_max_N) - reading_N) < 0.5
    assert float(result.fs_max_N) == pytest.approx(model_N, abs=1e-3)
    assert int(result.limit) == 1 and int(result.footpad) in (0, 1)  # slide, sampling-side pad


def test_enceladus_worst_case_is_slope_along_sampling_force():
    # gamma_g < 0 turns the weight towards -X, the direction of the beta = 175 deg force on the
    # lander; the mirrored slope must allow a larger force (it opposes the sampling force).
    worst = analyse(inputs("mistral_enceladus_3leg", gamma_g_deg=-10.0))
    mirrored = analyse(inputs("mistral_enceladus_3leg", gamma_g_deg=10.0))
    assert worst.weight_N[0] < 0 and worst.sampling_force_N[0] < 0
    assert float(mirrored.fs_max_N) > 3 * float(worst.fs_max_N)


@pytest.mark.parametrize("legs", [3, 4])
def test_flat_ground_without_sampling_force_shares_weight_equally(legs):
    p = inputs(f"mistral_enceladus_{legs}leg", gamma_g_deg=0.0)
    result = analyse(p)
    weight = float(p.mass_kg * p.gravity_mps2)
    expected = np.tile([0.0, 0.0, weight / legs], (legs, 1))
    np.testing.assert_allclose(result.reactions_zero_N, expected, rtol=0, atol=1e-12 * weight)


@pytest.mark.parametrize("legs", [3, 4])
def test_reactions_satisfy_force_and_moment_equilibrium(legs):
    p = random_inputs(legs, seed=legs)
    result = analyse(p)
    force = 7.3  # any magnitude: reactions are linear in F_s
    reactions = result.reactions_at(np.full(p.shape(), force))
    spot = np.stack([p.spot_x_m, p.spot_y_m, 0 * p.spot_x_m], -1)
    cg = np.stack([p.cg_x_m, p.cg_y_m, p.cg_z_m], -1)
    f_s = force * result.sampling_force_N
    total_force = reactions.sum(-2) + f_s + result.weight_N
    total_moment = (
        np.cross(result.pads_m, reactions).sum(-2)
        + np.cross(spot, f_s)
        + np.cross(cg, result.weight_N)
    )
    scale = np.linalg.norm(result.weight_N, axis=-1)[..., None] * (1 + np.abs(cg).max())
    assert np.all(np.abs(total_force) <= 1e-9 * scale)
    assert np.all(np.abs(total_moment) <= 1e-9 * scale * 5)  # lever arms up to ~5 m


def test_three_legs_vertical_reactions_are_statically_determinate():
    # For 3 legs, sum R_z and the moments about X and Y fix R_z without the spring closure.
    p = random_inputs(3, seed=11, size=8)
    result = analyse(p)
    weight, cg = result.weight_N, np.stack([p.cg_x_m, p.cg_y_m, p.cg_z_m], -1)
    for i in range(8):
        pads = result.pads_m[i]
        # rows: sum R_z = -F_z ; sum y R_z = -M_x ; -sum x R_z = -M_y (pads at z = 0).
        system = np.array([np.ones(3), pads[:, 1], -pads[:, 0]])
        moment = np.cross(cg[i], weight[i])
        horizontal_moment = np.cross(pads, result.reactions_zero_N[i] * [1, 1, 0]).sum(0)
        rhs = -np.array(
            [weight[i, 2], moment[0] + horizontal_moment[0], moment[1] + horizontal_moment[1]]
        )
        np.testing.assert_allclose(
            result.reactions_zero_N[i, :, 2], np.linalg.solve(system, rhs), rtol=1e-10, atol=1e-10
        )


def test_closure_is_a_rigid_equal_spring_displacement():
    # R_n = k (t + theta x D_n): the 3n reactions must lie in the 6-dim rigid-motion space.
    pads = random_inputs(4, seed=5, size=1)
    result = analyse(pads)
    d = result.pads_m[0]
    basis = np.concatenate(
        [
            np.tile(np.eye(3), (4, 1)),
            np.concatenate([np.cross(np.eye(3)[k], d) for k in range(3)]).reshape(3, -1).T,
        ],
        axis=1,
    )
    coeffs, *_ = np.linalg.lstsq(basis, result.reactions_zero_N[0].ravel(), rcond=None)
    assert np.allclose(basis @ coeffs, result.reactions_zero_N[0].ravel(), rtol=0, atol=1e-10)
    assert influence_matrix(d).shape == (4, 3, 6)


@pytest.mark.parametrize("legs", [3, 4])
def test_closed_form_equals_bounded_minimiser(legs):
    p = random_inputs(legs, seed=20 + legs, size=40)
    result = analyse(p)
    compared = 0
    for i in range(40):
        if result.violated_at_zero[i]:
            continue
        fs, limit, _ = fs_max_minimise(
            result.reactions_zero_N[i],
            result.reactions_per_N[i],
            p.footpad_mu[i],
            p.margin_xy[i],
            p.margin_z[i],
            p.kz_N[i],
            (0.0, 1e4),
        )
        # Brent's bounded search stops at xatol = 1e-12 F_s2 plus ~sqrt(eps) relative: 1e-6 is
        # loose enough for both and far below any engineering difference.
        assert fs == pytest.approx(float(result.fs_max_N[i]), rel=1e-6, abs=1e-7)
        assert limit == int(result.limit[i])
        compared += 1
    assert compared >= 10


def test_lift_limit_binds_for_an_upward_pull_far_out():
    # beta = 90 deg pulls straight up at 6 m, beyond footpads 1-2: the lander pivots about
    # footpad 3 and footpads 1-2 unload. No horizontal load, so they cannot slide first.
    p = inputs(
        "mistral_enceladus_3leg",
        beta_deg=90.0,
        spot_x_m=6.0,
        gamma_g_deg=0.0,
        footpad_mu=1.0,
        kz_N=1.0,
    )
    result = analyse(p)
    assert int(result.limit) == 2 and int(result.footpad) in (0, 1)
    # Statics: 2a + c = W - F and moments about Y, 0.75 (2a) - 1.5 c = -6 F, give
    # a = (W - 5F) / 3; lift when a = L_z = K_z (1 + M_z) = 2 N  ->  F = (W - 6) / 5.
    weight = float(p.mass_kg * p.gravity_mps2)
    assert float(result.fs_max_N) == pytest.approx((weight - 6.0) / 5.0, rel=1e-12)
    fs, limit, _ = fs_max_minimise(
        result.reactions_zero_N, result.reactions_per_N, 1.0, 1.0, 1.0, 1.0, (0, 1e4)
    )
    assert fs == pytest.approx(float(result.fs_max_N), rel=1e-6) and limit == 2


def test_margins_follow_eq_2_13_to_2_15():
    slide, lift = stability_margins_N(np.array([[3.0, 4.0, 20.0]]), 0.6, 1.0, 1.0, 2.0)
    assert slide[0] == pytest.approx(0.6 * 20.0 / 2.0 - 5.0)
    assert lift[0] == pytest.approx(20.0 - 2.0 * 2.0)


def test_vectorised_grid_equals_pointwise():
    scenario = load_scenario(raw("mistral_enceladus_3leg"))
    envelope = compute_envelope(scenario)
    j, line = 13, 7
    values = dict(zip(envelope.line_keys, envelope.line_values[line]))
    p = to_inputs(scenario).replace(
        gamma_g_deg=envelope.x_values[j],
        footpad_mu=values["lander.footpad_mu"],
        mass_kg=values["lander.mass_kg"],
        spot_x_m=values["sampling.spot_m.0"],
    )
    assert float(analyse(p).fs_max_N) == pytest.approx(envelope.lines_fs_N[line, j], rel=1e-12)
    assert np.all(envelope.envelope_fs_N <= envelope.lines_fs_N.min(axis=0) + 1e-15)


def test_run_mistral_json_overrides_and_files(tmp_path, capsys):
    report = run_mistral(raw("mistral_enceladus_3leg"), ["lander.footpad_mu=0.75"], tmp_path, True)
    assert report["fs_max_N"] == pytest.approx(8.021, abs=1e-3)
    assert report["limit"] == "slide" and report["footpads_tied"] == [1, 2]
    assert np.asarray(report["reactions_N"]).shape == (3, 3)
    assert '"fs_max_N"' in capsys.readouterr().out
    assert sorted(p.suffix for p in tmp_path.iterdir()) == [".csv", ".json", ".png"]


@pytest.mark.parametrize(
    "override, key",
    [
        ("lander.legs=5", "lander.legs"),
        ("lander.footpad_mu=0", "lander.footpad_mu"),
        ("lander.footpad_mu=-0.3", "lander.footpad_mu"),
        ("lander.mass_kg=-500", "lander.mass_kg"),
        ("sampling.spot_m=[0.5, 0.2]", "sampling.spot_m"),
        ("sweep.lines.0.key=lander.legs", "sweep.lines.0.key"),
        ("sweep.lines.0.start=-0.5", "sweep.lines.0.start"),
        ("lander.footpd_mu=0.5", "lander.footpd_mu"),
    ],
)
def test_bad_input_names_the_key(override, key):
    with pytest.raises(InputError) as error:
        run_mistral(raw("mistral_enceladus_3leg"), [override], None, False)
    assert error.value.path == key


def test_workspace_inside_body_is_refused():
    with pytest.raises(InputError) as error:
        run_mistral(raw("mistral_phoenix"), ["sweep.workspace.radius_m=[0.3, 2.0]"], None, False)
    assert error.value.path == "sweep.workspace"
