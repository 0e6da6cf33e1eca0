"""Contact tables per material and material pair (table 4.2) and the critical step (eq. 4.21).

Kernels take one packed array ``pair_params[M, M, N_PAIR_PARAMS]`` (symmetric in the two material
indices) whose last axis is addressed with the ``PAIR_*`` column constants below:

* ``PAIR_YOUNGS``: equivalent Young's modulus E* = ((1-ν_i²)/E_i + (1-ν_j²)/E_j)^-1 in Pa (eq. 4.6).
* ``PAIR_SHEAR``: equivalent shear modulus G* = (2(2-ν_i)(1+ν_i)/E_i + 2(2-ν_j)(1+ν_j)/E_j)^-1 in Pa
  (eq. 4.12).
* ``PAIR_BETA``: the damping ratio β ≥ 0 of eq. 4.7 and 4.13, ``γ = 2 √(5/6) β √(S m*)``, resolved
  from the restitution e by the restitution mode (sign flipped with respect to eq. 4.9 so that it
  is never negative):

  - ``tsuji``: β = -ln e / √(ln² e + π²) (eq. 4.9), exactly as LIGGGHTS ``hertz``/``mindlin``.
    For the nonlinear Hertz spring this formula (derived for a linear spring) makes the realised
    restitution drift from the input e, increasingly so at low e.
  - ``exact`` (default): β is calibrated so that an isolated damped-Hertz impact with the eq. 4.7
    damping form (normal force clamped at zero) rebounds with exactly the input e.  In that model
    the realised e depends on β alone: scaling the overlap by δ₀ = (15 m* v²/(16 E* √R*))^(2/5)
    and time by δ₀/v turns ``m δ'' = -K δ^(3/2) - √5 β √(K m) δ^(1/4) δ'`` (K = 4/3 E* √R*) into
    ``x'' = -x^(3/2) - √5 β x^(1/4) x'`` with no other parameter.  That ODE is integrated once
    on a grid of β (``solve_ivp``, rtol 1e-10) and e(β) is inverted by monotone interpolation.

    That makes the *continuous* impact exact; velocity Verlet at 20–40 steps per contact then
    realised 1.6 % (wall) and 2.5 % (sphere pair) less at e = 0.1, with an error of first order
    in dt/t_c from two sources that ``dem.contact`` removes in this mode (its
    ``_exact_normal_force``), rather than recalibrating β per time step (the error depends on
    the impact speed through t_c, and on where the first step lands in the contact):

    1. *Onset*: the damping ∝ δ^(1/4) δ' rises steeply from first touch, so sampling it at the
       step points misses or doubles a part of the onset impulse that depends on where the
       first step lands (±4 % at 40 steps, e = 0.1).  The damping force is the time derivative
       of ``4/5 γ_n δ^(5/4)/δ^(1/4)``, so the force applied over a step window is its exact
       average over that window, the first window starting at first touch.
    2. *Lag*: velocity Verlet evaluates the damping at the half-step velocity, dt/2 late; to
       first order the contact then behaves as if its inertia were m* (1 - ε), ε = γ_n dt/(2
       m*), i.e. with a damping ratio larger by 1/√(1 - ε) ≈ 1 + ε/2 (-5 % in e at 40 steps,
       e = 0.1).  γ_n is divided by ``1 + γ_n dt/(4 m*)``.  A contact at rest (v_n = 0) feels
       the plain Hertz force (the JKR equilibrium of tests/test_dem_effects.py is unchanged).

    Measured (tests/test_dem_contact.py): within 0.45 % of e for e in [0.1, 0.95], sphere–wall
    and sphere–sphere, at 13–70 steps per contact (the auto 0.2 and 0.4 x Rayleigh steps of the
    150 mm drop), and from 0.1 to 10 m/s.  The remaining error is of second order but depends on
    the onset phase: a prototype of the scheme over all phases gives, at e = 0.1, -0.8..+1.4 %
    at 20 steps per contact, -2.7..+8 % at 10; at e >= 0.5 within 0.5 % from 14 steps on.  Keep
    at least 20 steps per contact where single low-e impacts matter (the LIGGGHTS drop at
    dt = 5e-6 s has 7: e = 0.6424 is realised +0.5 %, e = 0.1 +10 %).  The phase average (what a
    granular flow samples) is within 0.2 % from 20 steps on.
* ``PAIR_MU_S``: static (Coulomb) friction μs (eq. 4.11).
* ``PAIR_MU_R``: rolling friction μr (eq. 4.16).
* ``PAIR_GAMMA_N``, ``PAIR_GAMMA_T``: ``2 √(5/6) β √(2 E*)`` and ``2 √(5/6) β √(8 G*)``, so that
  ``γ_n = PAIR_GAMMA_N √(√(R* δ) m*)`` (eq. 4.7, 4.8) and ``γ_t = PAIR_GAMMA_T √(√(R* δ) m*)``
  (eq. 4.13 with S_t = 8 G* √(R* δ_n), the overlap of LIGGGHTS; eq. 4.14's δ_t is a misprint).
* ``PAIR_VISCO_N``: ``2 E* A`` of the viscoelastic damping of ``dem.effects``'s
  ``velocity_dependent_restitution`` (A: dissipative constant, s), ``γ = PAIR_VISCO_N √(R* δ)``;
  0 unless that effect is on (:func:`use_viscoelastic_damping`).
* ``PAIR_CLAMP``: 1.0 in ``exact`` mode: the total normal force is clamped at zero (no tensile
  force) and its damping is discretised as above; 0.0 in ``tsuji`` mode: the damping may pull
  and is sampled at the step (as LIGGGHTS with its default ``limitForce off``).  Without the
  clamp the eq. 4.9 β is in fact the exact continuous-time solution of the damped-Hertz impact
  (checked numerically: e realised to 1e-9); LIGGGHTS's drift (0.634 for 0.6424 at dt = 5e-6 s)
  is time discretisation.  With the physically required clamp eq. 4.9 over-predicts e (0.668
  for 0.6424), which the ``exact`` calibration removes.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import PchipInterpolator

from dem.errors import InputError

PAIR_YOUNGS = 0
PAIR_SHEAR = 1
PAIR_BETA = 2
PAIR_MU_S = 3
PAIR_MU_R = 4
PAIR_CLAMP = 5
PAIR_GAMMA_N = 6
PAIR_GAMMA_T = 7
PAIR_VISCO_N = 8
N_PAIR_PARAMS = 9

RESTITUTION_MODES = ("exact", "tsuji")


@dataclass(frozen=True)
class ContactTables:
    """Material and pair parameters as plain numpy arrays, indexed by material id.

    Attributes:
        names: material names, index = material id.
        youngs_modulus_Pa: E per material, shape [M], Pa.
        poisson_ratio: ν per material, shape [M].
        density_kgm3: ρ per material, shape [M], kg/m³.
        restitution: input coefficient of restitution e per pair, shape [M, M] (NaN: not given).
        static_friction: μs per pair, shape [M, M].
        rolling_friction: μr per pair, shape [M, M].
        restitution_mode: ``"exact"`` or ``"tsuji"`` (how ``PAIR_BETA`` was resolved from e).
        pair_params: packed kernel table, shape [M, M, N_PAIR_PARAMS] (``PAIR_*`` columns).
    """

    names: tuple[str, ...]
    youngs_modulus_Pa: np.ndarray
    poisson_ratio: np.ndarray
    density_kgm3: np.ndarray
    restitution: np.ndarray
    static_friction: np.ndarray
    rolling_friction: np.ndarray
    restitution_mode: str
    pair_params: np.ndarray

    def index(self, name: str, path: str = "material") -> int:
        """Material id of `name`; InputError at `path` listing the known names if unknown."""
        if name not in self.names:
            raise InputError(path, f"unknown material {name!r}; defined: {', '.join(self.names)}")
        return self.names.index(name)

    def require_pairs(self, pairs: Iterable[tuple[int, int]], path: str = "dem.pairs") -> None:
        """Raise InputError naming the first pair of material ids in `pairs` that has no entry."""
        for i, j in pairs:
            if math.isnan(self.restitution[i, j]):
                a, b = self.names[i], self.names[j]
                raise InputError(
                    path,
                    f"no entry for the material pair [{a}, {b}], which can come into contact; "
                    f"add {{materials: [{a}, {b}], restitution: ..., static_friction: ..., "
                    f"rolling_friction: ...}}",
                )


def build_tables(
    materials: Mapping[str, tuple[float, float, float]],
    pairs: Iterable[tuple[str, str, float, float, float]],
    restitution_mode: str = "exact",
    path: str = "dem",
) -> ContactTables:
    """Assemble the tables.

    Args:
        materials: name -> (youngs_modulus_Pa, poisson_ratio, density_kgm3).
        pairs: (name_a, name_b, restitution, static_friction, rolling_friction); symmetric, each
            unordered pair at most once.
        restitution_mode: ``"exact"`` or ``"tsuji"`` (see the module docstring).
        path: key path of the ``dem`` block, used in error messages.

    Returns:
        The tables. Pairs not given hold NaN; check the ones that matter with ``require_pairs``.
    """
    if restitution_mode not in RESTITUTION_MODES:
        raise InputError(f"{path}.restitution_mode", f"{restitution_mode!r} is not allowed; "
                         f"allowed: {', '.join(RESTITUTION_MODES)}")
    names = tuple(materials)
    m = len(names)
    youngs = np.array([materials[n][0] for n in names], dtype=np.float64)
    poisson = np.array([materials[n][1] for n in names], dtype=np.float64)
    density = np.array([materials[n][2] for n in names], dtype=np.float64)
    restitution = np.full((m, m), np.nan)
    mu_s = np.full((m, m), np.nan)
    mu_r = np.full((m, m), np.nan)
    for k, (a, b, e, fs, fr) in enumerate(pairs):
        here = f"{path}.pairs.{k}"
        ia = _material_index(names, a, f"{here}.materials.0")
        ib = _material_index(names, b, f"{here}.materials.1")
        if not math.isnan(restitution[ia, ib]):
            raise InputError(f"{here}.materials", f"pair [{a}, {b}] is given twice")
        if not 0.0 < e <= 1.0:
            raise InputError(f"{here}.restitution", f"{e!r} is out of range; allowed: 0 < e <= 1")
        for i, j in ((ia, ib), (ib, ia)):
            restitution[i, j], mu_s[i, j], mu_r[i, j] = e, fs, fr
    params = np.full((m, m, N_PAIR_PARAMS), np.nan)
    compliance = (1.0 - poisson**2) / youngs
    shear_compliance = 2.0 * (2.0 - poisson) * (1.0 + poisson) / youngs
    params[:, :, PAIR_YOUNGS] = 1.0 / (compliance[:, None] + compliance[None, :])
    params[:, :, PAIR_SHEAR] = 1.0 / (shear_compliance[:, None] + shear_compliance[None, :])
    given = ~np.isnan(restitution)
    beta = np.full((m, m), np.nan)
    beta[given] = damping_beta(restitution[given], restitution_mode)
    params[:, :, PAIR_BETA] = beta
    params[:, :, PAIR_MU_S] = mu_s
    params[:, :, PAIR_MU_R] = mu_r
    params[:, :, PAIR_CLAMP] = 1.0 if restitution_mode == "exact" else 0.0
    damping = 2.0 * math.sqrt(5.0 / 6.0) * beta
    params[:, :, PAIR_GAMMA_N] = damping * np.sqrt(2.0 * params[:, :, PAIR_YOUNGS])
    params[:, :, PAIR_GAMMA_T] = damping * np.sqrt(8.0 * params[:, :, PAIR_SHEAR])
    params[:, :, PAIR_VISCO_N] = 0.0
    return ContactTables(names, youngs, poisson, density, restitution, mu_s, mu_r,
                         restitution_mode, params)


def _material_index(names: tuple[str, ...], name: str, path: str) -> int:
    if name not in names:
        raise InputError(path, f"unknown material {name!r}; defined: {', '.join(names)}")
    return names.index(name)


def damping_beta(restitution: np.ndarray | float, mode: str = "exact") -> np.ndarray:
    """Damping ratio β ≥ 0 of eq. 4.7 for restitution e in (0, 1] (see the module docstring)."""
    e = np.asarray(restitution, dtype=np.float64)
    if mode == "tsuji":
        log_e = np.log(e)
        return -log_e / np.sqrt(log_e**2 + math.pi**2)
    if mode == "exact":
        log_e_grid, beta_grid = _exact_calibration()
        if np.any(np.log(e) < log_e_grid[0]):
            raise InputError("restitution", f"exact mode covers e >= {math.exp(log_e_grid[0]):.3g}")
        return np.maximum(PchipInterpolator(log_e_grid, beta_grid)(np.log(e)), 0.0)
    raise InputError("restitution_mode", f"{mode!r} is not allowed; allowed: exact, tsuji")


def hertz_restitution(beta: float) -> float:
    """Realised restitution of the non-dimensional damped-Hertz impact with damping ratio `beta`
    (eq. 4.7 form: ``damped_hertz_restitution(√5 β, 1/4)``)."""
    return damped_hertz_restitution(math.sqrt(5.0) * beta, 0.25)


def damped_hertz_restitution(damping: float, exponent: float) -> float:
    """Realised restitution of ``x'' = -max(0, x^(3/2) + damping x^exponent x')``.

    Integrates from x = 0, x' = 1 until the particle leaves (x = 0) or the clamped force
    vanishes (after which x' is constant); returns -x'.  Length and time are scaled by
    ``L = (m* v²/K)^(2/5)`` and ``L/v`` (K = 4/3 E* √R*), so the eq. 4.7 damping has
    ``damping = √5 β``, exponent 1/4, and the viscoelastic one of ``dem.effects``
    ``damping = 3/2 A (K/m*)^(2/5) v^(1/5)``, exponent 1/2.
    """

    def rhs(_t, y):
        x = max(y[0], 0.0)
        force = x**1.5 + damping * x**exponent * y[1]
        return (y[1], -max(force, 0.0))

    def separated(_t, y):
        return y[0]

    def unloaded(_t, y):  # the force over x^exponent, which crosses zero where the force does
        return 1.0 if y[1] > 0.0 else max(y[0], 0.0) ** (1.5 - exponent) + damping * y[1]

    separated.terminal = unloaded.terminal = True
    separated.direction = unloaded.direction = -1
    sol = solve_ivp(rhs, (0.0, 50.0), (0.0, 1.0), method="DOP853", rtol=1e-10, atol=1e-13,
                    events=(separated, unloaded))
    return -float(sol.y[1, -1])


def use_viscoelastic_damping(tables: ContactTables, dissipative_constant_s: float) -> None:
    """Replace the normal damping of every pair by the viscoelastic one (in place).

    ``F_n = K (δ^(3/2) + 3/2 A √δ δ')`` (Brilliantov et al. 1996), K = 4/3 E* √R*, clamped at
    zero and discretised as the exact mode (module docstring); the tangential damping keeps the
    β of the pair's restitution (eq. 4.13).
    """
    params = tables.pair_params
    params[:, :, PAIR_GAMMA_N] = np.where(np.isnan(params[:, :, PAIR_GAMMA_N]), np.nan, 0.0)
    params[:, :, PAIR_VISCO_N] = 2.0 * params[:, :, PAIR_YOUNGS] * dissipative_constant_s
    params[:, :, PAIR_CLAMP] = 1.0


@functools.lru_cache(maxsize=1)
def _exact_calibration() -> tuple[np.ndarray, np.ndarray]:
    """Grid (ln e, β), increasing in ln e, from ``hertz_restitution`` over β in [0, 3]."""
    beta = np.concatenate([np.linspace(0.0, 0.5, 26)[1:], np.geomspace(0.52, 3.0, 24)])
    log_e = np.log([hertz_restitution(b) for b in beta])
    order = np.argsort(log_e)
    log_e, beta = np.append(log_e[order], 0.0), np.append(beta[order], 0.0)
    if np.any(np.diff(log_e) <= 0):
        raise RuntimeError("damped-Hertz restitution is not monotone in beta on the grid")
    return log_e, beta


def rayleigh_time_step(radius_m: float, density_kgm3: float, youngs_modulus_Pa: float,
                       poisson_ratio: float) -> float:
    """Rayleigh critical step T_cR = π R √(ρ/G) / (0.1631 ν + 0.8766), G = E/(2(1+ν)) (eq. 4.21)."""
    shear_modulus = youngs_modulus_Pa / (2.0 * (1.0 + poisson_ratio))
    return (math.pi * radius_m * math.sqrt(density_kgm3 / shear_modulus)
            / (0.1631 * poisson_ratio + 0.8766))


def critical_time_step(tables: ContactTables, radius_m: np.ndarray,
                       material_id: np.ndarray) -> float:
    """Smallest eq. 4.21 step over the particle materials in use, each at its smallest radius."""
    step = math.inf
    for mat in np.unique(material_id):
        r_min = float(np.min(radius_m[material_id == mat]))
        step = min(step, rayleigh_time_step(r_min, tables.density_kgm3[mat],
                                            tables.youngs_modulus_Pa[mat],
                                            tables.poisson_ratio[mat]))
    return step
