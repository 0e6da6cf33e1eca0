"""Collection and loss studies of the dissertation (§4.4, §4.3.2): scenarios per size, figures.

A *study* is a ``kind: twin`` scenario at one of three sizes plus the figures read from its run:

* ``ci``: minutes on 2 cores (coarse grained, soft particles, narrow bed), guarded by
  ``twin regress``;
* ``study``: finer grains and stiffer particles (under an hour on 2 cores);
* ``full``: the dissertation's grain (1 mm, 0.1 GPa, table 4.39) and time step (table 4.37).

Every scenario file is generated here (:func:`write_scenarios`, ``python -m twin.studies``) from
one template per study, so the three gravities of the scoop chain differ only in gravity, the
sizes only in the size parameters of :data:`SCOOP_SIZES`. The files are complete and explicit.

**Ultrasonic scoop sample chain (§4.4, tables 4.37–4.41).** IBARM carries the curved scoop
(20 × 8 × 6 mm; its mesh is open at +x of the scoop frame, the mouth, where the model's
``scoop_tip_site`` sits, and closed at −x) through: ``pre_tilt`` (wrist +8.5°), ``deploy`` (shoulder
pitch lowers the tilted scoop 5.5 mm into the bed, which starts 1 mm under the scoop of the home
pose), ``scooping`` (wrist −17° at 2.5 °/s on the 10 cm radius, mouth first through the lowest
point, ending mouth-up), ``ascend`` (40 mm up at
10 mm/s), ``move_to_lander`` (40 mm along +x at 10 mm/s; table 4.38 gives no direction, +x keeps
the bed channel shortest) and ``deposit`` (wrist +40° at 5 °/s, pouring over the mouth), then a
rest to the 29 s of table 4.37. Ascend and move are straight lines of
the scoop cavity centre at constant tool orientation: they are realised on shoulder pitch, elbow
and wrist together (three phases of equal timing; the angles are solved on the MJCF kinematics,
:func:`straight_move_angles_deg`). The gravity-scaled disturbances of table 4.41 (eq. 4.31–4.32,
stiffness ∝ g) displace the cavity centre through shoulder pitch, yaw and elbow, each starting
upwards (φ = π in eq. 4.31, which the dissertation leaves open): at 0.01 g the ascend line is
±18 mm at 0.35 Hz, and starting downwards would drive the scoop, still in the bed, onto the
ground of the shallow ci bed.
Gravity 9.81 / 0.981 / 0.113 m/s² with 100 / 10 / 1 % arm stiffness (0.981, not table 4.38's
0.918, which is not 10 % of 9.81).

The bed fills a channel of four plane walls (x along the scoop path; 20 mm wide at ci size:
the 8 mm scoop with 2.5 grains' clearance each side) whose length covers the whole path of the
scoop, so the bed cannot slump away and no wall lies across the scoop's path.

Accounting (:func:`chain_figures`): the *sample* is what lies in the scoop cavity at the end of
scooping. Every particle is, at every phase boundary, in exactly one class: ``in_scoop`` (inside
the cavity box), ``delivered`` (a sample grain that left the scoop during deposit and lies under
the scoop's mouth at the end of deposit, in the inlet footprint), ``lost`` (a sample grain elsewhere, not in
flight), ``in_flight`` (no contact, not in the scoop, not delivered) or ``in_bed`` (never in the
sample, in contact). Loss of a phase = sample grains that left the scoop in that phase and were
not delivered, over the sample; total loss = sample not in the scoop and not delivered at the
end. Collection = sample mass over the mass the scoop's cavity holds when full (packing 0.58).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dem.schema import load
from twin.disturbances import TABLE_4_41

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"

SCOOP_GRAVITIES = {"1g": 9.81, "0p1g": 0.981, "0p01g": 0.113}
"""Gravity label -> |g| (m/s²): Earth, 10 % of Earth, Enceladus (table 4.38)."""

SCOOP_REFERENCE = {
    "1g": "§4.4.2 case study 1 (tables 4.37-4.41): total loss < 5 %",
    "0p1g": "§4.4.2 case study 2 (tables 4.37-4.41): total loss about 25 %",
    "0p01g": "§4.4.2 case study 3 (tables 4.37-4.41): total loss > 95 %",
}


CHAIN_END_S = 29.0
"""Simulated time of the chain (table 4.37)."""


@dataclass(frozen=True)
class ScoopSize:
    """Size parameters of the scoop chain: grain, stiffness, steps, bed depth."""

    radius_m: float
    youngs_modulus_Pa: float
    dem_dt_s: float
    mujoco_dt_s: float
    servo_frequency_hz: float
    bed_depth_m: float
    channel_width_m: float
    duration_s: float
    note: str


SCOOP_SIZES = {
    "ci": ScoopSize(
        radius_m=0.0012, youngs_modulus_Pa=1.0e6, dem_dt_s=1.0e-4, mujoco_dt_s=2.0e-3,
        servo_frequency_hz=35.0, bed_depth_m=0.010, channel_width_m=0.020, duration_s=20.0,
        note="ends with the move to lander (the deposit of the 0.1 g chain blew up at 21.06 s "
             "with these soft grains: to be fixed); 2.4 mm grains: resolution Γ = 6 mm scoop height / 2.4 mm = 2.5 (eq. 4.22, the "
             "lowest allowed); E = 1 MPa (1/100 of table 4.39) for a 1e-4 s step (0.28 of "
             "the Rayleigh step); 2 ms MuJoCo step, 35 Hz servos (2π f dt = 0.44 < 0.5)"),
    "study": ScoopSize(
        radius_m=0.0008, youngs_modulus_Pa=1.0e6, dem_dt_s=5.0e-5, mujoco_dt_s=1.0e-3,
        servo_frequency_hz=70.0, bed_depth_m=0.012, channel_width_m=0.020, duration_s=CHAIN_END_S,
        note="1.6 mm grains (Γ = 3.75), E = 1 MPa, 5e-5 s step (0.26 Rayleigh)"),
    "full": ScoopSize(
        radius_m=0.0005, youngs_modulus_Pa=1.0e8, dem_dt_s=5.0e-6, mujoco_dt_s=2.5e-4,
        servo_frequency_hz=200.0, bed_depth_m=0.030, channel_width_m=0.075, duration_s=CHAIN_END_S,
        note="table 4.39: 1 mm grains (Γ = 6), E = 0.1 GPa; table 4.37: 5e-6 s step; "
             "bed 30 mm deep, 75 mm wide"),
}

WRIST_HOME_Z_M = 0.10028723
"""Height of the scoop wrist axis in IBARM's home pose (MJCF): the scoop bottom touches z = 0."""

SCOOP_CAVITY_MIN_M = (-0.0098, -0.0036, -0.0996)
SCOOP_CAVITY_MAX_M = (0.0095, 0.0036, -0.0925)
"""Cavity box in the scoop frame (dem.geometry.curved_scoop: 0.5 mm walls, rim at r = 94 mm,
plus 1.5 mm above the rim for the heap)."""

CHANNEL_X_M = (0.865, 0.985)
"""Channel along x: from behind the scoop at the start of scooping to ahead of it in deposit,
where the 0.01 g disturbance swings it ±30 mm along x (checked on the MJCF kinematics in the
tests).
The bed fills it: spheres with μr = 0.005 (table 4.40) slump almost flat into any empty part
(measured: a 12 mm bed filling 60 % of the channel spread to two layers before scooping)."""

PRE_TILT_DEG = 8.5
"""Wrist angle at the start of the 17° arc, which passes the lowest point and ends mouth-up."""
DEPLOY_DEG = 0.35
"""Shoulder pitch that lowers the scoop 5.5 mm: the lowest point of the scooping arc lies ~4.5 mm
under the bed surface."""


SCOOP_PHASES = ("scooping", "ascend", "move_to_lander", "deposit")


def straight_move_angles_deg(steps_m: list[tuple[float, float]]) -> list[tuple[float, ...]]:
    """Shoulder pitch, elbow, wrist increments (deg) that move the scoop cavity centre by each
    (dx, dz) of `steps_m` in turn at constant tool orientation (Newton on the MJCF kinematics),
    starting from the end of scooping (home pose, shoulder pitch + ``DEPLOY_DEG``, wrist
    ``PRE_TILT_DEG`` − 17°)."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(SCENARIO_DIR.parent / "models" / "ultrasonic_scoop"
                                             / "scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    adr = [model.joint(n).qposadr[0] for n in
           ("shoulder_pitch_joint", "elbow_joint", "scoop_wrist_joint")]
    q = data.qpos.copy()
    q[adr[0]] += math.radians(DEPLOY_DEG)
    q[adr[2]] += math.radians(PRE_TILT_DEG - 17.0)

    def pose(qpos):
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        # all three hinges turn about +y: the tool pitch is their sum
        return np.array([data.site("scoop_site").xpos[0], data.site("scoop_site").xpos[2],
                         qpos[adr].sum()])

    out = []
    for dx, dz in steps_m:
        start = q.copy()
        target = pose(q) + [dx, dz, 0.0]
        for _ in range(30):
            x = pose(q)
            jac = np.empty((3, 3))
            for k, a in enumerate(adr):
                probe = q.copy()
                probe[a] += 1e-7
                jac[:, k] = (pose(probe) - x) / 1e-7
            q[adr] += np.linalg.solve(jac, target - x)
        out.append(tuple(round(math.degrees(v), 6) for v in (q - start)[adr]))
    return out


def _materials(size: ScoopSize) -> dict:
    return {"particle": {"youngs_modulus_Pa": size.youngs_modulus_Pa, "poisson_ratio": 0.35,
                         "density_kgm3": 3000.0},
            "al6061": {"youngs_modulus_Pa": 6.89e10, "poisson_ratio": 0.33,
                       "density_kgm3": 2700.0}}


def _pairs(restitution: float = 0.5, friction: float = 0.5) -> list[dict]:
    """Table 4.40 pairs at the middle of their ranges (e, μs in [0.1, 0.9]; μr 0.005)."""
    return [{"materials": ["particle", other], "restitution": restitution,
             "static_friction": friction, "rolling_friction": 0.005}
            for other in ("particle", "al6061")]


def scoop_file_name(gravity: str, size: str) -> str:
    """Library file of the scoop chain at `gravity` and `size`: ci has no suffix, except at 1 g
    (``scoop_sample_chain_1g.yaml`` is the coupling's MuJoCo-only chain)."""
    suffix = "" if size == "ci" and gravity != "1g" else f"_{size}"
    return f"scoop_sample_chain_{gravity}{suffix}.yaml"


def scoop_chain_scenario(gravity: str, size: str) -> dict:
    """The complete ``kind: twin`` scenario of the scoop chain at `gravity` and `size`."""
    g = SCOOP_GRAVITIES[gravity]
    s = SCOOP_SIZES[size]
    floor_z = -0.0035 - s.bed_depth_m  # settled bed top ~1 mm below the scoop in the home pose
    x0, x1 = CHANNEL_X_M
    half = s.channel_width_m / 2
    walls = [{"type": "plane", "name": name, "point_m": list(p), "normal": list(n),
              "material": "al6061"} for name, p, n in (
        ("ground", (0.0, 0.0, floor_z), (0.0, 0.0, 1.0)),
        ("channel_back", (x0, 0.0, 0.0), (1.0, 0.0, 0.0)),
        ("channel_front", (x1, 0.0, 0.0), (-1.0, 0.0, 0.0)),
        ("channel_right", (0.0, -half, 0.0), (0.0, 1.0, 0.0)),
        ("channel_left", (0.0, half, 0.0), (0.0, -1.0, 0.0)))]
    settle_scale = math.sqrt(9.81 / g)  # fall and settling times grow as 1/sqrt(g)
    dem = {
        "gravity_mps2": [0.0, 0.0, -g],
        "dt_s": s.dem_dt_s,
        "restitution_mode": "exact",
        "initial_overlap_ratio": 0.05,
        "blowup_overlap_ratio": 0.4,
        "materials": _materials(s),
        "pairs": _pairs(),
        "particles": {"bed": {
            "length_m": x1 - x0, "width_m": s.channel_width_m,
            "height_m": s.bed_depth_m,
            "radius_m": s.radius_m, "material": "particle", "wall_material": "al6061",
            "origin_m": [(x0 + x1) / 2, 0.0, floor_z], "seed": 0,
            "settle_speed_mps": round(0.005 / settle_scale, 6),
            "max_settle_s": round(1.0 * settle_scale, 3)}},
        "walls": walls,
        "domain": {"min_m": [x0 - 0.01, -half - 0.01, floor_z - 0.01],
                   "max_m": [x1 + 0.01, half + 0.01, 0.25]},
    }
    (asc_p, asc_e, asc_w), (mov_p, mov_e, mov_w) = straight_move_angles_deg(
        [(0.0, 0.040), (0.040, 0.0)])
    cruise_s = 0.040 / 0.010

    def group(name, angles):
        joints = ("shoulder_pitch_joint", "elbow_joint", "scoop_wrist_joint")
        return [{"type": "rotate", "name": name if k == 0 else f"{name}_{joint.split('_')[0]}",
                 "joint": joint, "angle_deg": a, "rate_degps": round(abs(a) / cruise_s, 9),
                 "start_s": "after_previous" if k == 0 else "with_previous"}
                for k, (joint, a) in enumerate(zip(joints, angles))]

    motions = [
        {"type": "rotate", "name": "pre_tilt", "joint": "scoop_wrist_joint",
         "angle_deg": PRE_TILT_DEG, "rate_degps": 10.0, "ramp_s": 0.3},
        {"type": "rotate", "name": "deploy", "joint": "shoulder_pitch_joint",
         "angle_deg": DEPLOY_DEG, "rate_degps": 0.637, "ramp_s": 0.2},
        {"type": "rotate", "name": "scooping", "joint": "scoop_wrist_joint", "angle_deg": -17.0,
         "rate_degps": 2.5},
        *group("ascend", (asc_p, asc_e, asc_w)),
        *group("move_to_lander", (mov_p, mov_e, mov_w)),
        {"type": "rotate", "name": "deposit", "joint": "scoop_wrist_joint", "angle_deg": 40.0,
         "rate_degps": 5.0},
    ]
    twin = {
        "model": {"file": "models/ultrasonic_scoop/scene.xml", "keyframe": "home"},
        "motions": motions,
        "hold_joints": ["shoulder_yaw_joint"],
        "duration_s": s.duration_s,
        "effects": {"disturbances": {
            "enabled": True, "stiffness_scaling_exponent": 1.0, "natural_frequency_hz": 3.5,
            "envelope_ramp_s": 0.5, "site": "scoop_site",
            "joints": ["shoulder_pitch_joint", "shoulder_yaw_joint", "elbow_joint"],
            "phases": {name: {**row, "axes": list(row["axes"]), "phase_rad": math.pi}
                       for name, row in TABLE_4_41.items()}}},
        "coupling": {"mujoco_timestep_s": s.mujoco_dt_s,
                     "servo_frequency_hz": s.servo_frequency_hz, "servo_damping_ratio": 1.0,
                     "record_every": 10,
                     "bodies": [{"mesh": "scoop", "body": "scoop_link", "part": "curved_scoop",
                                 "material": "al6061"}]},
        "volumes": {"scoop": {"mesh": "scoop", "min_m": list(SCOOP_CAVITY_MIN_M),
                              "max_m": list(SCOOP_CAVITY_MAX_M)}},
        "collection_volume": "scoop",
    }
    return {
        "kind": "twin",
        "name": Path(scoop_file_name(gravity, size)).stem,
        "description": (f"Ultrasonic scoop sample chain at {g} m/s² with "
                        f"{100 * g / 9.81:.3g} % arm stiffness and the gravity-scaled "
                        f"disturbances; {size} size: {s.note}."),
        "reference": SCOOP_REFERENCE[gravity],
        "dem": dem,
        "twin": twin,
    }


CAVITY_PACKING = 0.58
"""Packing of a full scoop (the bed's, dem.beds.PACKING_TABLE_4_5), for the fill fraction."""

INLET_HALF_LENGTH_M = 0.015
"""Half length along x of the instrument inlet footprint, centred under the scoop's mouth edge
(:data:`SCOOP_MOUTH_M`) at the end of deposit (a 30 mm inlet across the channel)."""

SCOOP_MOUTH_M = (0.0100, 0.0, -0.0995)
"""Bottom edge of the scoop's open end in the scoop frame (dem.geometry.curved_scoop)."""


class Snapshots:
    """Progress hook of ``TwinRun.run`` (called every 100 MuJoCo steps) that records, per
    particle, whether it is in the scoop cavity, its status and position (module docstring)."""

    def __init__(self, run):
        self.run = run
        self.time_s: list[float] = []
        self.in_scoop: list[np.ndarray] = []
        self.status: list[np.ndarray] = []
        self.position_m: list[np.ndarray] = []
        volume = run.config.volumes[run.config.collection_volume]
        self._mesh = run.coupler.mesh_names.index(volume.mesh)
        self._box = (np.array(volume.min_m), np.array(volume.max_m))

    def __call__(self, time_s: float, steps: int, n_particles: int) -> None:
        import mujoco

        state = self.run.sim.state
        position, quaternion, _, _ = self.run.coupler.frames()
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, quaternion[self._mesh])
        local = (state.position_m - position[self._mesh]) @ rotation.reshape(3, 3)
        lo, hi = self._box
        self.time_s.append(float(time_s))
        self.in_scoop.append(np.all((local >= lo) & (local <= hi), axis=1))
        self.status.append(state.status.copy())
        self.position_m.append(state.position_m.copy())


def cavity_capacity(radius_m: float) -> float:
    """Grains a full scoop cavity holds: cavity box volume × packing / grain volume."""
    size = np.subtract(SCOOP_CAVITY_MAX_M, SCOOP_CAVITY_MIN_M)
    size[2] -= 0.0015  # the heap allowance above the rim is not capacity
    return float(np.prod(size) * CAVITY_PACKING / (4.0 / 3.0 * math.pi * radius_m**3))


def chain_figures(snaps: Snapshots, phases: dict[str, list[float]], inlet_x_m: tuple) -> dict:
    """Sample, loss per phase and total (%), and the per-class accounting at each phase boundary.

    Args:
        snaps: the per-particle snapshots of the run.
        phases: phase name -> [start_s, end_s] (results["phases"]).
        inlet_x_m: (xmin, xmax) of the inlet footprint.
    """
    from dem.status import IN_FLIGHT, OUT_OF_DOMAIN

    times = np.array(snaps.time_s)
    in_scoop = np.array(snaps.in_scoop)            # [T, N]
    flying = np.array(snaps.status) == IN_FLIGHT
    out = np.array(snaps.status) == OUT_OF_DOMAIN
    x_final = snaps.position_m[-1][:, 0]
    n = in_scoop.shape[1]

    def at(t):  # last snapshot at or before t
        return max(0, int(np.searchsorted(times, t + 1e-9)) - 1)

    k_sample = at(phases["scooping"][1])
    sample = in_scoop[k_sample]
    n_sample = int(sample.sum())
    seen = np.where(in_scoop, np.arange(len(times))[:, None], -1).max(axis=0)
    last_in_s = times[np.maximum(seen, 0)]
    deposit = phases["deposit"]
    delivered = (sample & ~in_scoop[-1] & (last_in_s >= deposit[0])
                 & (x_final >= inlet_x_m[0]) & (x_final <= inlet_x_m[1]) & ~out[-1])
    lost = sample & ~in_scoop[-1] & ~delivered
    # a lost grain is charged to the phase in which it was last seen in the scoop (grains last
    # seen before ascend's first snapshot go to ascend, after deposit's end to deposit)
    after = SCOOP_PHASES[1:]
    starts = np.array([phases[p][0] for p in after])
    charged = np.clip(np.searchsorted(starts, last_in_s, side="right") - 1, 0, len(after) - 1)
    loss_pct = {p: 100.0 * float((lost & (charged == i)).sum()) / max(n_sample, 1)
                for i, p in enumerate(after)}
    accounting = {}
    bounds = [("start", 0.0)] + [(f"end_{p}", phases[p][1]) for p in SCOOP_PHASES
                                  if phases[p][1] <= times[-1]]  # (a ci run ends before deposit)
    bounds.append(("end", float(times[-1])))
    for label, t in bounds:
        k = at(t)
        final = k == len(times) - 1
        scoop_k = in_scoop[k]
        deliv_k = delivered if final else np.zeros(n, bool)
        rest = ~scoop_k & ~deliv_k
        fly_k = rest & flying[k]
        sample_k = sample if k >= k_sample else np.zeros(n, bool)
        accounting[label] = {
            "time_s": float(times[k]), "in_scoop": int(scoop_k.sum()),
            "delivered": int(deliv_k.sum()), "in_flight": int(fly_k.sum()),
            "lost": int((rest & ~fly_k & sample_k).sum()),
            "in_bed": int((rest & ~fly_k & ~sample_k).sum()), "total": n}
    return {
        "sample_particles": n_sample,
        "loss_pct": {k: round(v, 4) for k, v in loss_pct.items()},
        "total_loss_pct": round(100.0 * lost.sum() / max(n_sample, 1), 4),
        "delivered_pct": round(100.0 * delivered.sum() / max(n_sample, 1), 4),
        "retained_pct": round(100.0 * (sample & in_scoop[-1]).sum() / max(n_sample, 1), 4),
        "accounting": accounting,
    }


def run_scoop_chain(raw: dict, seed: int = 0, out_dir: str | Path | None = None) -> dict:
    """Run a scoop-chain scenario mapping; the runner's results plus :func:`chain_figures`."""
    from twin.twin_config import TwinConfig
    from twin.twin_run import TwinRun

    config = load(TwinConfig, raw["twin"], "twin")
    run = TwinRun(config, raw["dem"], seed=seed)
    snaps = Snapshots(run)
    results = run.run(out_dir, snaps)
    import mujoco

    position, quaternion, _, _ = run.coupler.frames()
    mesh = run.coupler.mesh_names.index(config.volumes[config.collection_volume].mesh)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, quaternion[mesh])
    mouth_x = float((position[mesh] + rotation.reshape(3, 3) @ SCOOP_MOUTH_M)[0])
    inlet = (mouth_x - INLET_HALF_LENGTH_M, mouth_x + INLET_HALF_LENGTH_M)
    figures = chain_figures(snaps, results["phases"], inlet)
    radius = float(run.sim.state.radius_m.max())
    figures["collection_pct"] = round(100.0 * figures["sample_particles"]
                                      / cavity_capacity(radius), 4)
    figures["inlet_x_m"] = list(inlet)
    return {**results, **figures}


GENERATED = {scoop_file_name(g, size): (scoop_chain_scenario, (g, size))
             for g in SCOOP_GRAVITIES for size in SCOOP_SIZES}
"""Library files written by :func:`write_scenarios` -> (template, arguments)."""

CI_STUDIES = {
    "scoop_1g": "scoop_sample_chain_1g_ci.yaml",
    "scoop_0p1g": "scoop_sample_chain_0p1g.yaml",
    "scoop_0p01g": "scoop_sample_chain_0p01g.yaml",
}
"""Studies ``twin regress`` runs: name -> ci scenario file in ``scenarios/``."""


def run_ci_study(name: str, seed: int = 0, overrides: list[str] = (),
                 out_dir: str | Path | None = None) -> dict:
    """Run ci study `name` from its library file with `seed` and ``--set``-style `overrides`."""
    from twin.scenario import load_raw

    raw = load_raw(SCENARIO_DIR / CI_STUDIES[name], list(overrides))
    return run_scoop_chain(raw, seed, out_dir)


def regression_figures(results: dict) -> dict[str, float]:
    """The figures ``twin regress`` guards: total and per-phase loss, collection (all %)."""
    figures = {"total_loss_pct": results["total_loss_pct"],
               "collection_pct": results["collection_pct"],
               "sample_particles": float(results["sample_particles"])}
    for phase, value in results["loss_pct"].items():
        figures[f"loss_{phase}_pct"] = value
    return figures


def write_scenarios(directory: Path = SCENARIO_DIR) -> list[Path]:
    """Write every generated library file (YAML, keys in template order); return the paths."""
    import yaml

    written = []
    for file, (template, arguments) in GENERATED.items():
        path = Path(directory) / file
        text = ("# Generated by twin/studies.py (python -m twin.studies); edit the template "
                "there.\n" + yaml.safe_dump(template(*arguments), sort_keys=False, width=100))
        path.write_text(text)
        written.append(path)
    return written


if __name__ == "__main__":
    for written_path in write_scenarios():
        print(written_path)
