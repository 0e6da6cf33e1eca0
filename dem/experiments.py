"""Virtual measurements of §4.3.1.5 on the core solver: inclined plane (eq. 4.28), drop test (4.30).

Both reproduce the dissertation's test beds with one 1 mm sphere on an Al 6061-T6 plate, so that
the DEM inputs can be checked against what a laboratory would measure with them (table 4.29:
μs = 0.154 and 0.2226, COR 0.6424 and 0.6137 for YSZ and alumina), and eq. 4.29 gives the number
of repetitions a real campaign needs.

* Drop test (eq. 4.30, ``e = v'/v``): the sphere starts 10 µm above the plate falling at the
  free-fall speed of the drop height, ``√(2 g h)`` (the same state as ``liggghts/drop.in``), and
  ``v`` and ``v'`` are the vertical speeds at the last sample before the contact and the first
  after it, the way the high-speed camera of figure 4.26 sees them.
* Inclined plane (eq. 4.28, ``μs = tan θ``): the particles of figure 4.18 are glued to the
  particle plate, so they slide without rolling: the sphere is given rolling friction μr = 1
  (EPSD2 holds it up to tan θ = μr ≫ μs). The plate angle is emulated by tilting gravity,
  ``g (sin θ, 0, -cos θ)`` (:class:`TiltedGravity`), ramped smoothly from a level plate on
  which the sphere has come to rest to the trial angle; after the ramp it either sticks or
  slides steadily, and it slides when it moves more than ``slide_threshold_m`` during the
  following ``hold_s``. The critical angle is
  bracketed by bisection between an angle that sticks and one that slides, so the returned μs
  is known to ``tan θ_hi - tan θ_lo`` (the resolution, returned with it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dem.errors import InputError

G = 9.81

DEM_MATERIALS = {
    # Tables 4.31 (particles as simulated: E 0.1 GPa, ν 0.35, ρ 3000 kg/m³) and 4.30 (tool).
    "ysz": {"youngs_modulus_Pa": 1.0e8, "poisson_ratio": 0.35, "density_kgm3": 3000.0},
    "alumina": {"youngs_modulus_Pa": 1.0e8, "poisson_ratio": 0.35, "density_kgm3": 3000.0},
    "al6061": {"youngs_modulus_Pa": 6.89e10, "poisson_ratio": 0.33, "density_kgm3": 2700.0},
}
"""Particle and tool materials of the DEM of §4.3.2 (tables 4.30–4.31)."""

TABLE_4_29 = {
    # material: (μs particle-tool, {drop height m: COR}, average COR); §4.3.1.5, table 4.29.
    "ysz": (0.154, {0.150: 0.6612, 0.300: 0.6284, 0.450: 0.6377}, 0.6424),
    "alumina": (0.2226, {0.150: 0.6248, 0.300: 0.6043, 0.450: 0.6120}, 0.6137),
}


def sample_size(sigma: float, margin_of_error: float, z: float = 1.96) -> int:
    """Minimum sample size of the confidence-interval method, eq. 4.29: ``ceil((Z σ / E_r)²)``.

    Args:
        sigma: estimated standard deviation of one measurement (from a pilot study).
        margin_of_error: E_r, in the unit of `sigma` (0.01 in §4.3.1.5).
        z: Z value of the confidence level (1.96 for 95 %).
    """
    if sigma < 0 or margin_of_error <= 0 or z <= 0:
        raise InputError("sample_size", "need sigma >= 0, margin_of_error > 0 and z > 0")
    return max(1, math.ceil((z * sigma / margin_of_error) ** 2 - 1e-9))


def hertz_contact_time_s(mass_kg: float, radius_m: float, e_eff_Pa: float, speed_mps: float):
    """Duration of an elastic Hertz sphere–plane impact, ``2.87 (m²/(R E*² v))^(1/5)``, s."""
    return 2.868 * (mass_kg**2 / (radius_m * e_eff_Pa**2 * speed_mps)) ** 0.2


def _pairs(particle: str, restitution: float, static_friction: float, rolling_friction: float,
           tool: str):
    """The particle–tool pair under test, and table 4.32's particle–particle pair (required by
    the core for any material that particles are made of, unused by a single sphere)."""
    return [{"materials": [particle, tool], "restitution": restitution,
             "static_friction": static_friction, "rolling_friction": rolling_friction},
            {"materials": [particle, particle], "restitution": 0.5, "static_friction": 0.5,
             "rolling_friction": 0.005}]


def _e_eff(materials: dict, a: str, b: str) -> float:
    compliance = sum((1 - materials[m]["poisson_ratio"] ** 2) / materials[m]["youngs_modulus_Pa"]
                     for m in (a, b))
    return 1.0 / compliance


@dataclass(frozen=True)
class DropResult:
    """Outcome of one virtual drop: eq. 4.30 and the sampled trajectory."""

    restitution: float
    speed_in_mps: float
    speed_out_mps: float
    t_s: np.ndarray
    z_m: np.ndarray
    vz_mps: np.ndarray


def rebound_restitution(z_m: np.ndarray, vz_mps: np.ndarray, radius_m: float,
                        plane_z_m: float = 0.0) -> tuple[float, float, float]:
    """Eq. 4.30 from a sampled vertical trajectory of a sphere bouncing on the plane z = plane_z.

    Returns:
        ``(e, v, v')``: ``v`` = |vz| at the last sample before the first contact, ``v'`` = vz at
        the first sample after it. Raises ValueError if the trajectory has no complete bounce.
    """
    touching = z_m - plane_z_m < radius_m
    if not touching.any():
        raise ValueError("the sphere never touched the plane")
    first = int(np.argmax(touching))
    after = np.flatnonzero(~touching[first:])
    if first == 0 or after.size == 0:
        raise ValueError("the trajectory does not hold a complete contact")
    v_in = -float(vz_mps[first - 1])
    v_out = float(vz_mps[first + after[0]])
    return v_out / v_in, v_in, v_out


def drop_test(
    restitution: float,
    drop_height_m: float = 0.150,
    particle: str = "ysz",
    static_friction: float = 0.154,
    rolling_friction: float = 0.005,
    restitution_mode: str = "exact",
    radius_m: float = 0.0005,
    dt_s: float | None = None,
    materials: dict | None = None,
    tool: str = "al6061",
) -> DropResult:
    """Virtual drop test (eq. 4.30) of one sphere on an Al 6061-T6 plate.

    Args:
        restitution: input particle–tool COR e.
        drop_height_m: drop height (150, 300, 450 mm in table 4.29); sets the impact speed.
        particle: particle material name in `materials`.
        static_friction, rolling_friction: particle–tool μs, μr (no effect on a normal impact).
        restitution_mode: ``exact`` or ``tsuji`` (the core's damping calibration).
        radius_m: sphere radius, m.
        dt_s: time step; None takes 1/100 of the Hertz contact time (well resolved).
        materials: material table (default :data:`DEM_MATERIALS`).
        tool: plate material name in `materials`.
    """
    from dem.simulation import Simulation

    materials = materials or DEM_MATERIALS
    speed = math.sqrt(2.0 * G * drop_height_m)
    if dt_s is None:
        mass = materials[particle]["density_kgm3"] * 4.0 / 3.0 * math.pi * radius_m**3
        dt_s = hertz_contact_time_s(mass, radius_m, _e_eff(materials, particle, tool),
                                    speed) / 100.0
    gap_m = 1e-5
    block = {
        "gravity_mps2": [0.0, 0.0, -G],
        "dt_s": dt_s,
        "restitution_mode": restitution_mode,
        "materials": {k: materials[k] for k in (particle, tool)},
        "pairs": _pairs(particle, restitution, static_friction, rolling_friction, tool),
        "particles": {"explicit": [{"material": particle, "radius_m": radius_m,
                                    "position_m": [0.0, 0.0, radius_m + gap_m],
                                    "velocity_mps": [0.0, 0.0, -speed]}]},
        "walls": [{"type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1],
                   "material": tool}],
    }
    sim = Simulation.from_dict(block)
    t, z, vz = [sim.time_s], [radius_m + gap_m], [-speed]
    max_steps = int(20 * gap_m / speed / sim.dt_s) + 100_000
    for _ in range(max_steps):
        sim.step(1)
        t.append(sim.time_s)
        z.append(float(sim.state.position_m[0, 2]))
        vz.append(float(sim.state.velocity_mps[0, 2]))
        if len(z) > 3 and z[-1] > radius_m and vz[-1] > 0.0 and min(z) < radius_m:
            break
    t_s, z_m, vz_mps = np.array(t), np.array(z), np.array(vz)
    e, v_in, v_out = rebound_restitution(z_m, vz_mps, radius_m)
    return DropResult(e, v_in, v_out, t_s, z_m, vz_mps)


@dataclass(frozen=True)
class InclineResult:
    """Outcome of the virtual inclined-plane test (eq. 4.28)."""

    static_friction: float
    resolution: float
    angle_lo_deg: float
    angle_hi_deg: float
    trials: int


class TiltedGravity:
    """Force term: the weight of a particle on a plate tilted by θ(t) about the y axis.

    ``m g (sin θ, 0, -cos θ)`` with θ = 0 until ``start_s`` and then a cosine ramp to
    ``angle_deg`` over ``ramp_s`` (smooth, so the tangential spring of the contact loads
    quasi-statically, as the linear actuator of figure 4.18 tilts the plate). The simulation's own
    gravity must be zero.
    """

    def __init__(self, angle_deg: float, start_s: float, ramp_s: float):
        self.angle_rad = math.radians(angle_deg)
        self.start_s = start_s
        self.ramp_s = ramp_s

    def bind(self, sim) -> None:
        """Read the clock of `sim`."""
        self._sim = sim

    def angle_at(self, t_s: float) -> float:
        """Plate angle at time `t_s`, rad."""
        phase = min(max((t_s - self.start_s) / self.ramp_s, 0.0), 1.0)
        return self.angle_rad * 0.5 * (1.0 - math.cos(math.pi * phase))

    def add_forces(self, state, force_N: np.ndarray, torque_Nm: np.ndarray) -> None:
        """Add the tilted weight to ``force_N``."""
        theta = self.angle_at(self._sim.time_s + self._sim.dt_s)
        force_N[:, 0] += state.mass_kg * G * math.sin(theta)
        force_N[:, 2] -= state.mass_kg * G * math.cos(theta)


def slides(angle_deg: float, static_friction: float, particle: str = "ysz",
           radius_m: float = 0.0005, settle_s: float = 0.003, ramp_s: float = 0.005,
           hold_s: float = 0.02, slide_threshold_m: float = 1e-8,
           materials: dict | None = None, restitution: float = 0.6424,
           tool: str = "al6061") -> bool:
    """Whether the glued sphere slides down a plate tilted to `angle_deg` (see module docs).

    The sphere rests on the level plate for `settle_s`, the plate tilts over `ramp_s`, waits
    `settle_s` more and the sphere slides if it then moves more than `slide_threshold_m` (m)
    down the slope within `hold_s` (the elastic deflection of the stuck contact is ~4e-9 m).
    `tool` names the plate material in `materials` (default Al 6061-T6).
    """
    from dem.simulation import Simulation

    materials = materials or DEM_MATERIALS
    block = {
        "gravity_mps2": [0.0, 0.0, 0.0],
        "dt_s": "auto",
        "materials": {k: materials[k] for k in (particle, tool)},
        "pairs": _pairs(particle, restitution, static_friction, 1.0, tool),
        "particles": {"explicit": [{"material": particle, "radius_m": radius_m,
                                    "position_m": [0.0, 0.0, radius_m]}]},
        "walls": [{"type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1],
                   "material": tool}],
    }
    sim = Simulation.from_dict(block)
    sim.add_force_term(TiltedGravity(angle_deg, settle_s, ramp_s))
    sim.step(max(1, round((2 * settle_s + ramp_s) / sim.dt_s)))
    x0 = float(sim.state.position_m[0, 0])
    sim.step(max(1, round(hold_s / sim.dt_s)))
    return float(sim.state.position_m[0, 0]) - x0 > slide_threshold_m


def inclined_plane_test(static_friction: float, particle: str = "ysz",
                        max_angle_deg: float = 45.0, tolerance_deg: float = 0.02,
                        **kwargs) -> InclineResult:
    """Virtual inclined-plane test (eq. 4.28): μs = tan θ at incipient sliding.

    Bisection on θ in [0, max_angle_deg] until the bracket is narrower than `tolerance_deg`;
    `kwargs` go to :func:`slides`.

    Returns:
        μs = tan of the bracket's midpoint, with resolution ``tan θ_hi - tan θ_lo``.
    """
    lo, hi = 0.0, max_angle_deg
    trials = 0
    if not slides(hi, static_friction, particle, **kwargs):
        raise ValueError(f"the sphere does not slide even at {hi} degrees")
    trials += 1
    while hi - lo > tolerance_deg:
        mid = 0.5 * (lo + hi)
        trials += 1
        if slides(mid, static_friction, particle, **kwargs):
            hi = mid
        else:
            lo = mid
    mu = math.tan(math.radians(0.5 * (lo + hi)))
    resolution = math.tan(math.radians(hi)) - math.tan(math.radians(lo))
    return InclineResult(mu, resolution, lo, hi, trials)
