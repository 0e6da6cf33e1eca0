"""Twin probes: cheap twin runs that predict what a record measured (seconds each).

Each probe takes a raw scenario mapping (the record's scenario with its conditions and any
candidate effect applied as dotted overrides) and runs the part of the twin the measurement
exercises:

* ``drop_restitution`` (eq. 4.30, §4.3.1.5): one sphere of the scenario's first particle
  material dropped on a plane of its first wall material from ``drop_height_m``; the sphere
  starts 10 µm above the plate with ``√(2 g h)`` as in ``dem.experiments.drop_test``, with a
  time step of 1/50 of the Hertz contact time (:data:`RESOLUTION`).
* ``pair_restitution``: two such spheres meeting head on at relative speed ``speed_mps`` in
  zero gravity (the particle–particle impact, where cohesion acts: it is particle–particle only).
* ``rolling_distance``: a sphere rolling without slip at ``speed_mps`` on the plane; distance
  along x after ``duration_s``. The EPSD2 torque cap ``μr R F_n`` (eq. 4.16) sets the
  deceleration, not the stiffness, so the probe lowers the particle's Young's modulus to
  1 MPa (static overlap about 1e-3 R) to take a 10x longer step.
* tracks (figure 4.60): every track is replayed from its first observed state (a cubic fit per
  axis) in free flight (no walls), all tracks in one DEM run, track k shifted by k (0.1 m + 4 R)
  along y (free flight in a uniform gas and gravity is translation invariant, and the shift
  keeps the replays out of contact). Without contacts the stiffness plays no role, so the particle's
  Young's modulus is lowered until the Rayleigh step allows dt = 1e-4 s.
* signals: the tool-site acceleration of the twin's arm-disturbance model (eq. 4.31, §4.4.1) on
  the record's phase windows; zero when ``twin.effects.disturbances`` is off (a rigid arm). The
  prescribed base motion (constant-rate joint arcs, ~1e-4 m/s²) is left out.
* ``collection_ratio``: see :mod:`twin.gap.collection`.

All probes but the collection probe hold one or two particles with a given state: they do not
depend on the seed (the diagnosis checks this and uses the numerical floor of
:data:`TWIN_FLOOR` instead of a seed-to-seed scatter).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import json
import math

import numpy as np

from dem.errors import InputError
from dem.experiments import hertz_contact_time_s, rebound_restitution

TWIN_FLOOR = {
    # COR: the exact mode realises the input within ~0.3 % of 0.6 (halving the step: 1e-4)
    "drop_restitution": 0.002,
    "pair_restitution": 0.002,
    "rolling_distance": 3e-6,    # m: halving the step moves a 0.1 m/s, 50 ms roll by 3e-6 m
    "collection_ratio": 0.0,  # seeded: the seed-to-seed scatter is measured
}
"""One-sigma numerical floor of each deterministic probe (same unit as the observable)."""

RESOLUTION = {"steps_per_contact": 50.0, "track_dt_s": 1e-4, "rolling_dt_factor": 0.4}
"""Time resolution of the probes: steps per Hertz contact time (impacts), the free-flight step
(s), and the rolling probe's fraction of the Rayleigh step."""
TRACK_DT_S = RESOLUTION["track_dt_s"]
_CACHE: dict[str, object] = {}
_CACHE_LIMIT = 20000


@contextlib.contextmanager
def refined(factor: float):
    """Run the probes `factor` times finer in time inside the block (the selftest writes its
    synthetic truth so, rather than with the very discretisation it then fits)."""
    saved = dict(RESOLUTION)
    RESOLUTION.update(steps_per_contact=saved["steps_per_contact"] * factor,
                      track_dt_s=saved["track_dt_s"] / factor,
                      rolling_dt_factor=max(saved["rolling_dt_factor"] / factor, 0.2))
    try:
        yield
    finally:
        RESOLUTION.update(saved)


def dem_block(raw: dict) -> dict:
    """The scenario's ``dem:`` block (kind dem or twin), or an InputError."""
    block = raw.get("dem")
    if not isinstance(block, dict):
        raise InputError("dem", "the record's scenario has no dem: block; DEM probes need one")
    return block


def _materials(block: dict) -> tuple[str, str]:
    """(particle material, wall material) of a probe: the first explicit particle and the first
    plane wall of the scenario."""
    try:
        particle = block["particles"]["explicit"][0]["material"]
        wall = next(w["material"] for w in block.get("walls", []) if w.get("type") == "plane")
    except (KeyError, IndexError, TypeError, StopIteration):
        raise InputError("dem.particles", "probes take the particle material from the first "
                                          "explicit particle and the plate from the first plane "
                                          "wall; this scenario has no such entries") from None
    return particle, wall


def _radius(block: dict) -> float:
    return float(block["particles"]["explicit"][0]["radius_m"])


def _gravity(block: dict) -> float:
    return float(np.linalg.norm(block.get("gravity_mps2", (0.0, 0.0, -9.81))))


def _probe_block(block: dict, particles: list, walls: list, gravity, dt_s) -> dict:
    out = copy.deepcopy(block)
    out.update(particles={"explicit": particles}, walls=walls, gravity_mps2=list(gravity),
               dt_s=dt_s)
    for key in ("domain", "regions", "duration_s"):
        out.pop(key, None)
    return out


def _memo(kind: str, block: dict, extra, run):
    """Memoise a deterministic probe on its exact inputs (the selftest repeats many)."""
    key = kind + json.dumps([block, extra], sort_keys=True, default=str)
    if key not in _CACHE:
        if len(_CACHE) > _CACHE_LIMIT:
            _CACHE.clear()
        _CACHE[key] = run()
    return _CACHE[key]


def _e_eff(block: dict, a: str, b: str) -> float:
    mats = block["materials"]
    return 1.0 / sum((1 - float(mats[m]["poisson_ratio"]) ** 2) /
                     float(mats[m]["youngs_modulus_Pa"]) for m in (a, b))


def _mass(block: dict, material: str, radius: float) -> float:
    return float(block["materials"][material]["density_kgm3"]) * 4.0 / 3.0 * math.pi * radius**3


def drop_restitution(raw: dict, drop_height_m: float) -> float:
    """Realised COR of a drop on the plate (eq. 4.30)."""
    block = dem_block(raw)
    particle, wall = _materials(block)
    radius = _radius(block)
    g = _gravity(block)
    speed = math.sqrt(2.0 * g * drop_height_m)
    contact_s = hertz_contact_time_s(_mass(block, particle, radius), radius,
                                     _e_eff(block, particle, wall), speed)
    dt = contact_s / RESOLUTION["steps_per_contact"]
    gap = 1e-5
    probe = _probe_block(
        block, [{"material": particle, "radius_m": radius, "position_m": [0, 0, radius + gap],
                 "velocity_mps": [0, 0, -speed]}],
        [{"type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1], "material": wall}],
        (0.0, 0.0, -g), dt)

    def run():
        from dem.simulation import Simulation

        sim = Simulation.from_dict(probe)
        z, vz = [radius + gap], [-speed]
        limit = int(4 * gap / speed / dt + 40 * RESOLUTION["steps_per_contact"])
        for _ in range(limit):
            sim.step(1)
            z.append(float(sim.state.position_m[0, 2]))
            vz.append(float(sim.state.velocity_mps[0, 2]))
            if z[-1] > radius and vz[-1] > 0.0 and min(z) < radius:
                break
        try:
            return rebound_restitution(np.array(z), np.array(vz), radius)[0]
        except ValueError:
            return 0.0  # stuck to the plate
    return _memo("drop", probe, drop_height_m, run)


def pair_restitution(raw: dict, speed_mps: float) -> float:
    """Realised COR of a head-on impact of two particles at relative speed `speed_mps`."""
    block = dem_block(raw)
    particle, _ = _materials(block)
    radius = _radius(block)
    m_eff = 0.5 * _mass(block, particle, radius)
    contact_s = hertz_contact_time_s(m_eff, 0.5 * radius, _e_eff(block, particle, particle),
                                     speed_mps)
    dt = contact_s / RESOLUTION["steps_per_contact"]
    gap = 1e-5
    half = 0.5 * speed_mps
    probe = _probe_block(
        block, [{"material": particle, "radius_m": radius, "position_m": [-radius - gap / 2, 0, 0],
                 "velocity_mps": [half, 0, 0]},
                {"material": particle, "radius_m": radius, "position_m": [radius + gap / 2, 0, 0],
                 "velocity_mps": [-half, 0, 0]}], [], (0.0, 0.0, 0.0), dt)

    def run():
        from dem.simulation import Simulation

        sim = Simulation.from_dict(probe)
        limit = int(2 * gap / speed_mps / dt + 40 * RESOLUTION["steps_per_contact"])
        for _ in range(limit):
            sim.step(1)
            x = sim.state.position_m[:, 0]
            if x[1] - x[0] > 2 * radius and sim.step_count > gap / speed_mps / dt + 10:
                break
        v = sim.state.velocity_mps[:, 0]
        return float(max(v[1] - v[0], 0.0) / speed_mps)
    return _memo("pair", probe, speed_mps, run)


ROLLING_YOUNGS_PA = 1.0e6


def rolling_distance(raw: dict, speed_mps: float, duration_s: float) -> float:
    """Distance (m) rolled along x in `duration_s` by a sphere launched rolling at `speed_mps`."""
    block = copy.deepcopy(dem_block(raw))
    particle, wall = _materials(block)
    block["materials"][particle]["youngs_modulus_Pa"] = ROLLING_YOUNGS_PA
    radius = _radius(block)
    g = _gravity(block)
    mass = _mass(block, particle, radius)
    e_eff = _e_eff(block, particle, wall)
    rest = (3.0 * mass * g / (4.0 * e_eff * math.sqrt(radius))) ** (2.0 / 3.0)
    probe = _probe_block(
        block, [{"material": particle, "radius_m": radius,
                 "position_m": [0, 0, radius - rest], "velocity_mps": [speed_mps, 0, 0],
                 "angular_velocity_radps": [0, speed_mps / radius, 0]}],
        [{"type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1], "material": wall}],
        raw_gravity(block), "auto")
    probe["dt_factor"] = RESOLUTION["rolling_dt_factor"]

    def run():
        from dem.simulation import Simulation

        sim = Simulation.from_dict(probe)
        sim.step(max(1, round(duration_s / sim.dt_s)))
        return float(sim.state.position_m[0, 0])
    return _memo("roll", probe, (speed_mps, duration_s), run)


def raw_gravity(block: dict) -> list:
    """The scenario's gravity vector (m/s²) as a list."""
    return [float(v) for v in block.get("gravity_mps2", (0.0, 0.0, -9.81))]


def track_start(t_s: np.ndarray, position_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity at the first sample from a cubic least-squares fit per axis."""
    tau = t_s - t_s[0]
    coef = np.polynomial.polynomial.polyfit(tau, position_m, 3)  # [4, 3]
    return coef[0], coef[1]


def replay_tracks(raw: dict, tracks) -> list[np.ndarray]:
    """Twin positions at the record's sample times for every track, each replayed from its
    first observed state (see module docstring).

    Args:
        raw: scenario mapping with conditions and effects applied.
        tracks: ``twin.gap.records.Tracks``.

    Returns:
        per track, float64[n_k, 3] positions (m) in the record's frame.
    """
    starts = [track_start(t, p) for t, p in zip(tracks.t_s, tracks.position_m)]
    return fly(raw, [s[0] for s in starts], [s[1] for s in starts],
               [t - t[0] for t in tracks.t_s], tracks.diameter_m)


def fly(raw: dict, position_m, velocity_mps, times_s, diameter_m) -> list[np.ndarray]:
    """Free flight of particles from given states: positions at `times_s` (from 0) per particle.

    Args:
        raw: scenario mapping (its dem block gives the material, gravity and effects).
        position_m, velocity_mps: per particle float64[3] initial state.
        times_s: per particle float64[n_k] sample times, s, multiples of the flight step.
        diameter_m: per particle diameter, m (NaN: the scenario's particle size).
    """
    block = copy.deepcopy(dem_block(raw))
    particle, _ = _materials(block)
    mat = block["materials"][particle]
    default_radius = _radius(block)
    radii = [float(d) / 2 if math.isfinite(d) else default_radius for d in diameter_m]
    # Rayleigh step ∝ R √(ρ/G): lower E until the flight step is 0.4 of it (no contacts here).
    dt = RESOLUTION["track_dt_s"]
    density = float(mat["density_kgm3"])
    nu = float(mat["poisson_ratio"])
    factor = 0.1631 * nu + 0.8766
    shear = density * (math.pi * min(radii) / (factor * dt / 0.4)) ** 2
    mat["youngs_modulus_Pa"] = min(float(mat["youngs_modulus_Pa"]), 0.5 * shear * 2 * (1 + nu))
    spacing = 0.1 + 4 * max(radii)
    particles = [{"material": particle, "radius_m": radii[k],
                  "position_m": [float(x[0]), float(x[1]) + spacing * k, float(x[2])],
                  "velocity_mps": [float(c) for c in v]}
                 for k, (x, v) in enumerate(zip(position_m, velocity_mps))]
    probe = _probe_block(block, particles, [], raw_gravity(block), dt)
    samples = [np.rint(np.asarray(t) / dt).astype(int) for t in times_s]

    def run():
        from dem.simulation import Simulation

        sim = Simulation.from_dict(probe)
        last = max(int(s[-1]) for s in samples)
        out = [np.empty((len(s), 3)) for s in samples]
        index = [0] * len(samples)
        for step in range(last + 1):
            if step:
                sim.step(1)
            for k, s in enumerate(samples):
                while index[k] < len(s) and s[index[k]] == step:
                    out[k][index[k]] = sim.state.position_m[k] - (0.0, spacing * k, 0.0)
                    index[k] += 1
        return out
    return _memo("fly", probe, [s.tolist() for s in samples], run)


def arm_signals(raw: dict, phases: dict, t_s: np.ndarray, channels) -> dict[str, np.ndarray]:
    """Tool-site acceleration (m/s²) per channel from the arm disturbance model (eq. 4.31)."""
    from dem.schema import load
    from twin.disturbances import DisturbanceConfig, DisturbanceModel
    from twin.motions import PhaseWindow

    twin = raw.get("twin") or {}
    cfg = load(DisturbanceConfig, (twin.get("effects") or {}).get("disturbances") or {},
               "twin.effects.disturbances")
    out = {c: np.zeros_like(t_s) for c in channels}
    if not cfg.enabled:
        return out
    gravity = twin.get("gravity_mps2") or (raw.get("dem") or {}).get("gravity_mps2") or (
        0, 0, -9.81)
    table = {k: v for k, v in cfg.phase_table().items() if k in phases}
    if not table:
        return out
    cfg = dataclasses.replace(cfg, phases=table)
    windows = [PhaseWindow(name, start, end) for name, (start, end) in phases.items()]
    model = DisturbanceModel(cfg, windows, float(np.linalg.norm(gravity)))
    _, _, acc = model.evaluate(t_s)
    for c in channels:
        out[c] = acc[:, "xyz".index(c.split("_")[2])]
    return out
