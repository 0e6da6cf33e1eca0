"""Gas drag and JKR cohesion force terms against closed forms."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from dem import effects
from dem.errors import InputError
from dem.schema import load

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
