"""Twin probes of the gap diagnosis against closed forms (eq. 4.16, 4.30, ballistics, drag)."""

import math

import numpy as np
import pytest

from dem.effects import drag_force, gas_density_kgm3, gas_viscosity_Pas, mean_free_path_m
from dem.schema import apply_override, load_yaml_file
from twin.gap import probes
from twin.gap.selftest import GRAIN_SCENARIO

G = 9.81


@pytest.fixture()
def raw():
    return load_yaml_file(GRAIN_SCENARIO)


def test_drop_and_pair_realise_the_input_restitution(raw):
    # Exact restitution mode: the realised COR equals the input within 1 % (issue 3); the
    # probes sample the velocity outside the contact, so they read it unchanged.
    for h in (0.15, 0.45):
        assert probes.drop_restitution(raw, h) == pytest.approx(0.6424, rel=0.01)
    assert probes.pair_restitution(raw, 0.5) == pytest.approx(0.5, rel=0.01)


def test_cohesion_lowers_the_pair_restitution_most_at_low_speed(raw):
    apply_override(raw, "dem.effects.cohesion.enabled=true")
    apply_override(raw, "dem.effects.cohesion.work_of_adhesion_Jm2=0.05")
    # The JKR adhesion energy grows more slowly with the impact speed than the kinetic energy:
    # the COR (0.5 without cohesion) rises with speed towards 0.5.
    cor = [probes.pair_restitution(raw, v) for v in (0.05, 0.1, 0.5, 1.0)]
    assert cor == sorted(cor) and cor[-1] < 0.5 and cor[0] < 0.4


def test_rolling_deceleration_is_epsd2(raw):
    # Rolling without slip against the EPSD2 cap μr R m g: a = 5/7 μr g (solid sphere), so a
    # rise Δμr shortens the roll by ½ (5/7) Δμr g t². The rolling spring's loading at the start
    # is common to both runs; 3 % covers the rest (time step 6e-5 s of 0.05 s).
    base = probes.rolling_distance(raw, 0.1, 0.05)
    for i in range(2):
        apply_override(raw, f"dem.pairs.{i}.rolling_friction=0.055")
    rough = probes.rolling_distance(raw, 0.1, 0.05)
    assert base - rough == pytest.approx(0.5 * 5 / 7 * 0.05 * G * 0.05**2, rel=0.03)


def test_free_flight_replay_is_ballistic_and_feels_the_drag(raw):
    t = np.arange(41) * 1e-3
    x0, v0 = np.array([0.0, 0.0, 0.02]), np.array([2.0, 0.5, 1.0])
    path = probes.fly(raw, [x0], [v0], [t], [1e-3])[0]
    exact = x0 + np.outer(t, v0) + np.outer(0.5 * t**2, [0.0, 0.0, -G])
    # Velocity Verlet is exact for a constant force: round-off only.
    assert np.abs(path - exact).max() < 1e-12
    apply_override(raw, "dem.effects.gas_drag.enabled=true")
    apply_override(raw, "dem.effects.gas_drag.buoyancy=false")
    apply_override(raw, "dem.gravity_mps2=[0.0, 0.0, 0.0]")  # the drag alone bends the path
    t = np.arange(11) * 1e-3
    dragged = probes.fly(raw, [x0], [v0], [t], [1e-3])[0]
    rho, mu = gas_density_kgm3(101325.0, 293.15), gas_viscosity_Pas(293.15)
    force = np.array(drag_force(-v0, 5e-4, rho, mu, mean_free_path_m(101325.0, 293.15)))
    mass = 3000.0 * 4 / 3 * math.pi * 5e-4**3
    # The displacement deficit against ballistics grows as ½ (F/m) t²: its quadratic
    # coefficient (a linear term absorbs the first half-kick, which the core takes without the
    # extra force terms) is F/m to ~1 % (the speed changes by 0.5 % in 10 ms).
    deficit = x0 + np.outer(t, v0) - dragged
    curvature = 2 * np.polynomial.polynomial.polyfit(t, deficit, 2)[2]
    assert curvature == pytest.approx(-force / mass, rel=0.02)


def test_arm_signal_is_eq_4_31_and_silent_when_rigid():
    from twin.scenario import load_raw

    raw = load_raw("scoop_sample_chain_1g")
    t = np.arange(0.0, 30.0, 0.01)
    phases = {"ascend": (9.5, 14.003)}
    acc = probes.arm_signals(raw, phases, t, ["scoop_acc_z_mps2"])["scoop_acc_z_mps2"]
    # Table 4.41: ascend 0.009 g (3.5 Hz on IBARM at 1 g); the plateau peak is A, sampled at
    # 100 Hz on a 3.5 Hz sine: within 0.1 %.
    assert np.abs(acc).max() == pytest.approx(0.009 * G, rel=1e-3)
    apply_override(raw, "twin.effects.disturbances.enabled=false")
    assert not probes.arm_signals(raw, phases, t, ["scoop_acc_z_mps2"])["scoop_acc_z_mps2"].any()
