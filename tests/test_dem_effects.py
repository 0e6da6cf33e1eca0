"""Gas drag and JKR cohesion force terms against closed forms."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from dem import effects
from dem.errors import InputError
from dem.schema import load
from impact import step_through_impact

G = 9.81


def test_air_density_and_viscosity_at_one_atmosphere():
    # Reference values for dry air at 101325 Pa, 20 °C: 1.204 kg/m³ and 1.81e-5 Pa s (CRC).
    assert effects.gas_density_kgm3(101325.0, 293.15, "air") == pytest.approx(1.204, abs=5e-4)
    assert effects.gas_viscosity_Pas(293.15, "air") == pytest.approx(1.813e-5, rel=3e-3)
    # Sutherland reproduces its reference point exactly, and CO2 at 300 K is 1.50e-5 Pa s
    # (NIST webbook 1.502e-5; Sutherland's law is good to ~2 % there).
    assert effects.gas_viscosity_Pas(273.0, "n2") == pytest.approx(1.663e-5, rel=1e-12)
    assert effects.gas_viscosity_Pas(300.0, "co2") == pytest.approx(1.502e-5, rel=0.02)
    # Mean free path of air at 1 atm, 20 °C: 66-68 nm.
    assert effects.mean_free_path_m(101325.0, 293.15) == pytest.approx(67e-9, rel=0.03)


def _net_vertical_force(v_down, radius, rho_p, gas, pressure):
    rho_g = effects.gas_density_kgm3(pressure, 293.15, gas)
    mu = effects.gas_viscosity_Pas(293.15, gas)
    lam = effects.mean_free_path_m(pressure, 293.15, gas)
    volume = 4 / 3 * math.pi * radius**3
    force = np.zeros((1, 3))
    effects.add_gas_drag(np.array([[0.0, 0.0, -v_down]]), np.array([radius]), np.zeros(3),
                         rho_g, mu, lam, np.array([0.0, 0.0, rho_g * G]), np.ones(1, bool), force)
    return force[0, 2] - rho_p * volume * G, rho_g, mu


def test_stokes_terminal_velocity():
    # 10 µm diameter, 50 kg/m³ sphere in air at 5 atm: Re ≈ 4e-4 (Schiller–Naumann correction
    # 0.15 Re^0.687 ≈ 0.07 %) and Kn ≈ 3e-3 (slip correction ≈ 0.35 %), so the full model must
    # sit within 1 % of Stokes' 2 (ρp - ρg) g R² / (9 μ); buoyancy is 12 % of the weight here,
    # so leaving it out would fail the test.
    radius, rho_p, pressure = 5e-6, 50.0, 5 * 101325.0
    _, rho_g, mu = _net_vertical_force(0.0, radius, rho_p, "air", pressure)
    stokes = 2 * (rho_p - rho_g) * G * radius**2 / (9 * mu)
    v_terminal = brentq(lambda v: _net_vertical_force(v, radius, rho_p, "air", pressure)[0],
                        1e-9, 10 * stokes, xtol=1e-14)
    assert v_terminal == pytest.approx(stokes, rel=0.01)
    assert v_terminal != pytest.approx(2 * rho_p * G * radius**2 / (9 * mu), rel=0.05)


def test_drag_at_re_100_follows_schiller_naumann():
    # A 1 mm sphere at the slip speed giving Re = 100 in air: F = ½ ρ Cd π R² u², and
    # Cd(100) = 0.24 (1 + 0.15·100^0.687) = 1.0918 (standard drag curve: 1.09).
    radius = 0.5e-3
    rho = effects.gas_density_kgm3(101325.0, 293.15)
    mu = effects.gas_viscosity_Pas(293.15)
    lam = effects.mean_free_path_m(101325.0, 293.15)
    u = 100 * mu / (rho * 2 * radius)
    assert effects.drag_coefficient(100.0) == pytest.approx(1.0918, abs=1e-4)
    fx, fy, fz = effects.drag_force(np.array([u, 0.0, 0.0]), radius, rho, mu, lam)
    expected = 0.5 * rho * 1.0918 * math.pi * radius**2 * u**2
    # The slip correction is 1 + 1.257·2λ/d ≈ 1 + 1.7e-4 at this size: 1e-3 covers it.
    assert (fx, fy, fz) == pytest.approx((expected, 0.0, 0.0), rel=1e-3)
    # Above Re 1000 the Newton regime: Cd = 0.44.
    fx, _, _ = effects.drag_force(np.array([-20 * u, 0.0, 0.0]), radius, rho, mu, lam)
    assert fx == pytest.approx(-0.5 * rho * 0.44 * math.pi * radius**2 * (20 * u)**2, rel=1e-3)


def test_vacuum_has_no_drag_and_still_particles_feel_none():
    f = effects.drag_force(np.array([1.0, 0.0, 0.0]), 5e-4, 0.0, 1.8e-5,
                           effects.mean_free_path_m(0.0, 293.15))
    assert f == (0.0, 0.0, 0.0)
    f = effects.drag_force(np.zeros(3), 5e-4, 1.2, 1.8e-5, 6.7e-8)
    assert f == (0.0, 0.0, 0.0)


def test_jkr_pull_off_force():
    # Hertz elastic force + the adhesive term: the most tensile total force over the overlap
    # equals JKR's -1.5 π W R* (to the optimiser's tolerance, 1e-6 relative).
    r_eff, e_eff, work = 0.25e-3, 1.14e8, 0.05

    def total(delta):
        hertz = 4 / 3 * e_eff * math.sqrt(r_eff) * delta**1.5
        return hertz - effects.jkr_adhesion_force(delta, r_eff, e_eff, work)

    best = minimize_scalar(total, bounds=(1e-14, 1e-6), method="bounded",
                           options={"xatol": 1e-16})
    assert best.fun == pytest.approx(-effects.jkr_pull_off_force_N(r_eff, work), rel=1e-6)
    a_crit = (9 * math.pi * work * r_eff**2 / (8 * e_eff)) ** (1 / 3)
    assert best.x == pytest.approx(a_crit**2 / r_eff, rel=1e-3)
    assert effects.jkr_adhesion_force(-1e-9, r_eff, e_eff, work) == 0.0


def test_effects_block_is_off_by_default_and_checks_input():
    config = load(effects.EffectsConfig, {}, "dem.effects")
    assert not config.gas_drag.enabled and not config.cohesion.enabled
    config = load(effects.EffectsConfig,
                  {"gas_drag": {"enabled": True, "gas": "co2", "pressure_Pa": "6.0e2"}})
    assert config.gas_drag.pressure_Pa == 600.0
    with pytest.raises(InputError, match="dem.effects.gas_drag.gas"):
        load(effects.EffectsConfig, {"gas_drag": {"gas": "xenon"}}, "dem.effects")
    with pytest.raises(InputError, match="dem.effects.cohesion.work_of_adhesion_Jm2"):
        load(effects.EffectsConfig, {"cohesion": {"work_of_adhesion_Jm2": -1}}, "dem.effects")



def _sim(particles, gravity, youngs_Pa=1.0e8, effects_block=None):
    """A solver built from a plain ``dem:`` block whose ``effects:`` switches the terms on."""
    from dem.simulation import Simulation

    sim = Simulation.from_dict({
        "gravity_mps2": gravity,
        "materials": {"grain": {"youngs_modulus_Pa": youngs_Pa, "poisson_ratio": 0.35,
                                "density_kgm3": 3000.0}},
        "pairs": [{"materials": ["grain", "grain"], "restitution": 0.5, "static_friction": 0.5,
                   "rolling_friction": 0.005}],
        "particles": {"explicit": particles},
        "effects": effects_block or {},
    })
    return sim, sim.terms


def test_falling_grain_in_the_solver_reaches_the_drag_terminal_velocity():
    # A 50 µm, 3000 kg/m³ grain falling from rest in air (Re ≈ 0.7): after 10 relaxation times
    # its speed is the root of weight = drag + buoyancy to 1e-4 (e^-10 of the gap is left, and
    # explicit integration at dt/τ ~ 1e-3 adds ~1e-4). A soft material (E = 10 kPa) allows a
    # long time step: there are no contacts, so only the Rayleigh-step check sees E.
    radius = 25e-6
    grain = {"material": "grain", "radius_m": radius, "position_m": [0.0, 0.0, 0.0]}
    sim, terms = _sim([grain], [0, 0, -G], 1.0e4, {"gas_drag": {"enabled": True}})
    assert len(terms) == 1
    v_stokes = 2 * 3000 * G * radius**2 / (9 * effects.gas_viscosity_Pas(293.15))
    tau = v_stokes / G
    sim.step(int(10 * tau / sim.dt_s))
    v_terminal = brentq(lambda v: _net_vertical_force(v, radius, 3000.0, "air", 101325.0)[0],
                        1e-6, 10 * v_stokes, xtol=1e-12)
    assert -sim.state.velocity_mps[0, 2] == pytest.approx(v_terminal, rel=1e-3)
    assert v_terminal < 0.95 * v_stokes  # the Schiller–Naumann correction is visible
    # In vacuum the same grain falls freely: v = g t exactly (velocity Verlet, constant force).
    sim, terms = _sim([grain], [0, 0, -G], 1.0e4,
                      {"gas_drag": {"enabled": True, "pressure_Pa": 0.0}})
    sim.step(1000)
    assert -sim.state.velocity_mps[0, 2] == pytest.approx(G * sim.time_s, rel=1e-9)


class _Pull:
    """Test term: pulls particle 0 along -x and particle 1 along +x with a force ramped to F."""

    def __init__(self, force_N, ramp_s):
        self.force_N, self.ramp_s = force_N, ramp_s

    def bind(self, sim):
        self.sim = sim

    def add_forces(self, state, force_N, torque_Nm):
        f = self.force_N * min(self.sim.time_s / self.ramp_s, 1.0)
        force_N[0, 0] -= f
        force_N[1, 0] += f


@pytest.mark.parametrize("fraction, stays", [(0.9, True), (1.1, False)])
def test_cohesive_pair_resists_up_to_the_jkr_pull_off_force(fraction, stays):
    # Two 1 mm grains (R* = 0.25 mm) with W = 0.05 J/m²: JKR pull-off 1.5 π W R* = 5.9e-5 N,
    # four times their weight. Pulled apart quasi-statically (ramp over 50 contact periods),
    # they hold at 90 % of it and separate at 110 %.
    work = 0.05
    e_eff = 1.0e8 / (2 * (1 - 0.35**2))
    r_eff = 0.25e-3
    delta_eq = (0.75 * math.sqrt(8 * math.pi * work / e_eff)) ** (4 / 3) * r_eff ** (1 / 3)
    gap = 1e-3 - delta_eq  # start at the zero-force overlap of Hertz + adhesion
    grains = [{"material": "grain", "radius_m": 5e-4, "position_m": [0.0, 0.0, 0.0]},
              {"material": "grain", "radius_m": 5e-4, "position_m": [gap, 0.0, 0.0]}]
    sim, _ = _sim(grains, [0, 0, 0],
                  effects_block={"cohesion": {"enabled": True, "work_of_adhesion_Jm2": work}})
    pull_off = effects.jkr_pull_off_force_N(r_eff, work)
    sim.add_force_term(_Pull(fraction * pull_off, 0.004))
    sim.step(int(0.006 / sim.dt_s))
    distance = sim.state.position_m[1, 0] - sim.state.position_m[0, 0]
    assert (distance < 1e-3) == stays


def test_cohesive_pair_rests_at_the_jkr_equilibrium_overlap():
    # Without external load, Hertz repulsion 4/3 E* √R* δ^1.5 balances the adhesion
    # √(8π W E* (R* δ)^1.5) at δ = (3/4 √(8π W/E*))^(4/3) R*^(1/3): two grains touching at
    # zero overlap are drawn in and settle there (damping e = 0.5) to 1 %.
    work = 0.05
    e_eff = 1.0e8 / (2 * (1 - 0.35**2))
    delta_eq = (0.75 * math.sqrt(8 * math.pi * work / e_eff)) ** (4 / 3) * (0.25e-3) ** (1 / 3)
    grains = [{"material": "grain", "radius_m": 5e-4, "position_m": [0.0, 0.0, 0.0]},
              {"material": "grain", "radius_m": 5e-4, "position_m": [1e-3 - 1e-9, 0.0, 0.0]}]
    sim, _ = _sim(grains, [0, 0, 0],
                  effects_block={"cohesion": {"enabled": True, "work_of_adhesion_Jm2": work}})
    sim.step(int(0.004 / sim.dt_s))
    overlap = 1e-3 - (sim.state.position_m[1, 0] - sim.state.position_m[0, 0])
    assert overlap == pytest.approx(delta_eq, rel=0.01)


def test_cohesion_kernel_equals_a_brute_force_sum_over_all_pairs():
    # A 4x4x4 cubic cluster of touching grains (overlaps up to 1 % of R): the kernel, fed by the
    # solver's neighbour list, must give each grain the same pull as summing over all pairs.
    rng = np.random.default_rng(3)
    r = 5e-4
    lattice = np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), -1).reshape(-1, 3)
    position = lattice * (2 * r * 0.995) + rng.uniform(-2e-6, 2e-6, (64, 3))
    grains = [{"material": "grain", "radius_m": r, "position_m": p.tolist()} for p in position]
    work = 0.05
    sim, (term,) = _sim(grains, [0, 0, 0],
                        effects_block={"cohesion": {"enabled": True, "work_of_adhesion_Jm2": work}})
    force = np.zeros((64, 3))
    term.add_forces(sim.state, force, np.zeros((64, 3)))
    e_eff = 1.0e8 / (2 * (1 - 0.35**2))
    expected = np.zeros((64, 3))
    for i in range(64):
        for j in range(64):
            d = position[j] - position[i]
            dist = np.linalg.norm(d)
            if i != j and dist < 2 * r:
                pull = effects.jkr_adhesion_force(2 * r - dist, r / 2, e_eff, work)
                expected[i] += pull * d / dist
    assert np.abs(expected).max() > 0
    np.testing.assert_allclose(force, expected, rtol=1e-12, atol=1e-18)


def test_relaxation_time_separates_dust_from_the_table_4_35_grains():
    # Table 4.35/4.36: Minex 3 (silica, 10 µm) "dispersed into dust" at 1 atm, the 1 mm YSZ
    # spheres did not. τ = ρ d²/(18 μ): 2650·(1e-5)²/(18·1.813e-5) = 0.81 ms (x1.017 slip
    # correction at Kn = 0.013), so a grain thrown at 1 m/s stops within ~1 mm; in vacuum
    # (Enceladus) never.
    tau = effects.stokes_relaxation_time_s(5e-6, 2650.0)
    assert tau == pytest.approx(2650 * 1e-10 / (18 * 1.813e-5) * 1.017, rel=0.005)
    assert effects.stokes_relaxation_time_s(5e-6, 2650.0, pressure_Pa=0.0) == math.inf
    # Consistency with the drag force: m / (3π μ d / C_c) at Re -> 0.
    rho, mu = effects.gas_density_kgm3(101325.0, 293.15), effects.gas_viscosity_Pas(293.15)
    lam = effects.mean_free_path_m(101325.0, 293.15)
    u = 1e-6
    fx, _, _ = effects.drag_force(np.array([u, 0.0, 0.0]), 5e-6, rho, mu, lam)
    mass = 2650 * 4 / 3 * math.pi * (5e-6) ** 3
    assert mass * u / fx == pytest.approx(tau, rel=1e-4)


# ------------------------------------------------------------ velocity-dependent restitution

VDR_R = 0.5e-3
VDR_GRAIN = {"youngs_modulus_Pa": 1.0e8, "poisson_ratio": 0.35, "density_kgm3": 3000.0}
VDR_WALL = {"youngs_modulus_Pa": 6.89e10, "poisson_ratio": 0.33, "density_kgm3": 2700.0}


def _vdr_impact(speed_mps, dissipative_constant_s, wall):
    """Realised normal COR of one impact (table 4.16 grain, Al wall) with VDR on."""
    from dem.simulation import Simulation

    def grain(x, v):
        return {"material": "grain", "radius_m": VDR_R, "position_m": x, "velocity_mps": v}

    pair = {"restitution": 0.5, "static_friction": 0.5, "rolling_friction": 0.005}
    if wall:
        particles = [grain([0, 0, VDR_R + 1e-7], [0, 0, -speed_mps])]
    else:
        particles = [grain([0, 0, 0], [speed_mps / 2, 0, 0]),
                     grain([2 * VDR_R + 1e-7, 0, 0], [-speed_mps / 2, 0, 0])]
    sim = Simulation.from_dict({
        # 1e-6 s: 24 steps per contact at 10 m/s (the auto 3e-6 s gives 8, where a single
        # impact's COR depends on where the steps fall by about 1 %, dem.materials)
        "gravity_mps2": [0, 0, 0], "dt_s": 1.0e-6,
        "materials": {"grain": VDR_GRAIN, "al": VDR_WALL},
        "pairs": [{"materials": ["grain", "grain"], **pair},
                  {"materials": ["grain", "al"], **pair}],
        "particles": {"explicit": particles},
        "walls": [{"type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1], "material": "al"}]
        if wall else [],
        "effects": {"velocity_dependent_restitution": {
            "enabled": True, "dissipative_constant_s": dissipative_constant_s}},
    })
    assert not sim.terms  # no force term: the compiled step path is kept
    step_through_impact(sim)
    if wall:
        return sim.state.velocity_mps[0, 2] / speed_mps
    return np.diff(sim.state.velocity_mps[:, 0])[0] / speed_mps


def _vdr_effective(wall):
    """E*, R*, m* of the grain on the wall or on another grain."""
    def compliance(m):
        return (1 - m["poisson_ratio"] ** 2) / m["youngs_modulus_Pa"]

    mass = VDR_GRAIN["density_kgm3"] * 4 / 3 * math.pi * VDR_R**3
    if wall:
        return 1 / (compliance(VDR_GRAIN) + compliance(VDR_WALL)), VDR_R, mass
    return 1 / (2 * compliance(VDR_GRAIN)), VDR_R / 2, mass / 2


def test_vdr_is_off_by_default_and_checks_input():
    config = load(effects.EffectsConfig, {}, "dem.effects")
    assert not config.velocity_dependent_restitution.enabled
    assert config.velocity_dependent_restitution.dissipative_constant_s == 0.0
    with pytest.raises(InputError, match="velocity_dependent_restitution.dissipative_constant_s"):
        load(effects.EffectsConfig, {"velocity_dependent_restitution": {
            "enabled": True, "dissipative_constant_s": -1e-6}}, "dem.effects")


def test_viscoelastic_series_matches_the_exact_model_at_weak_damping():
    # The model's COR depends on c alone; the two-term closed form (Ramírez et al. 1999) differs
    # from the exact integration by the delayed-recovery term h5 c^(5/2), h5 ≈ 0.27 (Schwager &
    # Pöschel 2008): measured (exact - series)/c^(5/2) = 0.254 at c = 1e-3 and 0.21 at 1e-2.
    for c in (1e-3, 1e-2):
        exact = effects.materials.damped_hertz_restitution(c, 0.5)
        series = 1 - effects.VISCOELASTIC_C1 * c + 0.6 * (effects.VISCOELASTIC_C1 * c) ** 2
        assert 0.15 * c**2.5 < exact - series < 0.3 * c**2.5
    assert effects.VISCOELASTIC_C1 == pytest.approx(1.15344, abs=1e-5)


@pytest.mark.parametrize("wall", [True, False], ids=["sphere-plane", "sphere-sphere"])
def test_vdr_restitution_falls_with_impact_speed_as_the_series(wall):
    # A is set so that c = 0.1 at 10 m/s; from 0.1 to 10 m/s c runs 0.04..0.1 and e 0.955..0.893.
    # Series truncation: 0.27 c^(5/2) <= 8.5e-4 (0.1 % of e); the solver's discretisation
    # (exact-mode damping of dem.contact, >= 24 steps per contact) measured within 0.05 % of the
    # exact model and 0.07 % of the series.
    # Hence 0.2 %, 10x tighter than the 2 % fall of e over the decade it must resolve.
    e_eff, r_eff, m_eff = _vdr_effective(wall)
    a_s = 0.1 / effects.viscoelastic_damping_number(10.0, 1.0, e_eff, r_eff, m_eff)
    realised = []
    for v in (0.1, 1.0, 10.0):
        cor = _vdr_impact(v, a_s, wall)
        assert cor == pytest.approx(
            effects.viscoelastic_restitution_series(v, a_s, e_eff, r_eff, m_eff), rel=2e-3)
        realised.append(cor)
    assert realised[0] > realised[1] > realised[2]


def test_vdr_strong_damping_matches_the_exact_model():
    # c = 0.5 at 10 m/s (e = 0.595), where the series is off by 4 %: the solver against the
    # exact integration of the same model (dem.materials.damped_hertz_restitution), measured
    # +0.24 %; 1 % is the exact-mode bar of issue 3.
    e_eff, r_eff, m_eff = _vdr_effective(True)
    a_s = 0.5 / effects.viscoelastic_damping_number(10.0, 1.0, e_eff, r_eff, m_eff)
    exact = effects.viscoelastic_restitution(10.0, a_s, e_eff, r_eff, m_eff)
    assert exact == pytest.approx(0.595, abs=0.002)
    assert _vdr_impact(10.0, a_s, True) == pytest.approx(exact, rel=0.01)
