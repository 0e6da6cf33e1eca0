"""Footpad-contact stability checks (twin.mistral_contacts) on synthetic contact histories."""

from pathlib import Path

import numpy as np
import pytest

from dem.errors import InputError
from dem.schema import load_yaml_file
from twin.mistral import analyse
from twin.mistral_config import load_scenario, to_inputs
from twin.mistral_contacts import (
    check_against_scenario,
    check_footpad_contacts,
    mujoco_footpad_forces_N,
)

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "mistral_enceladus_3leg.yaml"


@pytest.fixture(scope="module")
def design():
    inputs = to_inputs(load_scenario(load_yaml_file(SCENARIO)))
    return inputs, analyse(inputs)


def ramp(design, steps=201, top=2.0):
    """Tool force along the design direction, 0 -> top * F_s,max; 'measured' = MISTRAL statics."""
    _, result = design
    magnitude = np.linspace(0.0, top * float(result.fs_max_N), steps)
    tool = magnitude[:, None] * result.sampling_force_N
    measured = result.reactions_at(magnitude)
    return magnitude, tool, measured


def test_static_history_matches_mistral_and_flags_the_limit(design):
    inputs, result = design
    magnitude, tool, measured = ramp(design)
    check = check_against_scenario(inputs, measured, tool, [2.0, 0.0, 0.0])
    # Synthetic measurement = MISTRAL statics, so errors are round-off (reactions ~ 20 N).
    assert np.abs(check.reaction_error_N).max() < 1e-12
    assert check.vertical_error_rel.max() < 1e-12
    assert np.abs(check.equilibrium_residual_N).max() < 1e-12
    # Step 0 has no tool force, hence no direction: F_s,max is the search bound there.
    assert check.fs_max_N[0] == float(inputs.force_max_N)
    np.testing.assert_allclose(check.fs_max_N[1:], float(result.fs_max_N), rtol=1e-12)
    np.testing.assert_allclose(check.utilisation, magnitude / float(result.fs_max_N), rtol=1e-12)
    # Violations start at the first step above F_s,max (slide of footpads 1 and 2 only).
    first = int(np.argmax(magnitude > float(result.fs_max_N) * (1 + 1e-12)))
    assert check.violation_steps[0] == first
    assert np.array_equal(check.violation_steps, np.arange(first, len(magnitude)))
    assert check.violated[first:, :2].all() and not check.violated[:, 2].any()
    assert (check.lift_margin_N > 0).all()


def test_measured_deviation_is_reported_and_can_violate_alone(design):
    inputs, _ = design
    magnitude, tool, measured = ramp(design, top=0.5)
    shifted = measured.copy()
    # A self-equilibrated redistribution (zero net force and moment), as contact compliance
    # might give: extra downslope load on footpads 1 and 2, relief on footpad 3.
    extra = np.array([3.0, 0.0, 0.0])  # R_x > 0 resists the -X loads
    shifted[:, :2] += extra
    shifted[:, 2] -= 2 * extra
    check = check_against_scenario(inputs, shifted, tool, [2.0, 0.0, 0.0])
    np.testing.assert_allclose(
        check.reaction_error_N[:, 0], np.tile(extra, (len(magnitude), 1)), atol=1e-12
    )
    assert np.abs(check.equilibrium_residual_N).max() < 1e-12  # still in equilibrium
    assert (check.predicted_slide_margin_N > 0).all()  # MISTRAL: below F_s,max throughout
    assert check.violated[:, 0].all()  # but footpad 1 slides in the "simulation"


def test_time_varying_point_and_torque(design):
    _, result = design
    steps = 5
    pads = result.pads_m
    point = np.column_stack([np.linspace(2.0, 4.0, steps), np.zeros(steps), np.full(steps, 0.1)])
    tool = np.tile([-1.0, 0.2, 0.1], (steps, 1))
    torque = np.tile([0.0, 0.0, 0.5], (steps, 1))
    check = check_footpad_contacts(
        np.zeros((steps, 3, 3)),
        tool,
        point,
        pads,
        result.weight_N,
        [0, 0, 1],
        0.5,
        1.0,
        1.0,
        tool_torque_Nm=torque,
    )
    # Predicted reactions balance the weight, tool force and the moment of tool force + torque.
    r = check.predicted_reactions_N
    np.testing.assert_allclose(r.sum(1) + tool + result.weight_N, 0.0, atol=1e-12)
    moment = np.cross(pads, r).sum(1) + np.cross(point, tool) + torque
    moment += np.cross([0, 0, 1.0], result.weight_N)
    np.testing.assert_allclose(moment, 0.0, atol=1e-12)


def test_bad_shapes_name_the_argument(design):
    _, result = design
    with pytest.raises(InputError) as error:
        check_footpad_contacts(
            np.zeros((4, 3, 3)),
            np.zeros((5, 3)),
            [2, 0, 0],
            result.pads_m,
            result.weight_N,
            [0, 0, 1],
            0.5,
            1.0,
            1.0,
        )
    assert error.value.path == "tool_force_N"
    with pytest.raises(InputError) as error:
        check_footpad_contacts(
            np.zeros((4, 3, 3)),
            np.zeros((4, 3)),
            [2, 0, 0],
            result.pads_m[:2],
            result.weight_N,
            [0, 0, 1],
            0.5,
            1.0,
            1.0,
        )
    assert error.value.path == "pads_m"


def static_lander_mjcf(pads_m, gravity_mps2, mass_kg, cg_m, radius_m=0.05) -> str:
    """Rigid lander on a plane: one free body, sphere footpads touching z = 0 at pads_m."""
    pads = "\n".join(
        f'<geom name="pad{n}" type="sphere" size="{radius_m}" pos="{x} {y} {radius_m}"/>'
        for n, (x, y, _) in enumerate(pads_m, start=1)
    )
    gx, gy, gz = gravity_mps2
    return f"""<mujoco>
  <option timestep="0.002" gravity="{gx} {gy} {gz}" cone="elliptic"/>
  <default><geom friction="1 0.005 0.0001"/></default>
  <worldbody>
    <geom type="plane" size="10 10 0.1"/>
    <body name="lander"><freejoint/>
      <inertial pos="{cg_m[0]} {cg_m[1]} {cg_m[2]}" mass="{mass_kg}" diaginertia="200 200 200"/>
      {pads}
    </body>
  </worldbody>
</mujoco>"""


@pytest.mark.parametrize("legs", [3, 4])
def test_mujoco_static_footpad_reactions_match_mistral(legs):
    mujoco = pytest.importorskip("mujoco")
    scenario = load_yaml_file(SCENARIO.with_name(f"mistral_enceladus_{legs}leg.yaml"))
    inputs = to_inputs(load_scenario(scenario)).replace(spot_y_m=1.0, cg_x_m=0.1, cg_y_m=-0.15)
    result = analyse(inputs)
    cg = np.array([0.1, -0.15, 1.0])
    # World frame = LRF: the slope enters as tilted gravity (F_p / m), as MISTRAL does.
    model = mujoco.MjModel.from_xml_string(
        static_lander_mjcf(result.pads_m, result.weight_N / 500.0, 500.0, cg)
    )
    data = mujoco.MjData(model)
    body = model.body("lander").id
    pads = [model.geom(f"pad{n}").id for n in range(1, legs + 1)]
    spot = np.array([2.0, 1.0, 0.0])
    tool = 0.5 * float(result.fs_max_N) * result.sampling_force_N  # half the allowed force
    steps = 10000  # 20 s: the lander settles (|qvel| ~ 1e-5) on its soft contacts
    history = np.zeros((2, legs, 3))
    for step in range(steps):
        data.xfrc_applied[body, :3] = tool
        data.xfrc_applied[body, 3:] = np.cross(spot - data.xipos[body], tool)
        mujoco.mj_step(model, data)
        if step >= steps - 2:
            history[step - steps + 2] = mujoco_footpad_forces_N(model, data, pads)
    check = check_against_scenario(inputs, history, np.tile(tool, (2, 1)), spot)
    # Issue 5: within 2 % for 3 legs (vertical statically determinate). MuJoCo's soft contacts
    # with equal solref/solimp (penetration beyond solimp's 1 mm width: linear regime) act as
    # MISTRAL's equal springs, so the 4-legged lander agrees just as well here: measured
    # ~3e-6 (4 legs) and ~2e-6 (3 legs), from the residual motion of the settling lander.
    assert check.vertical_error_rel.max() < 1e-4
    assert np.abs(check.reaction_error_N).max() < 1e-4 * float(result.weight_N[2] * -1)
    assert not check.violated.any() and (check.utilisation < 0.51).all()


def test_moving_pads_and_cg_equal_the_check_of_each_step(design):
    """Pads (T, n, 3) and C_G (T, 3) that move (a lander that shifts, an arm that swings) give,
    row by row, the check with that row's fixed pads and C_G."""
    _, result = design
    steps = 4
    shift = np.linspace(0.0, 0.3, steps)
    pads = result.pads_m[None] + shift[:, None, None] * np.array([1.0, 0.5, 0.0])
    cg = np.column_stack([shift, -shift, np.ones(steps)])
    tool = np.tile(0.5 * result.sampling_force_N, (steps, 1))
    args = (result.weight_N,)
    moving = check_footpad_contacts(np.zeros((steps, 3, 3)), tool, [2.0, 0.0, 0.0], pads, *args,
                                    cg, 0.5, 1.0, 1.0)
    for t in range(steps):
        fixed = check_footpad_contacts(np.zeros((1, 3, 3)), tool[t:t + 1], [2.0, 0.0, 0.0],
                                       pads[t], *args, cg[t], 0.5, 1.0, 1.0)
        # same arithmetic on the same numbers, up to the einsum summation order
        np.testing.assert_allclose(moving.predicted_reactions_N[t], fixed.predicted_reactions_N[0],
                                   rtol=1e-12, atol=1e-12)
        assert moving.fs_max_N[t] == pytest.approx(fixed.fs_max_N[0], rel=1e-12)
    # the design direction binds by slide of footpad 1 or 2 (eq. 2.13; docs/mistral.md)
    assert (moving.fs_max_limit == 1).all() and set(moving.fs_max_footpad) <= {0, 1}
    # zero measured force: every pad unloaded, counted as lifted (R_z <= L_z = 0), not slid
    assert moving.violated.all() and (moving.slide_margin_N == 0).all()
