"""Dual-Rasp collection and retention studies of the dissertation (§4.3.2, tables 4.30–4.36).

Every study is a ``kind: twin`` scenario on the Dual-Rasp arm model (cutters, ellipsoidal guide
and collection cup coupled to the DEM) at one of three sizes, generated here from one template
(:func:`collection_scenario`, ``python -m twin.collection_studies``):

* **collection** (figures 4.42, 4.46): guide + cup without retention features at 1 g / 10000 RPM
  and at Enceladus gravity (0.113 m/s²) / 2000 RPM;
* **retention** (figures 4.47–4.55): the cup without features and with concepts 1–4
  (labyrinth 1–3, grid) at 0.113 m/s² / 2000 RPM;
* **free flow** (figures 4.39–4.45): cutters only (no guide, no cup), the §4.3.1.2 metrics of
  the thrown grains and the share of the flow the guide's patch covers;
* **speed** (table 4.36): YSZ and alumina (their measured particle–tool COR and friction, table
  4.32) at 1 g with the grid cup of the tested prototype (figure 4.57), 10000 and 6000 RPM.

Sizes (:data:`SIZES`): ``ci`` (under a minute on 2 cores), ``study`` (under an hour), ``full``
(table 4.31: 187,500 grains of 1 mm in a 75 × 75 × 30 mm bed, E = 0.1 GPa, the 10 mm plunge).
The smaller sizes coarse grain to 1.2 mm (resolution Γ = 3 mm tooth / 1.2 mm = 2.5, the lowest
eq. 4.22 allows), shrink the bed to the cutters' footprint, replace the 5 s plunge by a fast
approach that puts the teeth a few grains deep into the bed (a run-time shortcut, not in the
dissertation), and soften the grains in proportion to the square of the cutter speed,
E = 0.1 GPa × (RPM / 10000)²: the Hertz overlap of a grain struck by a tooth,
δ/R ∝ (v²/E)^0.4, then equals that of the measured E at 10000 RPM (about 11 % at the 6.8 m/s
tooth tip), and the time step grows as 1/RPM (the tooth turns the same angle per step).

The cup interior is the cavity of ``dem.geometry.collection_cup`` (semi-ellipse, table 4.34).
Measured per grain (:class:`GrainTracker`, every :data:`TRACK_EVERY` MuJoCo steps):

* *in the cup*: centre inside the cup cavity; *retained*: in the cup with a kinetic energy in
  the cup's frame (translation and spin) below what lifts it to the lowest point of the inlet
  rim against the run's gravity, ½ v² + ⅕ r² ω² < |g| Δh (``twin.cup_retention``, the rule of
  ``twin run``'s collected mass too): a lower bound of what the cup keeps;
* *collected*: retained at the end; *collection* = collected / mobilised %, mobilised = thrown:
  the centre rose more than a diameter above the initial bed top at some MuJoCo step (table
  4.36 relates the collected mass to the material the cutters remove; ``TwinRun.thrown``, the
  rule of ``twin run``'s mobilised mass too: a grain the cutters stir in the bed, which moves
  more than a diameter without rising, is not thrown); the grains in the cup but not retained
  are *in transit* and count with the in-flight grains;
* *entered*: inside the cavity at any tracked instant; *retention* = collected-and-entered /
  entered %; *held* = in-the-cup-and-entered / entered % (the former retention, a count of the
  grains passing through as well). The cutters stop (``spin_s``) before the end
  (``duration_s``): at 1 g the flow has landed by then; at 1 % g the flow lasts seconds. At the
  ci ends nearly every grain in the cup is still in transit (bed seeds 0-2, the bed in its
  tray: 1 g retains 1 / 0 / 1 of 18 / 13 / 16, 1 % g none of 39 / 49 / 54), so the ci
  collection is a lower bound of what the cup keeps (docs/dual_rasp_studies.md);
* *entries* (``cup_entries`` of the figures): each entered grain's first instant inside and its
  velocity (cup axes) and speed relative to the cup then, and whether it is collected, so a
  cup's retention can be read by when, how fast and from where its grains came;
* accounting at the end: every grain is exactly one of collected, in flight (mobilised, no
  contact, not in the cup; or in transit in the cup), lost (left the domain, or mobilised and
  resting outside the cup) or in bed (never mobilised; a loose 1 % g bed has contact-free grains
  too); ``classified_once`` counts the grains in exactly one class (must equal the total).

Free flow (:func:`free_flow_figures`): each mobilised grain counts once, in flight as it first
leaves the control shell of :data:`CROSSING_RADIUS_M` around the rasp focus (the tooth-tip gap,
``rasp_focus_site``), with its velocity there (flux weighted: a grain hovering near the cutters
counts as often as one of the fast stream, once; :class:`ShellCrossings`). Their speed, elevation
and azimuth (``dem.metrics``, forward = −x, from the cutters towards the guide) give the §4.3.1.2
statistics and filling bands. The guide's share (:func:`guide_shares`) casts each grain's
velocity as a straight ray from its crossing point at the guide mesh (its sampling pose):
*intercepted* (hits the guide), *near the inlet* (hits it closer to the cup inlet than to the
focus), and the plane shares of figures 4.40/4.41/4.44/4.45: the share of the elevation angles
inside the elevation span the guide subtends from the focus in the symmetry plane, of the
azimuth angles inside its azimuth span at the median elevation of the grains inside that span,
each also for the part of the guide nearer the inlet than the focus.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dem.beds import BedConfig
from dem.errors import InputError
from dem.schema import load
from twin.checkpoint import CHECKPOINT_FILE, Checkpointer, Interrupted
from twin.cup_retention import CupCavity, cavity_of, cup_contents
from twin.studies import SCENARIO_DIR, wall_plate, with_bed_seed

GRAVITIES = {"1g": 9.81, "0p01g": 0.113}
"""Gravity label -> |g| (m/s²): Earth and Enceladus (table 4.30)."""

PARTICLE_MATERIALS = {"ysz": (0.6424, 0.154), "alumina": (0.6137, 0.2226)}
"""Particle–tool (Al 6061-T6) restitution and static friction (tables 4.29, 4.32)."""

RETENTIONS = ("none", "grid", "labyrinth1", "labyrinth2", "labyrinth3")
"""Cup variants: no feature and concepts 1–4 (§4.3.2); each has its scene in the arm model."""

RETENTION_GAIN_PCT = {"labyrinth1": (60.0, 60.0), "labyrinth2": (60.0, 65.0),
                      "labyrinth3": (60.0, 65.0), "grid": (130.0, 130.0)}
"""Dissertation's retention gain over the plain cup, % (§4.3.2: "about 60 %", "60-65 %",
"130 %")."""

TEETH_LOWEST_Z_M = -1.1262
"""World height of the lowest tooth tip of the arm's home pose at zero plunge (MJCF)."""
BED_CENTRE_XY_M = (1.692, 0.0)
"""Bed centre under the cutters' free ends, which cut first (the cutters span x 1.686–1.718 m,
y ±13.4 mm at home; inclined 30°, the lowest 6 mm of axis length reach 3 mm into the bed)."""

CUP = CupCavity()
"""Cavity of the collection cup of table 4.34 (dem.geometry.collection_cup defaults)."""

TRACK_EVERY = 10
"""MuJoCo steps (2 ms) between two cup-membership checks of :class:`CupTracker`."""

APPROACH_SPEED_MPS = 0.1
"""Plunge speed of the fast approach (run-time shortcut of the ci and study sizes)."""
PLUNGE_SPEED_MPS = 0.002
"""Table 4.30: plunge at 2 mm/s, 10 mm."""


@dataclass(frozen=True)
class CollectionSize:
    """Size parameters of a Dual-Rasp study (module docstring)."""

    radius_m: float
    bed_length_m: float
    bed_width_m: float
    bed_depth_m: float
    clearance_m: float
    approach_m: float
    soften: bool
    dt_10000rpm_s: float
    spin_s: dict
    duration_s: dict
    element_size_m: float
    note: str


SIZES = {
    "ci": CollectionSize(
        radius_m=0.0006, bed_length_m=0.030, bed_width_m=0.032, bed_depth_m=0.005,
        clearance_m=0.0015, approach_m=0.0045, soften=True, dt_10000rpm_s=2.5e-6,
        # 1 g: 0.18 s after the stop the flow has landed (seed 0: 11 of 114 thrown grains still
        # in flight at 0.30 s, 57 at the former 0.18 s end); at 1 % g it lasts seconds (the
        # 0.55 s end is a snapshot of a flow mostly in suspension)
        spin_s={"1g": 0.12, "0p01g": 0.25}, duration_s={"1g": 0.30, "0p01g": 0.55},
        element_size_m=0.004,
        note="1.2 mm grains (Γ = 2.5), E = 0.1 GPa × (RPM/10000)², a 30 × 32 × 5 mm bed, "
             "teeth 3 mm deep by a fast approach; 4 mm guide and cup elements"),
    "study": CollectionSize(
        radius_m=0.0005, bed_length_m=0.050, bed_width_m=0.045, bed_depth_m=0.008,
        clearance_m=0.0015, approach_m=0.0055, soften=True, dt_10000rpm_s=2.0e-6,
        spin_s={"1g": 0.5, "0p01g": 1.0}, duration_s={"1g": 0.7, "0p01g": 2.0},
        element_size_m=0.002,
        note="1 mm grains (table 4.31, Γ = 3), E = 0.1 GPa × (RPM/10000)², a 50 × 45 × 8 mm "
             "bed, teeth 4 mm deep by a fast approach; 2 mm guide and cup elements"),
    "full": CollectionSize(
        radius_m=0.0005, bed_length_m=0.075, bed_width_m=0.075, bed_depth_m=0.030,
        clearance_m=0.003, approach_m=0.003, soften=False, dt_10000rpm_s=2.0e-6,
        spin_s={"1g": 5.1, "0p01g": 5.1}, duration_s={"1g": 5.6, "0p01g": 7.0},
        element_size_m=0.001,
        note="table 4.31: 187,500 grains of 1 mm in 75 × 75 × 30 mm, E = 0.1 GPa; table 4.30: "
             "the 10 mm plunge at 2 mm/s from the bed surface; 1 mm elements (tables 4.30-4.34)"),
}


def youngs_modulus_Pa(size: CollectionSize, speed_rpm: float) -> float:
    """Particle E: table 4.31's 0.1 GPa, softened as (RPM/10000)² at the smaller sizes."""
    return float(f"{1.0e8 * ((speed_rpm / 10000.0) ** 2 if size.soften else 1.0):.12g}")


def dem_dt_s(size: CollectionSize, speed_rpm: float) -> float:
    """DEM step: the 10000 RPM step, times 10000/RPM where E is softened (same tooth angle)."""
    return float(f"{size.dt_10000rpm_s * (10000.0 / speed_rpm if size.soften else 1.0):.12g}")


def file_name(study: str, size: str, **case) -> str:
    """Library file of a study case, e.g. ``dual_rasp_retention_grid_ci.yaml``."""
    label = {"collection": "{gravity}_{rpm}rpm", "retention": "{retention}",
             "free_flow": "{gravity}_{rpm}rpm", "speed": "{material}_{rpm}rpm"}[study]
    return f"dual_rasp_{study}_{label.format(**case)}_{size}.yaml"


def bed_tray(bed: dict) -> list[dict]:
    """The tray that holds a ``particles: bed:`` block: four 2 mm wall plates
    (:func:`twin.studies.wall_plate`) whose inner faces are the side walls of the box the bed
    settles in (``dem.beds.BedConfig.box_m``), so the settled bed starts against them as it came
    to rest, their tops flush with the bed's nominal top (``height_m``), so they do not stand in
    the flow the cutters throw up. Without them the loose bed spreads over the terrain as the
    cutters shake it (ci, seed 0: 2338 of the 2387 grains never thrown outside the footprint at
    the 0.55 s end at 1 % g, 2317 of 2898 at the 0.30 s end at 1 g; docs/dual_rasp_studies.md).
    Measured at the deepest plunge: the cutters' swept cylinders (6.5 mm tip radius) stay 2.5 /
    8.5 / 20 mm (ci / study / full) inside the inner faces below the tops and pass 5.3 mm (ci)
    over them; the guide passes 9.6 / 7.2 / 3.1 mm over them. The settled ci beds touch the
    box walls with at most 0.3 µm overlap (bed seeds 0-2, both gravities)."""
    xmin, xmax, ymin, ymax, floor_z = (float(v) for v in BedConfig(**bed).box_m)
    top_z = floor_z + bed["height_m"]
    half = 0.001  # the plates are 2 mm thick, centred on at_m
    return [wall_plate("tray_x_min", "x", xmin - half, (ymin, ymax), floor_z, top_z),
            wall_plate("tray_x_max", "x", xmax + half, (ymin, ymax), floor_z, top_z),
            wall_plate("tray_y_min", "y", ymin - half, (xmin, xmax), floor_z, top_z),
            wall_plate("tray_y_max", "y", ymax + half, (xmin, xmax), floor_z, top_z)]


def collection_scenario(size: str, gravity: str, speed_rpm: int, retention: str | None = "none",
                        material: str = "ysz", name: str = "", reference: str = "") -> dict:
    """The complete ``kind: twin`` scenario of one case (``retention=None``: cutters only).

    Args:
        size: key of :data:`SIZES`.
        gravity: key of :data:`GRAVITIES`.
        speed_rpm: cutter speed (table 4.30: 10000 at 1 g, 2000 at Enceladus).
        retention: cup variant of :data:`RETENTIONS`, or None for the free flow (no guide, cup).
        material: key of :data:`PARTICLE_MATERIALS`.
    """
    s = SIZES[size]
    g = GRAVITIES[gravity]
    e_pt, mu_pt = PARTICLE_MATERIALS[material]
    # nominal bed top clearance_m below the teeth at zero plunge (a loosely settled bed stands
    # higher); the approach then puts them approach_m - clearance_m deep
    floor_z = TEETH_LOWEST_Z_M - s.clearance_m - s.bed_depth_m
    settle_scale = math.sqrt(9.81 / g)  # pouring and settling times grow as 1/sqrt(g)
    spin_s, duration_s = s.spin_s[gravity], s.duration_s[gravity]
    approach_s = s.approach_m / APPROACH_SPEED_MPS
    plunge_m = round(min(0.010, PLUNGE_SPEED_MPS * (spin_s - approach_s)), 6)
    dem = {
        "gravity_mps2": [0.0, 0.0, -g],
        "dt_s": dem_dt_s(s, speed_rpm),
        "restitution_mode": "exact",
        # a solver stop, not physics: the stream leaves the teeth at 9-14 m/s (free flow, ci) and
        # meets the guide nearly head on, a Hertz peak overlap of 0.21 R at 14 m/s for the
        # measured E at 10000 RPM (δ/R ∝ (v²/E)^0.4: 0.118 R at the 6.8 m/s tooth tip), close to
        # the 0.25 default (the 1 g ci run, seed 0, stopped at 0.253); 0.4 as the scoop chain
        "blowup_overlap_ratio": 0.4,
        "materials": {
            material: {"youngs_modulus_Pa": youngs_modulus_Pa(s, speed_rpm),
                       "poisson_ratio": 0.35, "density_kgm3": 3000.0},            # table 4.31
            "al6061": {"youngs_modulus_Pa": 6.89e10, "poisson_ratio": 0.33,
                       "density_kgm3": 2700.0}},                                   # table 4.30
        "pairs": [                                                                 # table 4.32
            {"materials": [material, material], "restitution": 0.5, "static_friction": 0.5,
             "rolling_friction": 0.005},
            {"materials": [material, "al6061"], "restitution": e_pt,
             "static_friction": mu_pt, "rolling_friction": 0.005}],
        "particles": {"bed": {
            "length_m": s.bed_length_m, "width_m": s.bed_width_m, "height_m": s.bed_depth_m,
            "radius_m": s.radius_m, "material": material, "wall_material": "al6061",
            "origin_m": [*BED_CENTRE_XY_M, round(floor_z, 6)], "seed": 0,
            # settled at the scenario's gravity (dem.beds); rattlers at 1 % g come to rest only
            # slowly: cut at 0.6 s or at twice the time to fall one bed depth, if longer
            "settle_speed_mps": round(0.005 / settle_scale, 6),
            "max_settle_s": round(max(min(0.6, 0.3 * settle_scale),
                                      2.0 * math.sqrt(2.0 * s.bed_depth_m / g)), 3)}},
        # the terrain under the bed and the tray that holds it (bed_tray)
        "walls": [{"type": "plane", "name": "terrain", "point_m": [0.0, 0.0, round(floor_z, 6)],
                   "normal": [0.0, 0.0, 1.0], "material": "al6061"}],
        # grains leaving the box around the head are lost (frozen, still counted)
        "domain": {"min_m": [1.45, -0.12, round(floor_z - 0.005, 6)],
                   "max_m": [1.85, 0.12, -0.90]},
    }
    dem["walls"] += bed_tray(dem["particles"]["bed"])
    motions = [
        {"type": "spin", "name": "spin", "joint": "cutter_left", "counter_joint": "cutter_right",
         "speed_rpm": speed_rpm, "duration_s": spin_s, "ramp_s": 0.01, "start_s": 0.0},
    ]
    if s.approach_m > 0:
        motions.append({"type": "translate", "name": "approach", "joint": "plunge",
                        "distance_m": s.approach_m, "speed_mps": APPROACH_SPEED_MPS,
                        "ramp_s": 0.005, "start_s": 0.0})
    motions.append({"type": "translate", "name": "plunge", "joint": "plunge",
                    "distance_m": plunge_m, "speed_mps": PLUNGE_SPEED_MPS, "ramp_s": 0.01,
                    **({} if s.approach_m > 0 else {"start_s": 0.0})})
    bodies = [{"mesh": f"cutter_{side}", "body": f"cutter_{side}_link",
               "site": f"cutter_{side}_mesh_site", "part": "dual_rasp_cutter",
               "material": "al6061"} for side in ("left", "right")]
    scene = "models/dual_rasp_arm/scene.xml"
    volumes = {}
    if retention is not None:
        if retention != "none":
            scene = f"models/dual_rasp_arm/scene_{retention}.xml"
        bodies += [
            {"mesh": "guide", "body": "guide_link", "site": "guide_mesh_site",
             "part": "ellipsoidal_guide", "params": {"element_size_m": s.element_size_m},
             "material": "al6061"},
            {"mesh": "cup", "body": "cup_link", "site": "cup_mesh_site",
             "part": "collection_cup",
             "params": {"retention": retention, "element_size_m": s.element_size_m},
             "material": "al6061"}]
        t, half, _ = CUP.semi_axes_m()
        volumes = {"cup": {"mesh": "cup", "min_m": [-half, t, t],
                           "max_m": [half, CUP.length_m - t, CUP.height_m]}}
    twin = {
        "model": {"file": scene, "keyframe": "home"},
        "duration_s": duration_s,
        "motions": motions,
        "hold_joints": ["shoulder_yaw_joint", "shoulder_pitch_joint", "guide_crank_joint",
                        "door_joint"],
        "coupling": {"servo_frequency_hz": 200.0, "record_every": 10, "bodies": bodies},
        "volumes": volumes,
        **({"collection_volume": "cup"} if volumes else {}),
        "particle_frames": 40,
    }
    return {"kind": "twin", "name": name, "description": "", "reference": reference,
            "dem": dem, "twin": twin}


def _gravity(study: str, case: dict) -> str:
    """Gravity label of a case of `study` (speed: 1 g, table 4.36; retention: Enceladus)."""
    return case.get("gravity", "1g" if study == "speed" else "0p01g")


def _case(study: str, size: str, **case) -> dict:
    """One library scenario of `study` with its name, description and reference."""
    s = SIZES[size]
    name = Path(file_name(study, size, **case)).stem
    gravity = _gravity(study, case)
    rpm = case.get("rpm", 2000)
    what = {
        "collection": ("Dual-Rasp collection with the ellipsoidal guide and the plain cup",
                       "§4.3.2, figures 4.42 (1 g) / 4.46 (1 % g), tables 4.30-4.34"),
        "retention": (f"Dual-Rasp collection into the cup with retention {case.get('retention')}",
                      "§4.3.2, figures 4.47-4.55: retention gain over the plain cup about "
                      "+60 % (concept 1), +60-65 % (2, 3), +130 % (grid)"),
        "free_flow": ("Dual-Rasp free flow (cutters only, no guide or cup)",
                      "§4.3.2, figures 4.39-4.41 (1 g) / 4.43-4.45 (1 % g): guide intercepts up "
                      "to 37 % in elevation, 50 % in azimuth, 25-35 % near the cup inlet"),
        "speed": (f"Dual-Rasp collection of loose {case.get('material')} spheres into the grid "
                  "cup at 1 g", "§4.3.2, table 4.36: YSZ collection 1-4 %, better at lower "
                  "speed"),
    }[study]
    retention = case.get("retention", "grid" if study == "speed" else "none")
    raw = collection_scenario(size, gravity, rpm, None if study == "free_flow" else retention,
                              case.get("material", "ysz"), name, what[1])
    raw["description"] = (f"{what[0]} at {GRAVITIES[gravity]} m/s^2 and {rpm} RPM; {size} "
                          f"size: {s.note}. Generated by twin/collection_studies.py.")
    return raw


CASES = {
    "collection": [{"gravity": "1g", "rpm": 10000}, {"gravity": "0p01g", "rpm": 2000}],
    "retention": [{"retention": r} for r in RETENTIONS],
    "free_flow": [{"gravity": "1g", "rpm": 10000}, {"gravity": "0p01g", "rpm": 2000}],
    "speed": [{"material": m, "rpm": rpm} for m in PARTICLE_MATERIALS for rpm in (10000, 6000)],
}
"""Cases of every study. ``retention_none`` and ``collection_0p01g_2000rpm`` are the same run,
kept under both names so each study is complete on its own (:func:`report` runs it once)."""

GENERATED = {file_name(study, size, **case): (study, size, case)
             for study, cases in CASES.items() for case in cases for size in SIZES}
"""Library files written by :func:`write_scenarios` -> (study, size, case)."""


STEADY_END_S = {("ci", "1g"): 0.8, ("ci", "0p01g"): 5.0, ("study", "1g"): 1.0,
                ("study", "0p01g"): 6.0}
"""(size, gravity) -> end (s) of the cases run on until the cup is steady. ci (bed in its tray,
seeds 0-2, unfrozen runs to 0.8 s and 8 s): the count in the cup is final from 0.38-0.42 s at
1 g and 3.3-4.3 s at 1 % g, the retained set from 0.63-0.75 s and 5.9-7.7 s: at 1 % g the grains
in the cup roll for seconds before the rule retains them, so the 1 % g case ends once its count
is final and its contents bound what the cup keeps from above; docs/dual_rasp_studies.md.
Study, 1 % g: the cutters stop at 1.0 s instead of 0.25 s at the same speed and gravity (the
same flight times), so the ci count's 3.1-4.1 s after the stop become 4.1-5.1 s, and 6.0 s
leaves the 0.5 s without an entry or exit the steadiness check asks for, plus 0.4 s. Study, 1 g:
the cutters stop at 0.50 s; run on from the 0.70 s study end (seed 0) the count in the cup is 85
from 0.63 s and every one of them retained from 0.894 s, so 1.0 s leaves 0.1 s unchanged, the
window of the 1 g ci check."""

STEADY_CASES = ([("collection", "ci", case) for case in CASES["collection"]]
                + [("retention", "ci", {"retention": r}) for r in RETENTIONS]
                + [("collection", "study", CASES["collection"][0])]
                + [("retention", "study", {"retention": r}) for r in RETENTIONS])
"""(study, size, case) run on as steady cases: the ci collections (Earth vs Enceladus), the five
ci retention cups (the retention gains, defined only at a steady cup), the study-size 1 g
collection and the five study-size cups at 1 % g (their convergence, and Earth vs Enceladus at
study size)."""

STEADY_FREEZE = {"tool_distance_m": 0.002, "interval_s": 0.001,
                 "awake_meshes": ["cutter_left", "cutter_right", "guide", "cup"]}
"""The ``dem.freeze`` settings of the steady cases besides their start (the end of the case
they continue), speed (the bed's settle speed) and settled height (the tray's top): no grain
freezes within 2 mm of a tool's box (the coupled meshes, still or not: frozen grains touch no
mesh, so a tool resting on the bed would not feel it), the frozen set is updated every 1 ms
(5 MuJoCo steps). Measured against unfrozen runs: docs/dual_rasp_studies.md."""


def steady_file_name(file: str) -> str:
    """Library file of the steady case that continues library file `file`."""
    size = GENERATED[file][1]
    return file.replace(f"_{size}.", f"_{size}_steady.")


def steady_scenario(file: str) -> dict:
    """Library case `file` run on to :data:`STEADY_END_S`, its resting grains frozen from its
    end (``dem.freeze``): identical to `file` up to its end (the freezing is inert before
    ``start_s``), so it continues a run of `file` (:func:`run_case`) and its cup history gives
    `file`'s figures at that end too."""
    study, size, case = GENERATED[file]
    end_s = STEADY_END_S[size, _gravity(study, case)]
    raw = scenario(file)
    start_s = raw["twin"]["duration_s"]
    raw["name"] = Path(steady_file_name(file)).stem
    raw["description"] += (f" Run on from the {size} end ({start_s} s) to {end_s} s, until the "
                           f"cup is steady, with the grains at rest frozen from the {size} end "
                           "(dem.freeze: below the bed's settle speed, or below the tray's top "
                           f"since the {size} end; none near a tool).")
    bed = raw["dem"]["particles"]["bed"]
    # below the tray's top (the bed's nominal top) the bed's own settling does not reach the
    # cup: at 1 % g the bed left by the cut flows on at ~sqrt(g d) for seconds (ci, seed 0,
    # speed rule alone: 1644 of its grains active, 578 without contact, 71 below the settle
    # speed at 1.05 s, none frozen)
    raw["dem"]["freeze"] = {"enabled": True, "start_s": start_s,
                            "speed_mps": bed["settle_speed_mps"], **STEADY_FREEZE,
                            "settled_below_z_m": round(bed["origin_m"][2] + bed["height_m"], 6)}
    raw["twin"]["duration_s"] = end_s
    return raw


STEADY = {steady_file_name(file_name(study, size, **case)): file_name(study, size, **case)
          for study, size, case in STEADY_CASES}
"""Library files of the steady cases -> the library file each continues."""


def scenario(file: str) -> dict:
    """The generated scenario mapping of library file `file`."""
    if file in STEADY:
        return steady_scenario(STEADY[file])
    study, size, case = GENERATED[file]
    return _case(study, size, **case)


# ------------------------------------------------------------------------------------ running


class GrainTracker:
    """Wraps ``Coupler.step`` of a ``TwinRun`` to update, every :data:`TRACK_EVERY` MuJoCo
    steps, each grain's highest centre (``TwinRun.track_heights``) and, with a cup, which
    grains are inside its cavity (``inside`` now, ``entered`` at any check) and which of those
    cannot leave it (``retained`` now, ``twin.cup_retention.cup_contents``); for each entered
    grain, the instant of the first check that found it inside (``entry_time_s``, s) and its
    velocity relative to the cup then, on the cup's axes (``entry_velocity_mps`` ``[n, 3]``,
    z up to the inlet; both 0 for the grains never in)."""

    def __init__(self, run):
        self.run = run
        self.cavity = cavity_of(run, "cup")
        state = run.sim.state
        self.entered = np.zeros(state.n, bool)
        self.inside = np.zeros(state.n, bool)
        self.retained = np.zeros(state.n, bool)
        self.entry_time_s = np.zeros(state.n)
        self.entry_velocity_mps = np.zeros((state.n, 3))
        self.history: list[tuple[float, int, int, int]] = []  # (t, inside, entered, retained)
        self.steps = 0  # MuJoCo steps so far
        self._step = run.coupler.step
        run.coupler.step = self.step

    def step(self) -> None:
        self._step()
        self.steps += 1
        if self.steps % TRACK_EVERY == 0:
            self.update()

    def update(self) -> None:
        """Refresh the tracked quantities from the current particle and cup poses."""
        # this runs inside Coupler.step, before TwinRun.run raises the heights of that step
        self.run.track_heights()
        if self.cavity is None:
            return
        self.inside, self.retained, velocity_mps = cup_contents(self.run, "cup", self.cavity)
        time_s = round(float(self.run.data.time), 6)
        new = self.inside & ~self.entered
        self.entry_time_s[new], self.entry_velocity_mps[new] = time_s, velocity_mps[new]
        self.entered |= self.inside
        self.history.append((time_s, int(self.inside.sum()), int(self.entered.sum()),
                             int(self.retained.sum())))

    def mobilised(self) -> np.ndarray:
        """Grains thrown: their centre rose more than a diameter above the initial bed top
        (``TwinRun.thrown``, the mobilised mass of ``twin run``)."""
        return self.run.thrown()

    def state(self) -> dict[str, np.ndarray]:
        """The tracked quantities as named arrays (stored with a checkpoint)."""
        return {"entered": self.entered, "inside": self.inside, "retained": self.retained,
                "entry_time_s": self.entry_time_s, "entry_velocity_mps": self.entry_velocity_mps,
                "history": np.array(self.history, float).reshape(-1, 4)}

    def restore(self, arrays: dict[str, np.ndarray], steps: int) -> None:
        """Return to a :meth:`state` taken after `steps` MuJoCo steps."""
        self.entered[:], self.inside, self.retained = (
            arrays["entered"], arrays["inside"].copy(), arrays["retained"].copy())
        self.entry_time_s[:], self.entry_velocity_mps[:] = (arrays["entry_time_s"],
                                                            arrays["entry_velocity_mps"])
        self.history = [(float(t), int(a), int(b), int(c)) for t, a, b, c in arrays["history"]]
        self.steps = steps


def accounting(run, tracker: GrainTracker, box_m: np.ndarray) -> dict[str, int]:
    """Every grain in exactly one class at the end (module docstring): counts per class, the
    grains in the cup (``in_cup``) of which ``in_transit`` are not retained, and the grains never
    thrown whose centre lies outside the footprint of the bed's box `box_m` (``off_footprint``,
    ``dem.beds.BedConfig.box_m``: the bed's spread past its tray, :func:`bed_tray`)."""
    from dem.status import IN_FLIGHT, OUT_OF_DOMAIN

    state = run.sim.state
    x, y = state.position_m[:, 0], state.position_m[:, 1]
    off = (x < box_m[0]) | (x > box_m[1]) | (y < box_m[2]) | (y > box_m[3])
    inside, collected = tracker.inside, tracker.retained
    transit = inside & ~collected
    moved = tracker.mobilised()
    out = (state.status == OUT_OF_DOMAIN) & ~inside
    flying = ((state.status == IN_FLIGHT) & moved & ~inside & ~out) | transit
    lost = out | (moved & ~flying & ~inside)
    in_bed = ~moved & ~inside & ~out
    classes = np.stack([collected, flying, lost, in_bed])
    return {"collected": int(collected.sum()), "in_flight": int(flying.sum()),
            "lost": int(lost.sum()), "in_bed": int(in_bed.sum()), "total": int(state.n),
            "mobilised": int(moved.sum()), "out_of_domain": int(out.sum()),
            "in_cup": int(inside.sum()), "in_transit": int(transit.sum()),
            "off_footprint": int((off & ~moved).sum()),
            "classified_once": int((classes.sum(axis=0) == 1).sum())}


def run_tracked(raw: dict, seed: int = 0, out_dir: str | Path | None = None, progress=None,
                checkpointer=None, checkpoint_dir: str | Path | None = None,
                checkpoint_every_s: float | None = None) -> tuple:
    """Run a generated scenario mapping with the bed seeded by `seed` and its tracker
    (:class:`GrainTracker`, or :class:`FlowSampler` without a cup); return ``(run, tracker,
    figures)``: the runner's results plus the study figures (collection, retention, accounting;
    free flow: flow metrics). `progress`, `checkpointer`: as ``TwinRun.run``'s.

    With `checkpoint_dir`, the run checkpoints there every `checkpoint_every_s` simulated
    seconds (``twin.checkpoint.Checkpointer``), the tracker's state with each checkpoint, and
    resumes from its last one (bit for bit); the figures then also hold the end time
    (``end_s``) and the CPU time of every leg together (``cpu_s``). A SIGINT checkpoints and
    raises :class:`CaseInterrupted`, which carries the figures of the state reached."""
    from twin.twin_config import TwinConfig
    from twin.twin_run import TwinRun

    raw = with_bed_seed(raw, seed)
    run = TwinRun(load(TwinConfig, raw["twin"], "twin"), raw["dem"], seed=seed)
    tracker = (GrainTracker if "cup" in run.coupler.mesh_names else FlowSampler)(run)

    def figures(results: dict) -> dict:
        tracker.update()
        if tracker.cavity is None:
            return {**results, **free_flow_figures(run, tracker)}
        return {**results, **cup_figures(run, tracker, raw)}

    if checkpoint_dir is None:
        return run, tracker, figures(run.run(out_dir, progress, checkpointer))
    if checkpointer is not None:
        raise ValueError("give a checkpointer or a checkpoint_dir, not both")
    with Checkpointer(checkpoint_dir, checkpoint_every_s) as disk:
        tracked = _TrackedCheckpointer(disk, tracker)
        try:
            results = run.run(out_dir, progress, tracked)
        except Interrupted as exc:
            raise CaseInterrupted(exc, figures({"end_s": float(run.data.time),
                                                "cpu_s": tracked.cpu_s()})) from exc
    return run, tracker, figures({**results, "end_s": float(run.data.time),
                                  "cpu_s": tracked.cpu_s()})


def run_case(raw: dict, seed: int = 0, out_dir: str | Path | None = None,
             then: dict | None = None, progress=None, checkpoint_dir: str | Path | None = None,
             checkpoint_every_s: float | None = None) -> dict:
    """Run a generated scenario mapping with the bed seeded by `seed`; the runner's results plus
    the study figures (:func:`run_tracked`, whose `progress`, `checkpoint_dir` and
    `checkpoint_every_s` these are).

    `then`: a scenario that continues this one (:func:`steady_scenario`: the same case with a
    later end), run on from this run's end state (``TwinRun.run``'s checkpoint protocol, in
    memory; the tracker carries its entered grains and history over); its results and figures
    are under ``"then"`` (cases with a cup). Where `then` equals this scenario up to this end
    (the steady cases: their freezing is inert before it), this is a fresh run of `then`
    (``TwinRun.run`` resumes bit for bit); not compared with one on a full case. Not with
    `checkpoint_dir`."""
    from twin.twin_config import TwinConfig
    from twin.twin_run import TwinRun

    if then is not None and checkpoint_dir is not None:
        raise ValueError("run_case: `then` runs in memory, without checkpoint_dir")
    at_end = _EndState() if then is not None else None
    run, tracker, results = run_tracked(raw, seed, out_dir, progress, at_end, checkpoint_dir,
                                        checkpoint_every_s)
    if then is not None and tracker.cavity is not None:
        then = with_bed_seed(then, seed)
        later = TwinRun(load(TwinConfig, then["twin"], "twin"), then["dem"], seed=seed)
        carried = GrainTracker(later)
        carried.restore(tracker.state(), tracker.steps)
        # the checks made while running: the last row is the end's, from the figures' update
        carried.history = tracker.history[:-1]
        continued = later.run(None, checkpointer=at_end.saved())
        carried.update()
        results["then"] = {**continued, **cup_figures(later, carried, then)}
    return results


class CaseInterrupted(Interrupted):
    """A :func:`run_tracked` run stopped by SIGINT after its checkpoint; `figures` are those of
    the state reached (resume by running it again with the same `checkpoint_dir`)."""

    def __init__(self, stopped: Interrupted, figures: dict):
        super().__init__(stopped.directory, stopped.time_s, stopped.step)
        self.figures = figures


class _TrackedCheckpointer:
    """A ``TwinRun.run`` checkpointer: `disk`'s checkpoints (a ``Checkpointer``) with the
    tracker's state (``tracker.*`` arrays) and the CPU time of the legs so far (``cpu_s``)."""

    def __init__(self, disk: Checkpointer, tracker: GrainTracker):
        self.disk, self.tracker = disk, tracker
        self._cpu_before_s = 0.0
        self._cpu_start_s = time.process_time()

    def cpu_s(self) -> float:
        """CPU time of this process and of the legs before it, s."""
        return round(self._cpu_before_s + time.process_time() - self._cpu_start_s, 1)

    def load(self):
        saved = self.disk.load()
        if saved is not None:
            if "tracker.entry_velocity_mps" not in saved.arrays or "cpu_s" not in saved.meta:
                raise InputError(str(self.disk.path), "a checkpoint without the grain tracker's "
                                 "state (written by twin run, or by a version of this "
                                 "command without entry velocities): the cup's "
                                 "entered grains cannot be resumed; start OUT afresh")
            self.tracker.restore({k[len("tracker."):]: v for k, v in saved.arrays.items()
                                  if k.startswith("tracker.")}, int(saved.meta["step"]))
            self._cpu_before_s = float(saved.meta["cpu_s"])
        return saved

    def poll(self, time_s: float, step: int, make) -> None:
        def with_tracker():
            arrays, meta = make()
            tracked = {f"tracker.{k}": v for k, v in self.tracker.state().items()}
            return {**arrays, **tracked}, {**meta, "cpu_s": self.cpu_s()}

        self.disk.poll(time_s, step, with_tracker)


def cup_figures(run, tracker: GrainTracker, raw: dict) -> dict:
    """The collection figures of a run with a cup at its end (:func:`run_case`)."""
    counts = accounting(run, tracker, BedConfig(**raw["dem"]["particles"]["bed"]).box_m)
    entered = int(tracker.entered.sum())
    kept = int((tracker.entered & tracker.retained).sum())
    held = int((tracker.entered & tracker.inside).sum())
    return {
        "accounting": counts,
        "entered_particles": entered,
        "collection_pct": round(100.0 * counts["collected"] / max(counts["mobilised"], 1), 4),
        "entered_pct": round(100.0 * entered / max(counts["mobilised"], 1), 4),
        "retained_pct": round(100.0 * kept / max(entered, 1), 4),
        "held_pct": round(100.0 * held / max(entered, 1), 4),
        "cup_history": tracker.history,
        "cup_entries": cup_entries(tracker),
    }


def cup_entries(tracker: GrainTracker) -> dict[str, list]:
    """Each entered grain, in order of entry: its index (``grain``), the instant of its first
    check inside the cup (``time_s``), its velocity relative to the cup then on the cup's axes
    (``velocity_mps``, [x, y, z], z up to the inlet: ``twin.cup_retention.CupCavity``) and
    speed (``speed_mps``), and whether it is collected at the end (``retained``): what the
    retention of a cup depends on, by entry time, speed and direction."""
    grain = np.flatnonzero(tracker.entered)
    grain = grain[np.argsort(tracker.entry_time_s[grain], kind="stable")]
    velocity_mps = tracker.entry_velocity_mps[grain]
    return {"grain": grain.tolist(), "time_s": tracker.entry_time_s[grain].tolist(),
            "velocity_mps": np.round(velocity_mps, 6).tolist(),
            "speed_mps": np.round(np.linalg.norm(velocity_mps, axis=1), 6).tolist(),
            "retained": tracker.retained[grain].tolist()}


class _EndState:
    """A ``TwinRun.run`` checkpointer that keeps the run's state at its end, in memory: it saves
    nothing while the run goes, then :meth:`saved` makes the checkpoint of the last step and
    returns a checkpointer that resumes a run from it."""

    def __init__(self, saved=None):
        self._saved = saved
        self._make = None

    def load(self):
        return self._saved

    def poll(self, time_s: float, step: int, make) -> None:
        self._make, self._meta = make, {"time_s": time_s, "step": step}

    def saved(self) -> "_EndState":
        from twin.checkpoint import Saved

        return _EndState(Saved(self._make()[0], dict(self._meta)))


# ---------------------------------------------------------------------------- free flow


CROSSING_RADIUS_M = 0.020
"""Radius of the control shell around the rasp focus whose crossings sample the free flow:
past the teeth (6.5 mm tip radius), before the guide's nearest point (30 mm)."""


class ShellCrossings:
    """Each grain's first outward crossing of a sphere around a moving focus (§4.3.1.2 control
    volume, flux weighted): a grain that leaves through the shell counts once, with its velocity
    and its position on the shell at the crossing, however long it stays near the shell.

    Checks are discrete: a grain crosses between two checks where its distance from the focus
    goes from below `radius_m` to at least `radius_m`; the crossing point is its current
    position moved back along its (straight, ballistic) velocity onto the sphere.
    """

    def __init__(self, n: int, radius_m: float = CROSSING_RADIUS_M):
        self.radius_m = radius_m
        self.counted = np.zeros(n, bool)
        self.point_m = np.zeros((n, 3))
        self.velocity_mps = np.zeros((n, 3))
        self._distance_m: np.ndarray | None = None

    def update(self, position_m: np.ndarray, velocity_mps: np.ndarray, focus_m: np.ndarray,
               eligible: np.ndarray) -> None:
        """Record the grains that crossed since the last check and are `eligible` now.

        Args: position_m, velocity_mps [n, 3]; focus_m [3]; eligible [n] bool.
        """
        offset = position_m - focus_m
        distance = np.linalg.norm(offset, axis=1)
        if self._distance_m is not None:
            new = ((~self.counted) & eligible & (self._distance_m < self.radius_m)
                   & (distance >= self.radius_m))
            d, v = offset[new], velocity_mps[new]
            # |d - v s| = R: the smaller root s >= 0 (time back to the shell); a grain whose
            # straight path does not meet the sphere is put radially onto it
            vv, dv = np.einsum("ij,ij->i", v, v), np.einsum("ij,ij->i", d, v)
            disc = dv**2 - vv * (np.einsum("ij,ij->i", d, d) - self.radius_m**2)
            with np.errstate(divide="ignore", invalid="ignore"):
                back = (dv - np.sqrt(np.maximum(disc, 0.0))) / vv
            straight = (disc >= 0.0) & (vv > 0.0) & (back >= 0.0)
            radial = focus_m + d * (self.radius_m / distance[new])[:, None]
            self.point_m[new] = np.where(straight[:, None],
                                         focus_m + d - v * np.where(straight, back, 0.0)[:, None],
                                         radial)
            self.velocity_mps[new] = v
            self.counted |= new
        self._distance_m = distance


class FlowSampler(GrainTracker):
    """A :class:`GrainTracker` that also records the thrown grains in flight at their first
    outward crossing of the control shell (:class:`ShellCrossings`) around the current rasp
    focus, at every check."""

    def __init__(self, run):
        super().__init__(run)
        self.focus_m = np.zeros(3)
        self.crossings = ShellCrossings(run.sim.state.n)

    def state(self) -> dict[str, np.ndarray]:
        c = self.crossings
        extra = {} if c._distance_m is None else {"distance_m": c._distance_m}
        return {**super().state(), "focus_m": self.focus_m, "counted": c.counted,
                "point_m": c.point_m, "velocity_mps": c.velocity_mps, **extra}

    def restore(self, arrays: dict[str, np.ndarray], steps: int) -> None:
        super().restore(arrays, steps)
        c = self.crossings
        self.focus_m = arrays["focus_m"].copy()
        c.counted, c.point_m, c.velocity_mps = (arrays[k].copy() for k in (
            "counted", "point_m", "velocity_mps"))
        c._distance_m = arrays["distance_m"].copy() if "distance_m" in arrays else None

    def update(self) -> None:
        from dem.status import IN_FLIGHT

        super().update()
        # the focus plunges with the head (the site's pose is current after every MuJoCo step)
        self.focus_m = self.run.data.site("rasp_focus_site").xpos.copy()
        state = self.run.sim.state
        self.crossings.update(state.position_m, state.velocity_mps, self.focus_m,
                              (state.status == IN_FLIGHT) & self.mobilised())


def ray_hits(origin_m: np.ndarray, directions: np.ndarray, vertices_m: np.ndarray,
             faces: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Distance along each unit ray from `origin_m` to its first triangle hit (inf: none).

    Möller–Trumbore over every triangle, `chunk` rays at a time.
    Args: origin_m [3]; directions [n, 3] unit; vertices_m [V, 3]; faces [F, 3].
    """
    a, b, c = (vertices_m[faces[:, k]] for k in range(3))
    e1, e2 = b - a, c - a
    s = origin_m - a
    q = np.cross(s, e1)
    out = np.full(len(directions), np.inf)
    for lo in range(0, len(directions), chunk):
        d = directions[lo:lo + chunk, None, :]
        p = np.cross(d, e2)
        det = np.einsum("nfk,fk->nf", p, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            u = np.einsum("nfk,fk->nf", p, s) * inv
            v = np.einsum("nk,fk->nf", d[:, 0], q) * inv
            t = np.einsum("fk,fk->f", e2, q)[None, :] * inv
            hit = (np.abs(det) > 1e-15) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        out[lo:lo + chunk] = np.where(hit, t, np.inf).min(axis=1)
    return out


def guide_pose(run) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World vertices of the guide mesh (4 mm elements), faces and the cup inlet point, from
    the model's current pose (the guide needs not be coupled)."""
    from dem import geometry

    data = run.data
    mesh = geometry.build("ellipsoidal_guide", {"element_size_m": 0.004})
    site = data.site("guide_mesh_site")
    vertices = mesh.vertices @ site.xmat.reshape(3, 3).T + site.xpos
    return vertices, np.asarray(mesh.faces), data.site("cup_inlet_site").xpos.copy()


FORWARD, UP = (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
"""Flow frame of the free-flow metrics: forward from the cutters towards the guide, up."""


def guide_shares(point_m: np.ndarray, velocity_mps: np.ndarray, vertices_m: np.ndarray,
                 faces: np.ndarray, focus_m: np.ndarray, inlet_m: np.ndarray) -> dict:
    """Shares (%) of the sampled grains the guide can intercept (figures 4.40, 4.41, 4.44, 4.45).

    Each grain flies on as a straight ray from `point_m` along `velocity_mps`: *intercepted*
    where it hits the guide, *near the inlet* where it hits it closer to the cup inlet than to
    the focus. The plane shares are those of the elevation angles inside the elevation span the
    guide subtends from the focus in the symmetry plane (within 5 mm of it) and of the azimuth
    angles inside its azimuth span at the median elevation of the grains inside that elevation
    span (vertices within 5°), each also for the part of the guide nearer the inlet than the
    focus.

    Args: point_m, velocity_mps [n, 3] (n >= 1); vertices_m [V, 3], faces [F, 3] (world);
        focus_m, inlet_m [3].
    """
    from dem.metrics import dispersion_angles_deg

    speed = np.linalg.norm(velocity_mps, axis=1)
    directions = velocity_mps / np.maximum(speed, 1e-12)[:, None]
    hit_m = np.array([ray_hits(p, d[None, :], vertices_m, faces)[0]
                      for p, d in zip(point_m, directions)]) if len(point_m) else np.zeros(0)
    hit = np.isfinite(hit_m)
    end = point_m + directions * np.where(hit, hit_m, 0.0)[:, None]
    near = hit & (np.linalg.norm(end - inlet_m, axis=1) < np.linalg.norm(end - focus_m, axis=1))
    elevation, azimuth = dispersion_angles_deg(velocity_mps, FORWARD, UP)
    v_el, v_az = dispersion_angles_deg(vertices_m - focus_m, FORWARD, UP)
    v_near = (np.linalg.norm(vertices_m - inlet_m, axis=1)
              < np.linalg.norm(vertices_m - focus_m, axis=1))
    plane = np.abs(vertices_m[:, 1] - focus_m[1]) < 0.005

    def span(angles, mask):
        return (float(angles[mask].min()), float(angles[mask].max())) if mask.any() else None

    # the azimuth plane through the stream the guide faces: the median elevation of the grains
    # inside the guide's elevation span (of all grains where none is)
    el_span = span(v_el, plane)
    facing = (elevation >= el_span[0]) & (elevation <= el_span[1]) if el_span else None
    median = np.median(elevation[facing] if facing is not None and facing.any() else elevation)
    at_median = np.abs(v_el - median) < 5.0

    def share(angles, bounds):
        return 0.0 if bounds is None else round(100.0 * float(np.mean(
            (angles >= bounds[0]) & (angles <= bounds[1]))), 3)

    spans = {"elevation": el_span, "azimuth": span(v_az, at_median),
             "near_inlet_elevation": span(v_el, plane & v_near),
             "near_inlet_azimuth": span(v_az, at_median & v_near)}
    return {"intercepted_pct": round(100.0 * hit.mean(), 3),
            "near_inlet_pct": round(100.0 * near.mean(), 3),
            **{f"{k}_span_deg": v for k, v in spans.items()},
            **{f"{k}_plane_pct": share(elevation if k.endswith("elevation") else azimuth, v)
               for k, v in spans.items()}}


def free_flow_figures(run, sampler: "FlowSampler") -> dict:
    """Free-flow metrics (§4.3.1.2) of the thrown grains at their shell crossing (each grain
    once, :class:`ShellCrossings`) and the guide's share of them (:func:`guide_shares`)."""
    from dem.metrics import flow_metrics

    crossed = sampler.crossings.counted
    velocity = sampler.crossings.velocity_mps[crossed]
    metrics = flow_metrics(np.zeros_like(velocity), velocity, None, FORWARD, UP)
    figures = {"flow": {name: {"count": m.count, "mean": m.mean, "p25": m.p25, "p50": m.p50,
                               "p75": m.p75,
                               "bands": {str(k): list(v) for k, v in m.bands.items()}}
                        for name, m in metrics.items()},
               "flow_samples": int(crossed.sum()),
               "mobilised": int(sampler.mobilised().sum())}
    if len(velocity):
        vertices, faces, inlet = guide_pose(run)
        figures["guide"] = guide_shares(sampler.crossings.point_m[crossed], velocity, vertices,
                                        faces, sampler.focus_m, inlet)
    return figures


# --------------------------------------------------------------------- regression, reports

CI_STUDIES = {
    "dual_rasp_collection_1g": file_name("collection", "ci", gravity="1g", rpm=10000),
    "dual_rasp_retention_none": file_name("retention", "ci", retention="none"),
    "dual_rasp_retention_grid": file_name("retention", "ci", retention="grid"),
}
"""Studies ``twin regress`` runs: name -> ci scenario file in ``scenarios/`` (about 3 min on 2
cores together; retention_none is also the 1 % g collection case)."""


CI_STEADY = {"dual_rasp_collection_1g": steady_file_name(CI_STUDIES["dual_rasp_collection_1g"]),
             "dual_rasp_retention_none": steady_file_name(
                 file_name("collection", "ci", gravity="0p01g", rpm=2000))}
"""ci studies -> the steady case that continues each (:func:`steady_scenario`)."""


def run_ci_study(name: str, seed: int = 0, overrides: list[str] = (),
                 out_dir: str | Path | None = None, steady: bool = False) -> dict:
    """Run ci study `name` from its library file with the bed seeded by `seed` and
    ``--set``-style `overrides`; with `steady`, a study of :data:`CI_STEADY` then runs on as
    its steady case (results under ``"then"``, :func:`run_case`)."""
    from twin.scenario import load_raw

    raw = load_raw(SCENARIO_DIR / CI_STUDIES[name], list(overrides))
    then = (load_raw(SCENARIO_DIR / CI_STEADY[name], list(overrides))
            if steady and name in CI_STEADY else None)
    return run_case(raw, seed, out_dir, then)


def regression_figures(results: dict) -> dict[str, float]:
    """The figures ``twin regress`` guards (%), and the grains that entered the cup (the
    ``sample_particles`` whose size sets the tolerance floor)."""
    return {"collection_pct": results["collection_pct"],
            "retained_pct": results["retained_pct"],
            "held_pct": results["held_pct"],
            "entered_pct": results["entered_pct"],
            "sample_particles": float(results["entered_particles"])}


def study_cases(study: str, size: str) -> dict[str, str]:
    """Case label -> library file of every case of `study` at `size`."""
    return {Path(file_name(study, size, **case)).stem.removeprefix(f"dual_rasp_{study}_")
            .removesuffix(f"_{size}"): file_name(study, size, **case)
            for case in CASES[study]}


def pooled(runs: list[dict]) -> dict:
    """Figures of one case over several seeds: grain counts summed, percentages of the sums."""
    acc = {k: sum(r["accounting"][k] for r in runs) for k in runs[0]["accounting"]}
    entered = sum(r["entered_particles"] for r in runs)
    kept, held = (sum(round(r[key] * r["entered_particles"] / 100.0) for r in runs)
                  for key in ("retained_pct", "held_pct"))
    return {"seeds": len(runs), "accounting": acc, "entered_particles": entered,
            "collection_pct": round(100.0 * acc["collected"] / max(acc["mobilised"], 1), 3),
            "entered_pct": round(100.0 * entered / max(acc["mobilised"], 1), 3),
            "retained_pct": round(100.0 * kept / max(entered, 1), 3),
            "held_pct": round(100.0 * held / max(entered, 1), 3),
            "per_seed_collection_pct": [r["collection_pct"] for r in runs],
            "per_seed_retained_pct": [r["retained_pct"] for r in runs]}


def report(size: str, out_dir: Path, seeds: int = 1, studies=tuple(CASES),
           steady: bool = False) -> dict:
    """Run every case of `studies` at `size` with `seeds` bed seeds; write ``results.json``,
    ``report.md`` and PNG plots into `out_dir`; return the results. With `steady`, a case that
    has a steady case (:data:`STEADY`) runs as that one instead (the retention gains at a
    steady cup: ``report ci OUT 3 retention --steady``, docs/dual_rasp_studies.md)."""
    import json

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    results: dict = {"size": size, "seeds": seeds, "steady": steady}
    done: dict[str, list[dict]] = {}  # identical physics (collection 1 % g = retention none)
    for study in studies:
        results[study] = {}
        for label, file in study_cases(study, size).items():
            started = time.perf_counter()
            if steady and steady_file_name(file) in STEADY:
                file = steady_file_name(file)
            raw = scenario(file)
            key = json.dumps([raw["dem"], raw["twin"]], sort_keys=True)
            if key not in done:
                done[key] = [run_case(raw, seed) for seed in range(seeds)]
            runs = done[key]
            wall = time.perf_counter() - started
            if study == "free_flow":
                keep = ("flow", "guide", "flow_samples", "mobilised")
                results[study][label] = {k: runs[0].get(k) for k in keep}
            else:
                results[study][label] = pooled(runs)
            results[study][label]["wall_time_s"] = round(wall, 1)
            print(f"{study} {label}: {wall:.0f} s", flush=True)
            (out_dir / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    if "retention" in results:
        none = results["retention"]["none"]
        for label, row in results["retention"].items():
            for key, figure in (("gain_pct", "retained_pct"), ("held_gain_pct", "held_pct")):
                base = none[figure]
                row[key] = round(100.0 * (row[figure] / base - 1.0), 1) if base else None
    (out_dir / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (out_dir / "report.md").write_text(markdown(results))
    plot(results, out_dir)
    return results


def markdown(results: dict) -> str:
    """A short report: one table per study, measured against the dissertation."""
    lines = [f"# Dual-Rasp collection studies, {results['size']} size, "
             f"{results['seeds']} seed(s)"
             + (", run on to a steady cup where a steady case exists" if results.get("steady")
                else ""), ""]
    if "collection" in results:
        lines += ["## Collection (guide + plain cup)", "",
                  "| case | mobilised | entered | in the cup | collected (retained) | "
                  "collection % | retained % | held % |", "|---|---|---|---|---|---|---|---|"]
        lines += [f"| {k} | {r['accounting']['mobilised']} | {r['entered_particles']} | "
                  f"{r['accounting']['in_cup']} | {r['accounting']['collected']} | "
                  f"{r['collection_pct']} | {r['retained_pct']} | {r['held_pct']} |"
                  for k, r in results["collection"].items()]
        lines += [""]
    if "retention" in results:
        lines += ["## Retention at 0.113 m/s², 2000 RPM", "",
                  "| cup | entered | retained % | retained % per seed | held % | gain vs none % "
                  "(retained / held) | dissertation gain % |", "|---|---|---|---|---|---|---|"]
        for k, r in results["retention"].items():
            lo, hi = RETENTION_GAIN_PCT.get(k, (0.0, 0.0))
            ref = "-" if k == "none" else (f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}")
            per_seed = " / ".join(f"{x:.1f}" for x in r["per_seed_retained_pct"])
            lines.append(f"| {k} | {r['entered_particles']} | {r['retained_pct']} | {per_seed} | "
                         f"{r['held_pct']} | {r['gain_pct']} / {r['held_gain_pct']} | {ref} |")
        lines += [""]
    if "free_flow" in results:
        lines += ["## Free flow (cutters only)", "",
                  "| case | grains crossing | speed p25/p50/p75 m/s | elevation p25/p50/p75 ° | "
                  "azimuth p25/p50/p75 ° | guide: intercepted / near inlet % | elevation / "
                  "azimuth plane % | near inlet: elevation / azimuth plane % |",
                  "|---|---|---|---|---|---|---|---|"]
        for k, r in results["free_flow"].items():
            f, g = r["flow"], r.get("guide") or {}
            q = [" / ".join(f"{f[m][p]:.3g}" for p in ("p25", "p50", "p75"))
                 for m in ("speed_mps", "elevation_deg", "azimuth_deg")]
            shares = [" / ".join(str(g.get(f"{x}_pct", "-")) for x in pair) for pair in (
                ("intercepted", "near_inlet"), ("elevation_plane", "azimuth_plane"),
                ("near_inlet_elevation_plane", "near_inlet_azimuth_plane"))]
            lines.append(f"| {k} | {r['flow_samples']} | {q[0]} | {q[1]} | {q[2]} | "
                         + " | ".join(shares) + " |")
        lines += ["", "Dissertation: up to 37 % (elevation) and 50 % (azimuth) intercepted, "
                  "25-35 % near the cup inlet.", ""]
    if "speed" in results:
        lines += ["## Speed effect at 1 g, grid cup", "",
                  "| case | mobilised | collected | collection % |", "|---|---|---|---|"]
        lines += [f"| {k} | {r['accounting']['mobilised']} | {r['accounting']['collected']} | "
                  f"{r['collection_pct']} |" for k, r in results["speed"].items()]
        lines += ["", "Dissertation (table 4.36, 1 g ambient): YSZ 1-4 %, better at lower "
                  "speed.", ""]
    return "\n".join(lines) + "\n"


def plot(results: dict, out_dir: Path) -> list[Path]:
    """Bar charts of collection / retention / speed and the free-flow distributions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    bars = [(study, key) for study, key in (("collection", "collection_pct"),
                                            ("retention", "retained_pct"),
                                            ("speed", "collection_pct")) if study in results]
    if bars:
        figure, axes = plt.subplots(1, len(bars), figsize=(4.2 * len(bars), 3.4), squeeze=False)
        for axis, (study, key) in zip(axes[0], bars):
            labels = list(results[study])
            axis.bar(labels, [results[study][k][key] for k in labels])
            axis.set_title(study)
            axis.set_ylabel(key.replace("_pct", " [%]"))
            axis.tick_params(axis="x", labelrotation=30)
        figure.tight_layout()
        written.append(out_dir / "collection_retention_speed.png")
        figure.savefig(written[-1], dpi=110)
        plt.close(figure)
    if "free_flow" in results:
        figure, axes = plt.subplots(len(results["free_flow"]), 3, figsize=(11, 3.0 * len(
            results["free_flow"])), squeeze=False)
        for row, (label, r) in zip(axes, results["free_flow"].items()):
            for axis, metric in zip(row, ("speed_mps", "elevation_deg", "azimuth_deg")):
                m = r["flow"][metric]
                for p, colour in (("p25", "green"), ("p50", "gold"), ("p75", "red")):
                    axis.axvline(m[p], color=colour, label=p)
                for share, (lo, hi) in m["bands"].items():
                    axis.axvspan(lo, hi, alpha=0.12, color="grey")
                axis.set_title(f"{label}: {metric}")
                axis.legend(fontsize="small")
        figure.tight_layout()
        written.append(out_dir / "free_flow.png")
        figure.savefig(written[-1], dpi=110)
        plt.close(figure)
    return written


# --------------------------------------------------------------------------- the library


def write_scenarios(directory: Path = SCENARIO_DIR) -> list[Path]:
    """Write every generated library file (YAML, keys in template order); return the paths."""
    import yaml

    written = []
    for file in (*GENERATED, *STEADY):
        path = Path(directory) / file
        path.write_text("# Generated by twin/collection_studies.py (python -m "
                        "twin.collection_studies); edit the template there.\n"
                        + yaml.safe_dump(scenario(file), sort_keys=False, width=100))
        written.append(path)
    return written


# python -m twin.collection_studies [report SIZE OUT [SEEDS [STUDY..]] [--steady]]
def add_run_command(commands) -> None:
    """Add ``run FILE OUT [--seed S] [--set KEY=VALUE ...] [--checkpoint-every-s X]
    [--no-progress]`` (:func:`run_command`) to the subcommands `commands` (an ``argparse``
    subparsers object)."""
    p = commands.add_parser("run", help="run one library case, checkpointed and resumable")
    p.add_argument("file", help="library case (a file name in scenarios/) or a scenario path")
    p.add_argument("out", type=Path, help="run folder (resumed if it has a checkpoint)")
    p.add_argument("--seed", type=int, default=0, help="bed seed (default 0)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a field by its dotted path, as twin run's (repeatable), e.g. "
                        "twin.coupling.bodies.3.params.labyrinth_top_length_fraction=0.3")
    p.add_argument("--checkpoint-every-s", type=float, default=0.1,
                   help="simulated seconds between checkpoints (default 0.1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run_parser=p)


def run_command(args: argparse.Namespace) -> int:
    """``run``: library case FILE (after the ``--set`` overrides) with the figures of
    :func:`run_case`, checkpointed in ``OUT/checkpoint`` every X simulated seconds with the
    tracker's state (:func:`run_tracked`), resumed from OUT's checkpoint if it has one, and only
    with the scenario and seed it was started with (``OUT/scenario.yaml``, ``OUT/run.json``);
    writes ``OUT/figures.json`` (results, cup or flow figures, ``end_s``, ``cpu_s`` of every leg
    together). Ctrl-C: checkpoint, the figures so far in ``OUT/partial.json``, exit 130. Returns
    the exit status."""
    import sys

    from twin.progress import Progress
    from twin.rundir import RunDir, atomic_write_json
    from twin.scenario import load_raw

    if not args.checkpoint_every_s > 0:
        args.run_parser.error(f"argument --checkpoint-every-s: must be > 0, got "
                              f"{args.checkpoint_every_s}")
    if (args.out / "figures.json").exists():
        args.run_parser.error(f"argument OUT: {args.out} already finished (figures.json exists)")
    path = Path(args.file)
    if not path.is_file() and not (SCENARIO_DIR / args.file).is_file():
        args.run_parser.error(f"argument FILE: no file {args.file!r} here or in {SCENARIO_DIR}")
    try:
        raw = load_raw(path if path.is_file() else SCENARIO_DIR / args.file, args.overrides)
        _check_same_setup(RunDir(args.out), raw, args.seed)
        with Progress(raw["twin"]["duration_s"], raw["name"], not args.no_progress) as progress:
            _, _, figures = run_tracked(raw, args.seed, args.out, progress,
                                        checkpoint_dir=args.out / "checkpoint",
                                        checkpoint_every_s=args.checkpoint_every_s)
    except CaseInterrupted as exc:  # after the bar's last line
        atomic_write_json(args.out / "partial.json", exc.figures)
        print(f"{exc}; figures so far in {args.out / 'partial.json'}; resume by running the "
              "same command again", file=sys.stderr)
        return 130
    except InputError as exc:  # a bad scenario or a checkpoint of another command
        print(f"{args.run_parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    atomic_write_json(args.out / "figures.json", figures)
    print(f"{raw['name']}: {figures['end_s']:.6g} s simulated, {figures['cpu_s']} CPU s; "
          f"figures in {args.out / 'figures.json'}")
    return 0


def _check_same_setup(run_dir, raw: dict, seed: int) -> None:
    """Record `raw` and `seed` in `run_dir` (``twin.rundir.RunDir``) on a fresh start; where it
    holds a checkpoint, InputError unless they are the ones recorded there (a resumed leg must
    continue the same case)."""
    import yaml

    from twin.rundir import SCENARIO_NAME

    if (run_dir.file("checkpoint") / CHECKPOINT_FILE).is_file() and (
            run_dir.file(SCENARIO_NAME).is_file()):
        recorded, info = run_dir.read_setup()
        # the scenario as YAML reads it back, so that a tuple and a list compare equal
        if recorded != yaml.safe_load(yaml.safe_dump(raw)) or info.get("seed") != seed:
            raise InputError("OUT", f"{run_dir.path} holds a checkpoint of another scenario, "
                                    f"--set or --seed (recorded: seed {info.get('seed')} and "
                                    f"{run_dir.file(SCENARIO_NAME)}); resume it with those, "
                                    "or choose another OUT")
        return
    run_dir.path.mkdir(parents=True, exist_ok=True)
    run_dir.write_setup(raw, {"seed": seed})


def _seed_count(text: str) -> int:
    """argparse type of ``report``'s SEEDS: a whole number of bed seeds, at least 1."""
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"SEEDS must be a whole number >= 1, got {text!r}")
    return int(text)


def main(argv: list[str] | None = None) -> int:
    """``python -m twin.collection_studies``: write the library's generated scenario files,
    ``report SIZE OUT [SEEDS] [STUDY ...] [--steady]`` (:func:`report`) or ``run FILE OUT``
    (:func:`run_command`); bad arguments give a
    one-line error naming the argument and what is allowed (exit 2)."""
    parser = argparse.ArgumentParser(prog="python -m twin.collection_studies",
                                     description="Generate the Dual-Rasp study scenarios "
                                                 "(no command) or run a report.")
    commands = parser.add_subparsers(dest="command")
    p = commands.add_parser("report", help="run every case of the studies at one size")
    p.add_argument("size", choices=list(SIZES), help="scenario size")
    p.add_argument("out", type=Path, help="output directory (results.json, report.md, plots)")
    p.add_argument("seeds", nargs="?", type=_seed_count, default=1,
                   help="number of bed seeds, 0 .. SEEDS-1 (default 1)")
    p.add_argument("studies", nargs="*", metavar="STUDY",
                   help=f"studies to run, of {', '.join(CASES)} (default all)")
    p.add_argument("--steady", action="store_true",
                   help="run each case that has a steady case as that one")
    add_run_command(commands)
    args = parser.parse_args(argv)
    if args.command == "run":
        return run_command(args)
    if args.command == "report":
        unknown = [s for s in args.studies if s not in CASES]
        if unknown:
            p.error(f"argument STUDY: {unknown[0]!r} is not a study; "
                    f"allowed: {', '.join(CASES)}")
        report(args.size, args.out, args.seeds, tuple(args.studies) or tuple(CASES),
               args.steady)
    else:
        for written_path in write_scenarios():
            print(written_path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
