"""Extra per-particle forces, off by default: gas drag and JKR cohesion, for sim-to-real diagnosis.

The dissertation's test campaign ran at 1 atm (§4.3.2, tables 4.35–4.36) and blames the drag of
air for the dispersion of the fine Minex grains, while the Enceladus case is near vacuum; the
JKR cohesion model is the one named in §4.2.2 ("an additional normal force tending to maintain the
contact ... proportional to particle contact area and to cohesion energy density"). Both are
exposed as plain floats so that a diagnosis can switch them on and fit them.

Gas drag (per particle, Schiller–Naumann): with the slip velocity ``u = v_gas - v``,
``Re = ρ_g |u| d / μ``, ``C_d = 24/Re (1 + 0.15 Re^0.687)`` for Re < 1000 and 0.44 above,
``F = ½ ρ_g C_d (π R²) |u| u / C_c``. It is evaluated as ``3π μ d (1 + 0.15 Re^0.687) u / C_c``
below Re = 1000, which is the same expression without the 0/0 at u = 0. ``C_c`` is the
Cunningham slip correction ``1 + Kn (1.257 + 0.4 exp(-1.1/Kn))`` (Davies 1945), ``Kn = 2λ/d``,
mean free path ``λ = μ/p √(π R T / (2 M))``: ≈1 for 1 mm grains at 1 atm (Kn ~ 1e-4), and it
makes the drag vanish as p -> 0 (vacuum) instead of tending to the pressure-independent Stokes
force. The gas density is the ideal-gas ``ρ_g = p M / (R T)``, the viscosity Sutherland's law
``μ = μ0 (T/T0)^1.5 (T0 + S)/(T + S)`` per species (:data:`GASES`). Buoyancy ``-ρ_g V g`` is
added (optional) so that the Stokes terminal velocity is ``2 (ρ_p - ρ_g) g R² / (9 μ)``.

Cohesion (particle pairs in contact, "simplified JKR"): the JKR force of a contact of radius a is
``F = 4E* a³/(3R*) - √(8π W E* a³)`` (Johnson, Kendall & Roberts 1971). The Hertz part is the
core's elastic contact force; this term adds the adhesive part ``-√(8π W E* a³)`` with the
Hertzian contact radius ``a = √(R* δ)``. The sum is minimal (most tensile) at
``a³ = 9π W R*² / (8 E*)`` where it equals the JKR pull-off force ``-1.5 π W R*`` exactly; W is
the work of adhesion (2γ for two like surfaces of surface energy γ), in J/m². Unlike full JKR
there is no neck beyond δ = 0 (the attraction ends when the overlap does), so separation needs
no hysteresis bookkeeping.

Velocity-dependent restitution (``velocity_dependent_restitution``, all pairs): the viscoelastic
normal force of Brilliantov et al. (1996), ``F_n = K (δ^(3/2) + 3/2 A √δ δ')`` with K = 4/3 E*
√R* and the dissipative constant A (s), clamped at F_n >= 0 (the spheres part before δ returns
to zero: the "delayed recovery" of Schwager & Pöschel 2008). It replaces the normal damping of
the pair restitution (``dem.materials.use_viscoelastic_damping``); the COR then falls with the
impact speed v: with ``c = 3/2 A (K/m*)^(2/5) v^(1/5)``,
``e = 1 - C1 c + C2 c² + O(c^(5/2))``, ``C1 = Γ(3/5) √π / (2^(1/5) 5^(2/5) Γ(21/10)) = 1.15345``,
``C2 = 3/5 C1²`` (Ramírez, Pöschel, Brilliantov & Schwager 1999); the c^(5/2) term, ≈ +0.27,
is the delayed recovery's (Schwager & Pöschel 2008, and the integration of
:func:`dem.materials.damped_hertz_restitution`). :func:`viscoelastic_restitution` gives the
exact COR of the model at any c.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit, prange
from scipy.special import gamma

from dem import materials
from dem.schema import block, spec

GAS_CONSTANT_JmolK = 8.314462618


@dataclass(frozen=True)
class Gas:
    """Molar mass and Sutherland constants of one gas (White, *Viscous Fluid Flow*, table 1-2;
    air: the standard 1.716e-5 Pa s at 273.15 K with S = 110.4 K)."""

    molar_mass_kgmol: float
    viscosity_ref_Pas: float
    temperature_ref_K: float
    sutherland_K: float


GASES = {
    "air": Gas(0.0289647, 1.716e-5, 273.15, 110.4),
    "n2": Gas(0.0280134, 1.663e-5, 273.0, 107.0),
    "o2": Gas(0.0319988, 1.919e-5, 273.0, 139.0),
    "co2": Gas(0.0440095, 1.370e-5, 273.0, 222.0),
    "h2o": Gas(0.0180153, 1.12e-5, 350.0, 1064.0),
    "ar": Gas(0.039948, 2.125e-5, 273.0, 144.0),
    "h2": Gas(0.00201588, 8.411e-6, 273.0, 97.0),
    "ch4": Gas(0.0160425, 1.199e-5, 273.0, 198.0),
}

GasName = Literal["air", "n2", "o2", "co2", "h2o", "ar", "h2", "ch4"]


def gas_density_kgm3(pressure_Pa: float, temperature_K: float, gas: str = "air") -> float:
    """Ideal-gas density ``ρ = p M / (R T)``, kg/m³."""
    return pressure_Pa * GASES[gas].molar_mass_kgmol / (GAS_CONSTANT_JmolK * temperature_K)


def gas_viscosity_Pas(temperature_K: float, gas: str = "air") -> float:
    """Dynamic viscosity from Sutherland's law ``μ0 (T/T0)^1.5 (T0 + S)/(T + S)``, Pa s."""
    g = GASES[gas]
    ratio = temperature_K / g.temperature_ref_K
    return g.viscosity_ref_Pas * ratio**1.5 * (g.temperature_ref_K + g.sutherland_K) / (
        temperature_K + g.sutherland_K)


def mean_free_path_m(pressure_Pa: float, temperature_K: float, gas: str = "air") -> float:
    """Gas mean free path ``λ = μ/p √(π R T / (2 M))``, m (inf in vacuum)."""
    if pressure_Pa == 0.0:
        return math.inf
    speed = math.sqrt(math.pi * GAS_CONSTANT_JmolK * temperature_K /
                      (2.0 * GASES[gas].molar_mass_kgmol))
    return gas_viscosity_Pas(temperature_K, gas) / pressure_Pa * speed


def stokes_relaxation_time_s(radius_m: float, density_kgm3: float, pressure_Pa: float = 101325.0,
                             temperature_K: float = 293.15, gas: str = "air") -> float:
    """Velocity relaxation time of a grain in the Stokes regime, ``τ = C_c ρ_p d² / (18 μ)``, s.

    A grain thrown at speed v travels about ``v τ`` before the gas stops it (low Re): the
    scale of the dust of table 4.36's fine Minex grains (10 µm, τ ~ 1 ms at 1 atm). Infinite in
    vacuum.
    """
    free_path = mean_free_path_m(pressure_Pa, temperature_K, gas)
    if free_path == math.inf:
        return math.inf
    knudsen = free_path / radius_m
    slip = 1.0 + knudsen * (1.257 + 0.4 * math.exp(-1.1 / knudsen))
    viscosity = gas_viscosity_Pas(temperature_K, gas)
    return slip * density_kgm3 * (2.0 * radius_m) ** 2 / (18.0 * viscosity)


def drag_coefficient(reynolds: float) -> float:
    """Schiller–Naumann drag coefficient: ``24/Re (1 + 0.15 Re^0.687)``, 0.44 above Re = 1000."""
    if reynolds >= 1000.0:
        return 0.44
    return 24.0 / reynolds * (1.0 + 0.15 * reynolds**0.687)


@njit(cache=True)
def drag_force(slip_mps, radius_m, density_kgm3, viscosity_Pas, free_path_m):
    """Drag on a sphere of radius R moving with slip velocity ``u = v_gas - v``, N (x, y, z)."""
    ux, uy, uz = slip_mps
    speed = math.sqrt(ux * ux + uy * uy + uz * uz)
    diameter = 2.0 * radius_m
    if free_path_m == math.inf or speed == 0.0:
        return 0.0, 0.0, 0.0
    knudsen = 2.0 * free_path_m / diameter
    slip = 1.0 + knudsen * (1.257 + 0.4 * math.exp(-1.1 / knudsen))
    reynolds = density_kgm3 * speed * diameter / viscosity_Pas
    if reynolds < 1000.0:
        coef = 3.0 * math.pi * viscosity_Pas * diameter * (1.0 + 0.15 * reynolds**0.687) / slip
    else:
        coef = 0.5 * density_kgm3 * 0.44 * math.pi * radius_m * radius_m * speed / slip
    return coef * ux, coef * uy, coef * uz


@njit(cache=True)
def add_gas_drag(velocity_mps, radius_m, gas_velocity_mps, density_kgm3, viscosity_Pas,
                 free_path_m, buoyancy_mps2, active, force_N):
    """Add drag and buoyancy ``-ρ_g V g`` to ``force_N`` (row i only).

    Args:
        velocity_mps: [n, 3] particle velocities, m/s.
        radius_m: [n] radii, m.
        gas_velocity_mps: float64[3] uniform gas velocity, m/s.
        density_kgm3, viscosity_Pas, free_path_m: gas state (see module docstring).
        buoyancy_mps2: float64[3] ``-ρ_g g`` per unit volume: the buoyancy force is this times
            the particle volume (zeros to disable).
        active: [n] bool, particles that feel the gas.
        force_N: [n, 3] force accumulator, N (added to in place).
    """
    slip = np.empty(3)
    for i in range(velocity_mps.shape[0]):
        if not active[i]:
            continue
        for k in range(3):
            slip[k] = gas_velocity_mps[k] - velocity_mps[i, k]
        fx, fy, fz = drag_force(slip, radius_m[i], density_kgm3, viscosity_Pas, free_path_m)
        volume = 4.0 / 3.0 * math.pi * radius_m[i] ** 3
        force_N[i, 0] += fx + buoyancy_mps2[0] * volume
        force_N[i, 1] += fy + buoyancy_mps2[1] * volume
        force_N[i, 2] += fz + buoyancy_mps2[2] * volume


@njit(cache=True)
def jkr_adhesion_force(delta_m, r_eff_m, e_eff_Pa, work_Jm2):
    """Adhesive (attractive, >= 0) part ``√(8π W E* a³)`` of the JKR force, a = √(R* δ), N."""
    if delta_m <= 0.0 or work_Jm2 <= 0.0:
        return 0.0
    a3 = (r_eff_m * delta_m) ** 1.5
    return math.sqrt(8.0 * math.pi * work_Jm2 * e_eff_Pa * a3)


@njit(cache=True)
def _adhesion_on(i, j, position_m, radius_m, material_id, e_eff_Pa, work_Jm2, force_N):
    """Add to row i the adhesive pull of particle j, if they overlap."""
    dx = position_m[j, 0] - position_m[i, 0]
    dy = position_m[j, 1] - position_m[i, 1]
    dz = position_m[j, 2] - position_m[i, 2]
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    delta = radius_m[i] + radius_m[j] - dist
    if delta <= 0.0 or dist == 0.0:
        return
    r_eff = radius_m[i] * radius_m[j] / (radius_m[i] + radius_m[j])
    pull = jkr_adhesion_force(delta, r_eff, e_eff_Pa[material_id[i], material_id[j]],
                              work_Jm2) / dist
    force_N[i, 0] += pull * dx
    force_N[i, 1] += pull * dy
    force_N[i, 2] += pull * dz


@njit(cache=True, parallel=True)
def add_cohesion(position_m, radius_m, material_id, active, neighbours, count, reverse_start,
                 reverse_slot, e_eff_Pa, work_Jm2, force_N):
    """Add the JKR adhesive force of every particle–particle contact to ``force_N`` (row i only).

    Args:
        position_m: [n, 3] m.  radius_m: [n] m.  material_id: [n] int32.  active: [n] bool.
        neighbours, count, reverse_start, reverse_slot: the half neighbour list of
            ``dem.neighbours`` (row i lists the partners j > i; the reverse index lists, for j,
            the flat slots ``i * capacity + b`` of the rows that list j).
        e_eff_Pa: [M, M] equivalent Young's modulus E* per material pair, Pa.
        work_Jm2: work of adhesion W, J/m².
        force_N: [n, 3] force accumulator, N (added to in place).
    """
    capacity = neighbours.shape[1]
    for i in prange(position_m.shape[0]):
        if not active[i]:
            continue
        for s in range(count[i]):
            j = neighbours[i, s]
            if active[j]:
                _adhesion_on(i, j, position_m, radius_m, material_id, e_eff_Pa, work_Jm2, force_N)
        for k in range(reverse_start[i], reverse_start[i + 1]):
            j = reverse_slot[k] // capacity
            if active[j]:
                _adhesion_on(i, j, position_m, radius_m, material_id, e_eff_Pa, work_Jm2, force_N)


def jkr_pull_off_force_N(r_eff_m: float, work_Jm2: float) -> float:
    """JKR pull-off force ``1.5 π W R*``, N."""
    return 1.5 * math.pi * work_Jm2 * r_eff_m


@block
class GasDragConfig:
    """Drag and buoyancy of a uniform gas (module docstring)."""

    enabled: bool = spec("apply gas drag", default=False)
    gas: GasName = spec("gas species", default="air")
    pressure_Pa: float = spec("gas pressure (0: vacuum, no drag)", unit="Pa", default=101325.0,
                              ge=0)
    temperature_K: float = spec("gas temperature", unit="K", default=293.15, gt=0)
    velocity_mps: tuple[float, float, float] = spec("gas velocity (wind)", unit="m/s",
                                                    default=(0.0, 0.0, 0.0))
    buoyancy: bool = spec("add the buoyancy -ρ_g V g", default=True)


@block
class CohesionConfig:
    """Simplified-JKR cohesion between particles in contact (module docstring)."""

    enabled: bool = spec("apply cohesion", default=False)
    work_of_adhesion_Jm2: float = spec("JKR work of adhesion W (2γ for like surfaces)",
                                       unit="J/m^2", default=0.0, ge=0)


@block
class VelocityDependentRestitutionConfig:
    """Viscoelastic normal damping for all pairs, COR falling with impact speed (module docs)."""

    enabled: bool = spec("replace the pair-restitution normal damping", default=False)
    dissipative_constant_s: float = spec(
        "dissipative constant A of F_n = K (δ^1.5 + 1.5 A √δ dδ/dt) (fit prior: 1e-8..3e-5 s)",
        unit="s", default=0.0, ge=0, le=1.0e-3)


@block
class EffectsConfig:
    """The ``effects:`` block: extra force terms, all off by default."""

    gas_drag: GasDragConfig = spec("gas drag and buoyancy", default=GasDragConfig())
    cohesion: CohesionConfig = spec("JKR cohesion", default=CohesionConfig())
    velocity_dependent_restitution: VelocityDependentRestitutionConfig = spec(
        "viscoelastic damping (Brilliantov et al. 1996) instead of the pair restitution",
        default=VelocityDependentRestitutionConfig())


VISCOELASTIC_C1 = gamma(0.6) * math.sqrt(math.pi) / (2.0**0.2 * 5.0**0.4 * gamma(2.1))
"""First coefficient of the viscoelastic COR series, 1.15345 (Ramírez et al. 1999)."""


def viscoelastic_damping_number(impact_speed_mps: float, dissipative_constant_s: float,
                                youngs_eff_Pa: float, radius_eff_m: float,
                                mass_eff_kg: float) -> float:
    """``c = 3/2 A (K/m*)^(2/5) v^(1/5)``, K = 4/3 E* √R*: the one number the COR depends on."""
    stiffness = 4.0 / 3.0 * youngs_eff_Pa * math.sqrt(radius_eff_m)
    return (1.5 * dissipative_constant_s * (stiffness / mass_eff_kg) ** 0.4
            * impact_speed_mps**0.2)


def viscoelastic_restitution(impact_speed_mps: float, dissipative_constant_s: float,
                             youngs_eff_Pa: float, radius_eff_m: float,
                             mass_eff_kg: float) -> float:
    """Exact normal COR of the viscoelastic impact (numerical, any damping), see module docs.

    Args:
        impact_speed_mps: normal approach speed v, m/s.
        dissipative_constant_s: A, s.
        youngs_eff_Pa, radius_eff_m, mass_eff_kg: E* (Pa), R* (m), m* (kg) of the pair (a wall:
            R* = R, m* = m).
    """
    number = viscoelastic_damping_number(impact_speed_mps, dissipative_constant_s,
                                         youngs_eff_Pa, radius_eff_m, mass_eff_kg)
    return materials.damped_hertz_restitution(number, 0.5)


def viscoelastic_restitution_series(impact_speed_mps: float, dissipative_constant_s: float,
                                    youngs_eff_Pa: float, radius_eff_m: float,
                                    mass_eff_kg: float) -> float:
    """``1 - C1 c + 3/5 C1² c²`` (same arguments): within 0.27 c^(5/2) of the exact COR."""
    number = viscoelastic_damping_number(impact_speed_mps, dissipative_constant_s,
                                         youngs_eff_Pa, radius_eff_m, mass_eff_kg)
    return 1.0 - VISCOELASTIC_C1 * number + 0.6 * (VISCOELASTIC_C1 * number) ** 2


class GasDrag:
    """Force term (``Simulation.add_force_term``): drag and buoyancy of a uniform gas.

    The gas state is held as plain attributes (``pressure_Pa``, ``temperature_K``, ``gas``,
    ``velocity_mps``, ``buoyancy``) read at every evaluation, so a diagnosis may change them
    between steps.
    """

    def __init__(self, config: GasDragConfig):
        self.gas = config.gas
        self.pressure_Pa = config.pressure_Pa
        self.temperature_K = config.temperature_K
        self.velocity_mps = np.array(config.velocity_mps, dtype=np.float64)
        self.buoyancy = config.buoyancy
        self.gravity_mps2 = np.zeros(3)

    def bind(self, sim) -> None:
        """Take gravity (for the buoyancy) and the active-particle mask from the simulation."""
        self.gravity_mps2 = np.asarray(sim.config.gravity_mps2, dtype=np.float64)
        self._sim = sim

    def add_forces(self, state, force_N: np.ndarray, torque_Nm: np.ndarray) -> None:
        """Add drag (and buoyancy) to ``force_N``; the torque is untouched (no spin drag)."""
        density = gas_density_kgm3(self.pressure_Pa, self.temperature_K, self.gas)
        buoyancy = -density * self.gravity_mps2 if self.buoyancy else np.zeros(3)
        add_gas_drag(state.velocity_mps, state.radius_m, self.velocity_mps, density,
                     gas_viscosity_Pas(self.temperature_K, self.gas),
                     mean_free_path_m(self.pressure_Pa, self.temperature_K, self.gas),
                     buoyancy, self._sim.active, force_N)


class Cohesion:
    """Force term (``Simulation.add_force_term``): simplified-JKR adhesion between particles.

    ``work_of_adhesion_Jm2`` is a plain attribute read at every evaluation. Particle–wall
    adhesion is not modelled (the wall contacts live in the core's kernels).
    """

    def __init__(self, config: CohesionConfig):
        self.work_of_adhesion_Jm2 = config.work_of_adhesion_Jm2

    def bind(self, sim) -> None:
        """Use the simulation's neighbour list, pair table and active mask."""
        from dem.materials import PAIR_YOUNGS

        self._sim = sim
        self._e_eff = np.ascontiguousarray(sim.tables.pair_params[:, :, PAIR_YOUNGS])

    def add_forces(self, state, force_N: np.ndarray, torque_Nm: np.ndarray) -> None:
        """Add the adhesive pull of every particle–particle contact to ``force_N``."""
        nl = self._sim.neighbours
        add_cohesion(state.position_m, state.radius_m, state.material_id, self._sim.active,
                     nl.neighbours, nl.count, nl.reverse_start, nl.reverse_slot, self._e_eff,
                     self.work_of_adhesion_Jm2, force_N)


def attach(sim, config: EffectsConfig) -> list:
    """Add the enabled terms of `config` to `sim`; returns them (empty when all are off).

    ``velocity_dependent_restitution`` is no force term: it rewrites the normal damping of
    ``sim.tables`` (before the first force evaluation) and the compiled step path stays.
    """
    vdr = config.velocity_dependent_restitution
    if vdr.enabled:
        materials.use_viscoelastic_damping(sim.tables, vdr.dissipative_constant_s)
    terms = []
    if config.gas_drag.enabled:
        terms.append(GasDrag(config.gas_drag))
    if config.cohesion.enabled:
        terms.append(Cohesion(config.cohesion))
    for term in terms:
        sim.add_force_term(term)
    return terms
