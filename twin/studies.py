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
``scoop_tip_site`` sits, and closed at −x) through: ``pre_tilt`` (wrist +8.5°), ``deploy``
(shoulder pitch lowers the tilted scoop 5.5 mm into the bed, which starts 1 mm under the scoop of
the home pose), ``scooping`` (wrist −17° at 2.5 °/s on the 10 cm radius, mouth first through the
lowest point, ending mouth-up), ``ascend`` (40 mm up at 10 mm/s), ``move_to_lander`` (40 mm at
10 mm/s diagonally back and sideways to the instrument chamber beside the bed,
:data:`MOVE_TO_LANDER_M`) and ``deposit`` (wrist +40° at 5 °/s, pouring over the mouth into the
chamber, :data:`CHAMBER_X_M`), then a rest to the 29 s of table 4.37. Ascend and the move's
back component are straight lines of the scoop cavity centre at constant tool orientation,
realised on shoulder pitch, elbow and wrist together (phases of equal timing; the angles are
solved on the MJCF kinematics, :func:`straight_move_angles_deg`); the sideways component is the
shoulder yaw. The gravity-scaled disturbances of table 4.41 (eq. 4.31–4.32, stiffness ∝ g)
displace the cavity centre through shoulder pitch, yaw and elbow, each starting upwards (φ = π
in eq. 4.31, which the dissertation leaves open): at 0.01 g the ascend line is ±18 mm at
0.35 Hz, and starting downwards would drive the scoop, still in the bed, onto the ground of the
shallow ci bed. Gravity 9.81 / 0.981 / 0.113 m/s² with 100 / 10 / 1 % arm stiffness
(:data:`SCOOP_STIFFNESS`, case studies 1-3; 0.981, not table 4.38's 0.918, which is not 10 % of
9.81). The arm works in its ``scoop_work`` pose, elbow bent, which keeps the reach margin
:data:`REACH_MARGIN_M_PER_RAD` in every phase (:data:`SCOOP_MODEL_FILE`).

The bed fills a channel (x along the scoop path; 20 mm wide at ci size: the 8 mm scoop with 2.5
grains' clearance each side) that covers the scooping path, so the bed cannot slump away; the
walls the scoop passes over are low plates (:data:`CHANNEL_X_M`), and beside it lies the chamber.

Accounting (:func:`chain_figures`): the *sample* is what lies in the scoop cavity at the end of
scooping. Every particle is, at every phase boundary, in exactly one class: ``in_scoop`` (inside
the cavity box), ``delivered`` (a sample grain that left the scoop during deposit and lies in
the instrument chamber at the end), ``lost`` (a sample grain elsewhere, not in flight),
``in_flight`` (no contact, not in the scoop, not delivered) or ``in_bed`` (never in the sample,
in contact). Loss of a phase = sample grains that left the scoop in that phase and were not
delivered, over the sample; total loss = sample not in the scoop and not delivered at the end.
Collection = sample mass over the mass the scoop's cavity holds when full (packing 0.58).
A sample still in the scoop at the end is neither lost nor delivered (``retained_pct``): at ci
size the cavity is 2.92 grains wide and on some beds a three-grain arch across the mouth holds
the whole sample through the deposit, at any g (docs/studies.md), so read ``delivered_pct``
beside ``total_loss_pct``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dem.schema import load
from twin.coupling import MeshFrame
from twin.disturbances import TABLE_4_41

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"

SCOOP_GRAVITIES = {"1g": 9.81, "0p1g": 0.981, "0p01g": 0.113}
"""Gravity label -> |g| (m/s²): Earth, 10 % of Earth, Enceladus (table 4.38)."""

SCOOP_STIFFNESS = {"1g": 1.0, "0p1g": 0.1, "0p01g": 0.01}
"""Gravity label -> arm stiffness as a fraction of the 1 g arm's: §4.4.2's case studies, "full",
"10% full" and "1% full RA's stiffness" (k ∝ g, §4.4.1, with 1 % for Enceladus' 0.113 m/s²:
deposit line 30.4 mm at 0.35 Hz, case study 3's "about 30 mm" at "about 10 %" of the frequency).
The chain runs in IBARM's working pose (:data:`SCOOP_KEYFRAME`), which has the reach margin for
it; in the home pose (arm nearly straight) the 1 % deposit line drove the arm into its elbow
singularity (smallest Jacobian singular value 0.0004 m/rad at 21.6 s, measured, MuJoCo only),
which is why the chain ran at 1.15 % (0.113 / 9.81) until the pose moved."""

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
        radius_m=0.0012, youngs_modulus_Pa=1.0e6, dem_dt_s=1.25e-4, mujoco_dt_s=2.0e-3,
        servo_frequency_hz=35.0, bed_depth_m=0.010, channel_width_m=0.020, duration_s=CHAIN_END_S,
        note="2.4 mm grains: resolution Γ = 6 mm scoop height / 2.4 mm = 2.5 (eq. 4.22, the "
             "lowest allowed); E = 1 MPa (1/100 of table 4.39) for a 1.25e-4 s step (0.34 of "
             "the Rayleigh step, the fraction of table 4.37's 5e-6 s for table 4.39's grain); "
             "2 ms MuJoCo step, 35 Hz servos (2π f dt = 0.44 < 0.5)"),
    "study": ScoopSize(
        radius_m=0.0008, youngs_modulus_Pa=1.0e6, dem_dt_s=5.0e-5, mujoco_dt_s=1.0e-3,
        servo_frequency_hz=70.0, bed_depth_m=0.012, channel_width_m=0.020, duration_s=CHAIN_END_S,
        note="1.6 mm grains (Γ = 3.75), E = 1 MPa, 5e-5 s step (0.26 Rayleigh)"),
    "full": ScoopSize(
        radius_m=0.0005, youngs_modulus_Pa=1.0e8, dem_dt_s=5.0e-6, mujoco_dt_s=2.5e-4,
        servo_frequency_hz=200.0, bed_depth_m=0.030, channel_width_m=0.075, duration_s=CHAIN_END_S,
        note="table 4.39: 1 mm grains (Γ = 6), E = 0.1 GPa; table 4.37: 5e-6 s step; "
             "bed 30 mm deep, 75 mm wide (from 10 mm beside the scoop to −65 mm)"),
}

WRIST_HOME_Z_M = 0.10028723
"""Height of the scoop wrist axis in IBARM's home pose (MJCF): the scoop bottom touches z = 0."""

SCOOP_CAVITY_MIN_M = (-0.0098, -0.0036, -0.0996)
SCOOP_CAVITY_MAX_M = (0.0095, 0.0036, -0.0925)
"""Cavity box in the scoop frame (dem.geometry.curved_scoop: 0.5 mm walls, rim at r = 94 mm,
plus 1.5 mm above the rim for the heap)."""

SCOOP_MODEL_FILE = "models/ibarm/scene_scoop_work.xml"
SCOOP_KEYFRAME = "scoop_work"
"""The chain's model and start pose: IBARM + scoop (the generated scene, included) in the working
pose ``scoop_work``: elbow up and bent 45° (shoulder pitch −0.1 rad, elbow 0.781 rad), the scoop
in its home orientation and height, 43.9 mm nearer the base (scoop site at x = 0.855 m). The
home pose (forearm horizontal, elbow −0.5 rad) has the arm nearly straight: the smallest
singular value of the pitch/yaw/elbow Jacobian at the scoop site is 0.063 m/rad there and falls
to 0.0006 m/rad when case study 3's 1 % deposit line (30 mm) stretches it (measured, MuJoCo
only); the working pose keeps :data:`REACH_MARGIN_M_PER_RAD` over every chain."""

REACH_MARGIN_M_PER_RAD = 0.15
"""Criterion of the working pose: the smallest singular value of the disturbance Jacobian
(shoulder pitch, yaw, elbow columns at ``scoop_site``) stays at least this in every phase of
every chain, ci and study size, disturbances included (:func:`reach_margin_m_per_rad`; measured
in ``scoop_work``: ≥ 0.198 m/rad, 3/4 of which is this bound, so a pose change that loses a
quarter of the margin fails the test). The home pose starts at 0.063 m/rad; there the 1 % line
drove it to 0.0006, the damped pseudo-inverse turned the 30 mm line into elbow swings of
hundreds of degrees and MuJoCo diverged."""

CHANNEL_X_M = (0.821, 0.883)
"""Channel along x: from behind the scoop at the start of scooping to ahead of its furthest point
(the ascend, whose 0.01 g disturbance carries the scoop's front to 0.878 m; checked on the MJCF
kinematics in the tests; the home-pose chain's channel, 43.9 mm nearer the base). The bed fills
it: spheres with μr = 0.005 (table 4.40) slump almost flat into any empty part (measured: a 12
mm bed filling 60 % of the channel spread to two layers before scooping). The front (+x) and
right (−y) walls are planes, which the scoop never reaches; the back (−x) and left (+y) walls
are low plates (up to :data:`WALL_TOP_Z_M`), because the move to lander carries the scoop over
the left one and the deposit swings it back past the back one (its back to 0.737 m at 0.01 g),
where a plane would crush the grains it carries."""

CHANNEL_LEFT_Y_M = 0.010
"""The channel's left (+y, chamber-side) wall: 10 mm beside the scoop's centre line, 6 mm from
its side; a wider bed (full size, table 4.39's 75 mm) extends to −y."""

WALL_TOP_Z_M = 0.0015
"""Top of the plate walls: 5 mm over the nominal bed top (z = −3.5 mm at every size) and 6 mm
under the lowest point of the scoop outside the channel (3.2 mm, in the 0.01 g deposit,
which swings it over the chamber)."""

CHAMBER_X_M = (0.726, 0.836)
CHAMBER_Y_M = (0.016, 0.044)
"""The science instrument chamber the deposit pours into (§4.4: "deposit into science
instrument chamber"; the dissertation gives no size): a box of four plates on the ground up to
:data:`WALL_TOP_Z_M`, 110 × 28 × 15 mm, beside the bed channel, under the scoop after the move
to lander (scoop at y = 21–32 mm; mouth at x = 0.848 → 0.781 m, z = 0.045 → 0.034 m as the
wrist tilts the scoop from 8° mouth-up to 32° mouth-down, on the MJCF kinematics at 1 g; at
0.01 g the deposit disturbance swings it ±30 mm along x and z). The chain's own sample, below
the rim, pours once the lip is over this box and falls in whole; a rim-full or heaped sample
sheds its front from the first degrees of the tilt, in front of the front wall (13-23 % lost at
1 g and 0.1 g; none in the deposit with the front wall at 0.870 m; DEM-only, docs/studies.md)."""

DOMAIN_X_MIN_M = 0.656
"""Domain's back end: 8 cm behind the 0.01 g deposit swing, over the ground the spill lands on."""

PRE_TILT_DEG = 8.5
"""Wrist angle at the start of the 17° arc, which passes the lowest point and ends mouth-up."""
DEPLOY_DEG = 0.368
"""Shoulder pitch that lowers the scoop 5.5 mm (on the 0.855 m lever of the working pose): at the
lowest point of the scooping arc the scoop's bottom lies 3.0-4.3 mm under the ci bed's surface
and its rim 1.7-3.0 mm above it, so the sample fills about a third of the cavity (tables
4.37-4.38 give no depth; docs/studies.md, "Does the twin's scooping make the dissertation's
sample?")."""
DEPLOY_S = 0.55
"""Cruise time of the deploy (its 0.2 s ramps come on top): the 5.5 mm at table 4.38's 10 mm/s
of the linear moves (the scoop site drops 5.39 mm, measured on the MJCF kinematics), as in the
home-pose chain (0.35° at 0.637 °/s). The rate is derived,
``DEPLOY_DEG / DEPLOY_S``, so a pose that changes the angle keeps the chain's timing."""


ASCEND_M = 0.040
"""Ascend from surface: 40 mm straight up at 10 mm/s (table 4.38)."""

MOVE_TO_LANDER_M = (-0.028284271, 0.028284271)
"""Move to lander: 40 mm at 10 mm/s (table 4.38) diagonally back (−x, towards the arm's base)
and sideways (+y, on the shoulder yaw) to the instrument chamber beside the bed; table 4.38 gives
no direction, and each axis alone failed (measured on the ci chain in the home pose, before
the working pose :data:`SCOOP_KEYFRAME`; the diagonal was kept, not re-chosen, in it):

* +x straightens the arm (elbow −33° → −4°): the pitch and elbow columns of the scoop-site
  Jacobian become parallel (smallest singular value 0.06 → 0 m/rad), the disturbance's servo
  targets J⁺ p grow without bound: the scoop shook at up to 4800 m/s² at 1 g (85 % of the sample
  lost) and the arm diverged at 0.1 g and 0.01 g;
* +y alone leaves the arm 30 mm short of full reach, less than the 0.01 g deposit disturbance
  (26 mm along x): the elbow straightened and the servos lost the arm for 0.1 s at each peak;
* −x alone pours back onto the bed (3 of 25 grains at 1 g landed on it)."""

SCOOP_PHASES = ("scooping", "ascend", "move_to_lander", "deposit")


def scoop_work_pose():
    """IBARM + scoop (:data:`SCOOP_MODEL_FILE`) and its data in the pose :data:`SCOOP_KEYFRAME`."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(SCENARIO_DIR.parent / SCOOP_MODEL_FILE))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(SCOOP_KEYFRAME).id)
    return model, data


def straight_move_angles_deg(steps_m: list[tuple[float, float]]) -> list[tuple[float, ...]]:
    """Shoulder pitch, elbow, wrist increments (deg) that move the scoop cavity centre by each
    (dx, dz) of `steps_m` in turn at constant tool orientation (Newton on the MJCF kinematics),
    starting from the end of scooping (working pose, shoulder pitch + ``DEPLOY_DEG``, wrist
    ``PRE_TILT_DEG`` − 17°)."""
    import mujoco

    model, data = scoop_work_pose()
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


def scoop_yaw_radius_m() -> float:
    """Horizontal distance of the scoop cavity centre from the shoulder yaw axis midway through
    the move to lander (MJCF kinematics): a yaw of d / r moves it d sideways (0.1 mm off)."""
    import mujoco

    model, data = scoop_work_pose()
    pitch, elbow, wrist = np.sum(straight_move_angles_deg(
        [(0.0, ASCEND_M), (MOVE_TO_LANDER_M[0] / 2, 0.0)]), axis=0)
    for joint, angle in (("shoulder_pitch_joint", DEPLOY_DEG + pitch), ("elbow_joint", elbow),
                         ("scoop_wrist_joint", PRE_TILT_DEG - 17.0 + wrist)):
        data.qpos[model.joint(joint).qposadr[0]] += math.radians(angle)
    mujoco.mj_kinematics(model, data)
    axis = data.xpos[model.body("shoulder_link").id]
    return float(np.linalg.norm((data.site("scoop_site").xpos - axis)[:2]))


def reach_margin_m_per_rad(raw: dict) -> dict:
    """Reach margin of a scoop chain: a MuJoCo-only run of the scenario mapping `raw` (gravity
    from its ``dem`` block, disturbances on), sampled by the runner's progress hook (every 100
    MuJoCo steps: 0.2 s at ci, 0.1 s at study size).

    Returns:
        ``sigma_min`` (phase -> smallest singular value of the shoulder pitch / yaw / elbow
        columns of the ``scoop_site`` Jacobian, m/rad; ``rest`` after the deposit), the site's
        ``site_min_m`` / ``site_max_m`` (world, [3]) and ``end_s``, the time reached.
    """
    import mujoco

    from twin.twin_config import TwinConfig
    from twin.twin_run import TwinRun

    twin = {**raw["twin"], "gravity_mps2": raw["dem"]["gravity_mps2"]}
    run = TwinRun(load(TwinConfig, twin, "twin"), None)
    model, data = run.model, run.data
    columns = [model.joint(n).dofadr[0]
               for n in ("shoulder_pitch_joint", "shoulder_yaw_joint", "elbow_joint")]
    site = model.site("scoop_site").id
    names = ("pre_tilt", "deploy", *SCOOP_PHASES)
    windows = [run.plan.window(n) for n in names]
    jacobian = np.zeros((3, model.nv))
    sigma = {n: math.inf for n in (*names, "rest")}
    low, high = np.full(3, np.inf), np.full(3, -np.inf)

    def hook(time_s, steps, n_particles):
        mujoco.mj_jacSite(model, data, jacobian, None, site)
        value = np.linalg.svd(jacobian[:, columns], compute_uv=False).min()
        phase = next((w.name for w in windows if w.start_s <= time_s <= w.end_s), "rest")
        sigma[phase] = min(sigma[phase], float(value))
        np.minimum(low, data.site_xpos[site], out=low)
        np.maximum(high, data.site_xpos[site], out=high)

    run.run(None, hook)
    return {"sigma_min": sigma, "site_min_m": low, "site_max_m": high, "end_s": float(data.time)}


def _quaternion(axis: tuple[float, float, float], angle_rad: float) -> np.ndarray:
    return np.array([math.cos(angle_rad / 2), *(math.sin(angle_rad / 2) * np.array(axis))])


def wall_plate(name: str, normal: str, at_m: float, span_m: tuple[float, float],
               floor_z_m: float, top_z_m: float = WALL_TOP_Z_M) -> dict:
    """A 2 mm wall plate centred on the plane `normal` (x or y) = `at_m`, spanning `span_m` along
    the other horizontal axis (plus 2 mm each end) and from under the ground at `floor_z_m` up
    to `top_z_m`: a square ``lander_deck`` prism (4 sides) turned on its edge."""
    from twin.coupling import quat_multiply

    thickness = 0.002
    side = max(top_z_m - floor_z_m + 0.002, span_m[1] - span_m[0] + 0.004)
    centre = (span_m[0] + span_m[1]) / 2
    square = _quaternion((0.0, 0.0, 1.0), math.pi / 4)  # the diamond's edges along x and y
    if normal == "x":  # prism axis z -> x, square in y-z
        turn = _quaternion((0.0, 1.0, 0.0), math.pi / 2)
        position = [at_m - thickness / 2, centre]
    else:  # prism axis z -> y, square in x-z
        turn = _quaternion((1.0, 0.0, 0.0), -math.pi / 2)
        position = [centre, at_m - thickness / 2]
    quaternion = quat_multiply(turn[None], square[None])[0]
    return {"type": "mesh", "name": name, "material": "al6061", "generator": "lander_deck",
            "params": {"n_sides": 4, "circumradius_m": round(side / math.sqrt(2), 9),
                       "thickness_m": thickness, "element_size_m": 1.0},
            "position_m": [round(v, 9) for v in position] + [round(top_z_m - side / 2, 9)],
            "quaternion_wxyz": [round(float(v), 12) for v in quaternion]}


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
    y0, y1 = CHANNEL_LEFT_Y_M - s.channel_width_m, CHANNEL_LEFT_Y_M
    walls = [{"type": "plane", "name": name, "point_m": list(p), "normal": list(n),
              "material": "al6061"} for name, p, n in (
        ("ground", (0.0, 0.0, floor_z), (0.0, 0.0, 1.0)),
        ("channel_front", (x1, 0.0, 0.0), (-1.0, 0.0, 0.0)),
        ("channel_right", (0.0, y0, 0.0), (0.0, 1.0, 0.0)))]
    (cx0, cx1), (cy0, cy1) = CHAMBER_X_M, CHAMBER_Y_M
    walls += [wall_plate("channel_back", "x", x0 - 0.001, (y0, y1), floor_z),
              wall_plate("channel_left", "y", y1 + 0.001, (x0, x1), floor_z),
              wall_plate("chamber_back", "x", cx0 - 0.001, (cy0, cy1), floor_z),
              wall_plate("chamber_front", "x", cx1 + 0.001, (cy0, cy1), floor_z),
              wall_plate("chamber_right", "y", cy0 - 0.001, (cx0, cx1), floor_z),
              wall_plate("chamber_left", "y", cy1 + 0.001, (cx0, cx1), floor_z)]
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
            "origin_m": [(x0 + x1) / 2, round((y0 + y1) / 2, 9), floor_z], "seed": 0,
            "settle_speed_mps": round(0.005 / settle_scale, 6),
            "max_settle_s": round(1.0 * settle_scale, 3)}},
        "walls": walls,
        "domain": {"min_m": [DOMAIN_X_MIN_M, y0 - 0.01, floor_z - 0.01],
                   "max_m": [x1 + 0.01, cy1 + 0.01, 0.25]},
    }
    (asc_p, asc_e, asc_w), (mov_p, mov_e, mov_w) = straight_move_angles_deg(
        [(0.0, ASCEND_M), (MOVE_TO_LANDER_M[0], 0.0)])
    cruise_s = ASCEND_M / 0.010
    yaw_deg = math.degrees(MOVE_TO_LANDER_M[1] / scoop_yaw_radius_m())

    def group(name, angles, joints=("shoulder_pitch_joint", "elbow_joint", "scoop_wrist_joint")):
        return [{"type": "rotate", "name": name if k == 0 else f"{name}_{joint.split('_')[0]}",
                 "joint": joint, "angle_deg": a, "rate_degps": round(abs(a) / cruise_s, 9),
                 "start_s": "after_previous" if k == 0 else "with_previous"}
                for k, (joint, a) in enumerate(zip(joints, angles))]

    motions = [
        {"type": "rotate", "name": "pre_tilt", "joint": "scoop_wrist_joint",
         "angle_deg": PRE_TILT_DEG, "rate_degps": 10.0, "ramp_s": 0.3},
        {"type": "rotate", "name": "deploy", "joint": "shoulder_pitch_joint",
         "angle_deg": DEPLOY_DEG,
         "rate_degps": round(DEPLOY_DEG / DEPLOY_S, 9), "ramp_s": 0.2},
        {"type": "rotate", "name": "scooping", "joint": "scoop_wrist_joint", "angle_deg": -17.0,
         "rate_degps": 2.5},
        *group("ascend", (asc_p, asc_e, asc_w)),
        *group("move_to_lander", (round(yaw_deg, 6), mov_p, mov_e, mov_w),
               ("shoulder_yaw_joint", "shoulder_pitch_joint", "elbow_joint",
                "scoop_wrist_joint")),
        {"type": "rotate", "name": "deposit", "joint": "scoop_wrist_joint", "angle_deg": 40.0,
         "rate_degps": 5.0},
    ]
    twin = {
        "model": {"file": SCOOP_MODEL_FILE, "keyframe": SCOOP_KEYFRAME},
        "motions": motions,
        "duration_s": s.duration_s,
        "effects": {"disturbances": {
            "enabled": True, "stiffness_scaling_exponent": 1.0,
            "stiffness_gravity_mps2": round(9.81 * SCOOP_STIFFNESS[gravity], 9),
            "natural_frequency_hz": 3.5,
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
                        f"{100 * SCOOP_STIFFNESS[gravity]:.3g} % arm stiffness and the "
                        "gravity-scaled "
                        f"disturbances; {size} size: {s.note}."),
        "reference": SCOOP_REFERENCE[gravity],
        "dem": dem,
        "twin": twin,
    }


CAVITY_PACKING = 0.58
"""Packing of a full scoop (the bed's, dem.beds.PACKING_TABLE_4_5), for the fill fraction."""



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
        state = self.run.sim.state
        position, quaternion, _, _ = self.run.coupler.frames()
        self.time_s.append(float(time_s))
        self.in_scoop.append(in_box(state.position_m, position[self._mesh],
                                    quaternion[self._mesh], self._box))
        self.status.append(state.status.copy())
        self.position_m.append(state.position_m.copy())


def in_box(position_m: np.ndarray, frame_position_m: np.ndarray, frame_quaternion_wxyz,
           box: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """bool[N]: which of the points `position_m` [N,3] lie in the box (min_m, max_m) of a frame
    at `frame_position_m` [3] turned by `frame_quaternion_wxyz` [4] (all world frame, m)."""
    return MeshFrame.from_pose(frame_position_m, frame_quaternion_wxyz).in_box(position_m, *box)


class RecordedSnapshots:
    """The :class:`Snapshots` of a finished ``twin run`` directory of a scoop chain, rebuilt from
    its ``particles.npz`` (``twin.particle_frames`` evenly spaced frames) and the scoop pose of
    ``timeseries.npz`` (joint angles every ``record_every`` MuJoCo steps, interpolated linearly
    to each frame's time and put through the MJCF kinematics), so a long run can be resumed
    from its checkpoints and still give :func:`chain_figures`."""

    def __init__(self, run_dir: str | Path):
        import json

        import mujoco

        run_dir = Path(run_dir)
        scenario = json.loads((run_dir / "resolved.json").read_text())["twin"]
        volume = scenario["volumes"][scenario["collection_volume"]]
        body = next(b["body"] for b in scenario["coupling"]["bodies"]
                    if b["mesh"] == volume["mesh"] and not b.get("site"))
        model = mujoco.MjModel.from_xml_path(str(SCENARIO_DIR.parent
                                                 / scenario["model"]["file"]))
        data = mujoco.MjData(model)
        series = np.load(run_dir / "timeseries.npz")
        particles = np.load(run_dir / "particles.npz")
        box = (np.array(volume["min_m"]), np.array(volume["max_m"]))
        self.time_s = particles["t_s"].tolist()
        self.status = list(particles["status"])
        self.position_m = list(particles["position_m"])
        self.in_scoop = []
        qpos = series["joint_qpos"]
        for time_s, position in zip(self.time_s, self.position_m):
            data.qpos[:] = [np.interp(time_s, series["time_s"], qpos[:, j])
                            for j in range(model.nq)]
            mujoco.mj_kinematics(model, data)
            b = model.body(body).id
            self.in_scoop.append(in_box(position, data.xpos[b], data.xquat[b], box))


def cavity_capacity(radius_m: float) -> float:
    """Grains a full scoop cavity holds: cavity box volume × packing / grain volume."""
    size = np.subtract(SCOOP_CAVITY_MAX_M, SCOOP_CAVITY_MIN_M)
    size[2] -= 0.0015  # the heap allowance above the rim is not capacity
    return float(np.prod(size) * CAVITY_PACKING / (4.0 / 3.0 * math.pi * radius_m**3))


def chain_figures(snaps: Snapshots, phases: dict[str, list[float]]) -> dict:
    """Sample, loss per phase and total (%), and the per-class accounting at each phase boundary.

    Args:
        snaps: the per-particle snapshots of the run.
        phases: phase name -> [start_s, end_s] (results["phases"]).
    """
    from dem.status import IN_FLIGHT, OUT_OF_DOMAIN

    times = np.array(snaps.time_s)
    in_scoop = np.array(snaps.in_scoop)            # [T, N]
    flying = np.array(snaps.status) == IN_FLIGHT
    out = np.array(snaps.status) == OUT_OF_DOMAIN
    final = snaps.position_m[-1]
    n = in_scoop.shape[1]

    def at(t):  # last snapshot at or before t
        return max(0, int(np.searchsorted(times, t + 1e-9)) - 1)

    k_sample = at(phases["scooping"][1])
    sample = in_scoop[k_sample]
    n_sample = int(sample.sum())
    seen = np.where(in_scoop, np.arange(len(times))[:, None], -1).max(axis=0)
    last_in_s = times[np.maximum(seen, 0)]
    deposit = phases["deposit"]
    in_chamber = ((final[:, 0] >= CHAMBER_X_M[0]) & (final[:, 0] <= CHAMBER_X_M[1])
                  & (final[:, 1] >= CHAMBER_Y_M[0]) & (final[:, 1] <= CHAMBER_Y_M[1])
                  & (final[:, 2] <= WALL_TOP_Z_M))
    delivered = sample & ~in_scoop[-1] & (last_in_s >= deposit[0]) & in_chamber & ~out[-1]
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


def run_dir_figures(run_dir: str | Path) -> dict:
    """:func:`chain_figures` and collection of a finished ``twin run`` of a scoop chain."""
    import json

    run_dir = Path(run_dir)
    phases = json.loads((run_dir / "results.json").read_text())["phases"]
    figures = chain_figures(RecordedSnapshots(run_dir), phases)
    radius = float(np.load(run_dir / "particles.npz")["radius_m"].max())
    figures["collection_pct"] = round(100.0 * figures["sample_particles"]
                                      / cavity_capacity(radius), 4)
    return figures


def with_bed_seed(raw: dict, seed: int) -> dict:
    """The scenario mapping `raw` with its bed's insertion seed set to `seed` (the seed of a
    study run: the bed packing is what differs between runs)."""
    particles = raw["dem"]["particles"]
    return {**raw, "dem": {**raw["dem"], "particles": {
        **particles, "bed": {**particles["bed"], "seed": int(seed)}}}}


def run_scoop_chain(raw: dict, seed: int = 0, out_dir: str | Path | None = None) -> dict:
    """Run a scoop-chain scenario mapping with the bed seeded by `seed`; the runner's results
    plus :func:`chain_figures`."""
    from twin.twin_config import TwinConfig
    from twin.twin_run import TwinRun

    raw = with_bed_seed(raw, seed)
    config = load(TwinConfig, raw["twin"], "twin")
    run = TwinRun(config, raw["dem"], seed=seed)
    snaps = Snapshots(run)
    results = run.run(out_dir, snaps)
    figures = chain_figures(snaps, results["phases"])
    radius = float(run.sim.state.radius_m.max())
    figures["collection_pct"] = round(100.0 * figures["sample_particles"]
                                      / cavity_capacity(radius), 4)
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
    """Run ci study `name` from its library file with ``--set``-style `overrides`; `seed` is the
    bed's insertion seed (the run's own seed changes nothing else in the chain)."""
    from twin.scenario import load_raw

    return run_scoop_chain(load_raw(SCENARIO_DIR / CI_STUDIES[name], overrides), seed, out_dir)


def regression_figures(results: dict) -> dict[str, float]:
    """The figures ``twin regress`` guards: total and per-phase loss, delivered and retained
    shares of the sample, collection (all %) and the sample's grain count."""
    figures = {"total_loss_pct": results["total_loss_pct"],
               "delivered_pct": results["delivered_pct"],
               "retained_pct": results["retained_pct"],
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
