"""One and two-body contacts against closed forms: Hertz impact, restitution, friction, rolling."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from dem import materials
from dem.simulation import Simulation
from impact import step_through_impact

R = 0.5e-3
YSZ = {"youngs_modulus_Pa": 2.0e11, "poisson_ratio": 0.3, "density_kgm3": 6000.0}
AL = {"youngs_modulus_Pa": 6.89e10, "poisson_ratio": 0.33, "density_kgm3": 2700.0}
FLOOR = {"type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1], "material": "al"}


def block(particles, e=1.0, mu_s=0.0, mu_r=0.0, dt=None, gravity=(0, 0, 0), mode="exact",
          walls=(FLOOR,), soft=None):
    """A dem: block with particle material `p` (YSZ unless `soft` overrides) and wall `al`."""
    pair = {"restitution": e, "static_friction": mu_s, "rolling_friction": mu_r}
    return {
        "gravity_mps2": list(gravity), "dt_s": "auto" if dt is None else dt,
        "restitution_mode": mode, "materials": {"p": soft or YSZ, "al": AL},
        "pairs": [{"materials": ["p", "p"], **pair}, {"materials": ["p", "al"], **pair}],
        "particles": {"explicit": particles}, "walls": list(walls),
    }


def ball(x, v=(0, 0, 0), w=(0, 0, 0), r=R):
    return {"material": "p", "radius_m": r, "position_m": list(x), "velocity_mps": list(v),
            "angular_velocity_radps": list(w)}


def effective(pair_wall: bool):
    """E*, R*, m* of a YSZ sphere on Al (wall) or on another YSZ sphere."""
    tables = materials.build_tables({"p": tuple(YSZ.values()), "al": tuple(AL.values())},
                                    [("p", "p", 1, 0, 0), ("p", "al", 1, 0, 0)])
    m = YSZ["density_kgm3"] * 4 / 3 * math.pi * R**3
    if pair_wall:
        return tables.pair_params[0, 1, materials.PAIR_YOUNGS], R, m
    return tables.pair_params[0, 0, materials.PAIR_YOUNGS], R / 2, m / 2


def run_impact(sim, gap_of, max_steps=200_000):
    """Step until the contact ends; returns (duration, max overlap, max normal force)."""
    in_contact, steps, worst_gap, worst_force = False, 0, 0.0, 0.0
    for _ in range(max_steps):
        sim.step(1)
        gap, force = gap_of(sim)
        if gap < 0:
            in_contact = True
            steps += 1
            worst_gap, worst_force = min(worst_gap, gap), max(worst_force, force)
        elif in_contact:
            return steps * sim.dt_s, -worst_gap, worst_force
    raise AssertionError("impact did not finish")


# Hertz (Johnson 1985, §11.4): δmax = (15 m* v²/(16 E* √R*))^(2/5), Fmax = 4/3 E* √R* δmax^1.5,
# t_c = 2 δmax/v ∫0^1 dx/√(1 - x^(5/2)) = 2.9432 δmax/v.
HERTZ_DURATION = 2 * quad(lambda x: 1 / math.sqrt(1 - x**2.5), 0, 1)[0]


@pytest.mark.parametrize("wall", [True, False], ids=["sphere-plane", "sphere-sphere"])
def test_elastic_impact_matches_hertz(wall):
    v = 1.0
    e_eff, r_eff, m_eff = effective(wall)
    delta_max = (15 * m_eff * v**2 / (16 * e_eff * math.sqrt(r_eff))) ** 0.4
    force_max = 4 / 3 * e_eff * math.sqrt(r_eff) * delta_max**1.5
    duration = HERTZ_DURATION * delta_max / v
    dt = duration / 400  # 400 steps per contact: counting steps resolves t_c to 0.25 %
    if wall:
        sim = Simulation.from_dict(block([ball((0, 0, R + 1e-7), (0, 0, -v))], dt=dt))

        def gap_of(s):
            return s.state.position_m[0, 2] - R, s.state.force_N[0, 2]
    else:
        sim = Simulation.from_dict(block([ball((0, 0, 0), (v / 2, 0, 0)),
                                          ball((2 * R + 1e-7, 0, 0), (-v / 2, 0, 0))], dt=dt,
                                         walls=()))

        def gap_of(s):
            return (s.state.position_m[1, 0] - s.state.position_m[0, 0] - 2 * R,
                    s.state.force_N[1, 0])
    got_duration, got_delta, got_force = run_impact(sim, gap_of)
    # The bar is 2 %; at 400 steps per contact the discretisation error is ~0.3 %.
    assert got_duration == pytest.approx(duration, rel=0.02)
    assert got_delta == pytest.approx(delta_max, rel=0.02)
    assert got_force == pytest.approx(force_max, rel=0.02)


DROP_SPEED_MPS = math.sqrt(2 * 9.81 * 0.150)  # 150 mm drop of table 4.29 / drop_ysz_150mm


def impact_restitution(e, wall, dt, v=DROP_SPEED_MPS, mode="exact"):
    """Realised normal COR of one sphere-wall or sphere-sphere impact (no gravity)."""
    if wall:
        sim = Simulation.from_dict(block([ball((0, 0, R + 1e-7), (0, 0, -v))], e=e, dt=dt,
                                         mode=mode))
    else:
        sim = Simulation.from_dict(block([ball((0, 0, 0), (v / 2, 0, 0)),
                                          ball((2 * R + 1e-7, 0, 0), (-v / 2, 0, 0))], e=e, dt=dt,
                                         mode=mode, walls=()))
    step_through_impact(sim)
    if wall:
        return sim.state.velocity_mps[0, 2] / v
    return np.diff(sim.state.velocity_mps[:, 0])[0] / v


@pytest.mark.parametrize("dt_factor", [None, 0.4], ids=["auto", "explicit-0.4-rayleigh"])
@pytest.mark.parametrize("e", [0.1, 0.5, 0.9, 0.95])
@pytest.mark.parametrize("wall", [True, False], ids=["sphere-plane", "sphere-sphere"])
def test_exact_mode_realises_restitution(e, wall, dt_factor):
    # Issue 3's bar is 1 % over e in [0.1, 0.95]: a laboratory drop test (table 4.29, eq. 4.29's
    # E_r = 0.01) measures e to about that, so a solver error below it does not show in the
    # comparison. The impact is the 150 mm drop of drop_ysz_150mm (1.7 m/s, 1 mm YSZ on Al), at
    # the auto step (0.2 x Rayleigh: 26-47 steps per contact) and at an explicit 0.4 x Rayleigh
    # (the coarsest auto allows: 13-35 steps). Measured: within 0.45 % everywhere (worst:
    # sphere-sphere e = 0.1 at auto, -0.40 %; e = 0.9 at 0.4 x, -0.22 %). Before the
    # discrete-consistent damping of dem.contact this was -1.6 % (wall) and -2.5 % (pair) at
    # e = 0.1 and auto dt.
    dt = None
    if dt_factor is not None:
        dt = dt_factor * materials.rayleigh_time_step(R, YSZ["density_kgm3"],
                                                      YSZ["youngs_modulus_Pa"],
                                                      YSZ["poisson_ratio"])
    assert impact_restitution(e, wall, dt) == pytest.approx(e, rel=0.01)


@pytest.mark.parametrize("e", [0.1, 0.5, 0.9])
def test_exact_mode_restitution_independent_of_impact_speed(e):
    # The damped-Hertz COR depends on beta alone (dem.materials), so from 0.1 to 10 m/s (the
    # contact time changes by 10^0.4 = 2.5x, 26-65 steps at auto dt) the input e must hold.
    # Measured worst: +0.36 % (e = 0.1, 10 m/s, 26 steps per contact).
    for v in (0.1, 10.0):
        assert impact_restitution(e, True, None, v=v) == pytest.approx(e, rel=0.01)


def test_tsuji_mode_drifts_where_exact_does_not():
    """Same coarse step: tsuji (eq. 4.9 + tensile damping, as LIGGGHTS) drifts from e = 0.1."""
    realised = {mode: impact_restitution(0.1, True, None, v=1.0, mode=mode)
                for mode in ("exact", "tsuji")}
    # measured at 0.2 x Rayleigh: exact +0.12 %, tsuji -3 %; the drift ordering is the claim.
    assert abs(realised["tsuji"] / 0.1 - 1) > 10 * abs(realised["exact"] / 0.1 - 1)


def oblique(psi, e=0.5, mu=0.3, vn=0.5):
    """Rebound of a sphere hitting the floor with v_t = psi μ (1+e) v_n; returns (v_t', ω'R)."""
    vt = psi * mu * (1 + e) * vn
    sim = Simulation.from_dict(block([ball((0, 0, R + 1e-7), (vt, 0, -vn))], e=e, mu_s=mu))
    sim.step(3000)
    assert sim.state.contact_count[0] == 0
    return vt, sim.state.velocity_mps[0, 0], sim.state.angular_velocity_radps[0, 1] * R


def test_oblique_impact_sliding_regime_matches_rigid_body_theory():
    # Rigid-body impact with Coulomb friction (Maw, Barber & Fawcett 1976; Thornton 2011): the
    # contact slides throughout when v_t > 7/2 μ (1+e) v_n, and then
    # v_t' = v_t - μ(1+e) v_n, ω' R = 5/2 μ (1+e) v_n.  Measured within 0.1 % from just above
    # the transition (ψ = 4) on; 1 % allows for the time step.
    e, mu, vn = 0.5, 0.3, 0.5
    for psi in (4.0, 5.0, 10.0):
        vt, vt_after, spin = oblique(psi, e, mu, vn)
        assert vt_after == pytest.approx(vt - mu * (1 + e) * vn, rel=0.01)
        assert spin == pytest.approx(2.5 * mu * (1 + e) * vn, rel=0.01)


def test_oblique_impact_sticks_below_the_transition():
    # Below ψ = 7/2 the contact point stops slipping during the impact (rigid body: rolling,
    # ω' R = 5/7 v_t).  With the tangential spring the rebound spin stays below the sliding
    # value 5/(2ψ) v_t and near 5/7 v_t: the spring's elastic recoil (Maw et al. 1976) moves it
    # by -4 % (ψ = 0.5) to +11 % (ψ = 3) here, hence 12 %.
    for psi in (0.5, 1.0, 3.0):
        vt, _, spin = oblique(psi)
        assert spin < 2.5 / psi * vt * 0.99
        assert spin == pytest.approx(5 / 7 * vt, rel=0.12)


def test_rolling_sphere_stops_where_epsd2_predicts():
    # Rolling on a plane with torque μr R m g opposing it (eq. 4.16, R_r = R for a wall):
    # d/dt(½ m v² + ½ I ω²) = -μr R m g ω with v = ω R, I = 2/5 m R², so
    # a = -5/7 μr g and the sphere stops after s = 7 v0² / (10 μr g).
    soft = {"youngs_modulus_Pa": 1.0e6, "poisson_ratio": 0.3, "density_kgm3": 3000.0}
    r, v0, mu_r, g = 1.0e-3, 0.05, 0.05, 9.81
    m = soft["density_kgm3"] * 4 / 3 * math.pi * r**3
    e_eff = 1 / ((1 - 0.3**2) / 1e6 + (1 - 0.33**2) / 6.89e10)
    sag = (3 * m * g / (4 * e_eff * math.sqrt(r))) ** (2 / 3)  # static Hertz overlap
    sim = Simulation.from_dict(block([ball((0, 0, r - sag), (v0, 0, 0), (0, v0 / r, 0), r=r)],
                                     e=0.5, mu_s=0.5, mu_r=mu_r, gravity=(0, 0, -g), soft=soft))
    stop = 7 * v0**2 / (10 * mu_r * g)
    stop_s = v0 / (5 / 7 * mu_r * g)
    sim.step(int(1.2 * stop_s / sim.dt_s))
    rest = []
    for _ in range(10):  # EPSD2 has no rolling damping: the sphere rocks a little at rest
        sim.step(int(0.03 * stop_s / sim.dt_s))
        rest.append(sim.state.position_m[0, 0])
    # 2 %: the rolling spring's static deflection and the settling of the start are far smaller.
    assert np.mean(rest) == pytest.approx(stop, rel=0.02)
    assert np.ptp(rest) < 0.01 * stop  # stopped, not creeping


def test_elastic_frictionless_energy_is_conserved():
    # e = 1, μ = 0: NVE velocity Verlet on the Hertz potential (2/5) k δ^(5/2), k = 4/3 E* √R*.
    rng = np.random.default_rng(0)
    # two rows of three, each row compressed towards its middle ball: repeated collisions
    particles = [ball((k * 2.02 * R, y, 0.0), (v, 0.1 * y / R, 0.0), rng.uniform(-1e3, 1e3, 3))
                 for y in (0.0, 2.5 * R) for k, v in ((-1, 0.4), (0, 0.0), (1, -0.4))]
    rayleigh = materials.rayleigh_time_step(R, YSZ["density_kgm3"], YSZ["youngs_modulus_Pa"],
                                            YSZ["poisson_ratio"])
    # The Hertz force is not smooth at first touch (δ^1.5), so the energy error of each
    # collision does not return fully; 0.02 x Rayleigh (~400 steps per contact) brings it from
    # 3e-5 (at 0.2 x Rayleigh) below the 1e-6.
    sim = Simulation.from_dict(block(particles, walls=(), dt=0.02 * rayleigh))

    def energy(s):
        kinetic = 0.5 * np.sum(s.state.mass_kg * np.sum(s.state.velocity_mps**2, axis=1)
                               + s.state.inertia_kgm2 * np.sum(s.state.angular_velocity_radps**2,
                                                               axis=1))
        x = s.state.position_m
        elastic = 0.0
        e_eff, r_eff, _ = effective(False)
        for i in range(len(x)):
            for j in range(i + 1, len(x)):
                delta = 2 * R - np.linalg.norm(x[i] - x[j])
                if delta > 0:
                    elastic += 0.4 * 4 / 3 * e_eff * math.sqrt(r_eff) * delta**2.5
        return kinetic + elastic

    start = energy(sim)
    touched = 0
    for _ in range(10_000):
        sim.step(1)
        touched += int(sim.state.contact_count.sum() > 0)
    assert touched > 200  # steps in contact: the collisions happened
    assert energy(sim) == pytest.approx(start, rel=1e-6)


def test_collision_conserves_momentum():
    # Oblique collision with friction, spin and rolling resistance: the full neighbour list
    # evaluates each contact from both sides with exactly opposite results, so linear and
    # angular momentum are conserved to round-off (1e-12 relative).
    particles = [ball((0, 0, 0), (0.7, 0.1, 0.0), (30, -10, 5)),
                 ball((2 * R + 1e-7, 0.4 * R, 0.1 * R), (-0.3, 0.0, 0.2), (0, 40, 0))]
    sim = Simulation.from_dict(block(particles, e=0.5, mu_s=0.5, mu_r=0.1, walls=()))
    s = sim.state

    def momenta():
        p = np.sum(s.mass_kg[:, None] * s.velocity_mps, axis=0)
        spin = s.inertia_kgm2[:, None] * s.angular_velocity_radps
        orbit = np.cross(s.position_m, s.mass_kg[:, None] * s.velocity_mps)
        return p, np.sum(spin + orbit, axis=0)

    p0, l0 = momenta()
    touched = False
    for _ in range(60):
        sim.step(50)
        touched |= bool(s.contact_count.sum())
    assert touched
    p1, l1 = momenta()
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-12 * np.abs(p0).max())
    # the lever arms add up to the centre distance, so the pair torques cancel as well
    np.testing.assert_allclose(l1, l0, rtol=0, atol=1e-12 * np.abs(l0).max())
