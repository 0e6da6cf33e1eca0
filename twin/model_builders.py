"""Parametric MJCF of the sample-chain models (landers, two-DOF Dual-Rasp arm) and their assets.

The files under ``models/`` are written by ``models/build_assets.py`` from these functions with
the dissertation's default values (one source of truth: meshes come from ``dem.geometry``, text
from the templates here). The same functions build variants in memory for scenarios, e.g.
``lander_model(legs=3, slope_deg=(0, -10), footpad_mu=0.5)``.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import mujoco
import numpy as np

from dem import geometry
from dem.errors import InputError
from twin import mistral

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
ALUMINIUM_DENSITY_KGM3 = 2700.0  # Al 6061-T6 (tables 4.3, 4.30, 4.33, 4.34, 4.38)

# Element sizes of the MuJoCo (visual/inertia) assets: coarser than the DEM's 1 mm to keep the
# committed STL files small; the DEM builds its own meshes from the same functions.
ASSETS = {
    "ultrasonic_scoop/assets/curved_scoop.stl": ("curved_scoop", {"element_size_m": 0.002}),
    "dual_rasp_arm/assets/dual_rasp_cutter.stl": ("dual_rasp_cutter", {"element_size_m": 0.003}),
    "dual_rasp_arm/assets/ellipsoidal_guide.stl": ("ellipsoidal_guide", {"element_size_m": 0.008}),
    "dual_rasp_arm/assets/cup_door.stl": ("cup_door", {"element_size_m": 0.012}),
    **{
        f"dual_rasp_arm/assets/collection_cup_{kind}.stl": (
            "collection_cup", {"retention": kind, "element_size_m": 0.012})
        for kind in geometry.RETENTION_KINDS
    },
    "lander3/assets/lander3_deck.stl": ("lander_deck", {"n_sides": 6, "circumradius_m": 1.0}),
    "lander4/assets/lander4_deck.stl": (
        "lander_deck", {"n_sides": 8, "circumradius_m": float(
            mistral.body_radius_m(4, 1.0, 0.5, 0.3))}),
}


def stl_bytes(part: str, params: dict) -> bytes:
    """Binary STL of a ``dem.geometry`` part (deterministic bytes)."""
    return geometry.build(part, params).export(file_type="stl")


def reshape_coupled_meshes(spec: mujoco.MjSpec, model_file: Path, bodies) -> None:
    """Give the MJCF meshes of coupled bodies the shape the DEM collides with.

    A committed asset (``ASSETS``) is built with the dissertation's defaults; a coupled body
    (``twin.coupling.bodies``: ``body``, ``part``, ``params``) may set other shape parameters,
    e.g. a cup's labyrinth plate lengths. Each mesh of that body's geoms that is an asset of the
    same part is rebuilt in `spec` with the body's parameters and the asset's element size, so
    the arm's masses, inertias and the recording carry the DEM's shape. Meshes whose parameters
    equal the asset's are left as they are.
    """
    mesh_dir = (Path(model_file).resolve().parent / spec.meshdir).resolve()
    asset_of = {}  # mesh name -> (part, params) of the ASSETS file it loads
    for mesh in spec.meshes:
        path = (mesh_dir / mesh.file).resolve()
        if mesh.file and path.is_relative_to(MODELS_DIR):
            asset_of[mesh.name] = ASSETS.get(path.relative_to(MODELS_DIR).as_posix())
    wanted_by_mesh: dict[str, dict] = {}
    reshaped = set()
    for i, body in enumerate(bodies):
        spec_body = None if body.part is None else spec.body(body.body)
        if spec_body is None:
            continue
        for geom in spec_body.geoms:
            if geom.type != mujoco.mjtGeom.mjGEOM_MESH:
                continue
            mesh = spec.mesh(geom.meshname)
            part, params = asset_of.get(mesh.name) or (None, None)
            if part != body.part:
                continue
            shape = {k: v for k, v in body.params.items() if k != "element_size_m"}
            wanted = {**params, **shape}
            here = f"twin.coupling.bodies.{i}.params"
            if wanted_by_mesh.setdefault(mesh.name, wanted) != wanted:
                raise InputError(here, f"MJCF mesh {mesh.name!r} is shared with another coupled "
                                 "body of other parameters; give the bodies their own meshes")
            if wanted == params or mesh.name in reshaped:
                continue
            built = geometry.build(part, wanted, here)
            mesh.file = ""
            mesh.uservert = built.vertices.ravel()
            mesh.userface = built.faces.ravel()
            reshaped.add(mesh.name)


def _fmt(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.atleast_1d(values))


# --------------------------------------------------------------------------------------------
# Landers (§2.1.2, table 2.5)


def gravity_lrf(gravity_mps2: float, slope_deg: tuple[float, float]) -> np.ndarray:
    """Gravity in the terrain-fixed LRF for the ground slope (δ_g, γ_g), as ``mistral.weight_N``."""
    return mistral.weight_N(1.0, gravity_mps2, slope_deg[0], slope_deg[1])


def lander_xml(*, legs: int = 3, mass_kg: float = 500.0, body_side_m: float = 1.0,
               leg_projection_m: float = 0.5, footpad_diameter_m: float = 0.3,
               cg_m: tuple[float, float, float] = (0.0, 0.0, 1.0),
               arm_base_m: tuple[float, float] = (0.0, 0.0), footpad_mu: float = 0.5,
               deck_bottom_m: float = 0.8, deck_thickness_m: float = 0.4,
               footpad_mass_kg: float = 1.0) -> str:
    """MJCF of a 3- or 4-legged lander; its frame is the LRF of §2.1.2 (ground level, Z up).

    Footpads numbered as in ``twin.mistral`` (3 legs: 1 at +60 deg, 2 at -60 deg, 3 at 180 deg;
    4 legs: 1 at +45, 2 at -45, 3 at -135, 4 at +135 deg from +X). Each footpad is a point-like
    sphere touching the ground at (D_n, 0); total mass `mass_kg` with its centre at `cg_m`.
    """
    where = "lander"
    if legs not in (3, 4):
        raise InputError(f"{where}.legs", f"must be 3 or 4, got {legs!r}")
    for key, value in (("mass_kg", mass_kg), ("body_side_m", body_side_m),
                       ("leg_projection_m", leg_projection_m),
                       ("footpad_diameter_m", footpad_diameter_m), ("footpad_mu", footpad_mu),
                       ("deck_bottom_m", deck_bottom_m), ("deck_thickness_m", deck_thickness_m),
                       ("footpad_mass_kg", footpad_mass_kg)):
        if not (isinstance(value, (int, float)) and value > 0):
            raise InputError(f"{where}.{key}", f"must be a positive number, got {value!r}")
    if legs * footpad_mass_kg >= mass_kg:
        raise InputError(f"{where}.footpad_mass_kg", "the footpads outweigh the lander")
    pads = mistral.footpad_positions_m(legs, body_side_m, leg_projection_m, footpad_diameter_m)
    body_radius = float(mistral.body_radius_m(legs, body_side_m, leg_projection_m,
                                              footpad_diameter_m))
    contact_radius = 0.05
    pad_centres = pads + np.array([0.0, 0.0, contact_radius])
    body_mass = mass_kg - legs * footpad_mass_kg
    cg = np.asarray(cg_m, float)
    body_cg = (mass_kg * cg - footpad_mass_kg * pad_centres.sum(axis=0)) / body_mass
    # Solid polygonal prism about its centre: Ixx = Iyy ~ m (R²/4 + h²/12), Izz ~ m R²/2 (disc).
    r2, h2 = body_radius**2, deck_thickness_m**2
    inertia = body_mass * np.array([r2 / 4 + h2 / 12, r2 / 4 + h2 / 12, r2 / 2])
    deck_top = deck_bottom_m + deck_thickness_m
    name = f"lander{legs}"
    lines = []
    for n, (pad, centre) in enumerate(zip(pads, pad_centres), start=1):
        angle = math.atan2(pad[1], pad[0])
        rim = body_radius * np.array([math.cos(angle), math.sin(angle), 0.0])
        rim[2] = deck_bottom_m
        top = centre + np.array([0.0, 0.0, 0.05])
        lines.append(
            f'      <geom name="leg{n}_geom" class="leg" fromto="{_fmt(rim)} {_fmt(top)}"/>\n'
            f'      <body name="footpad{n}_link" pos="{_fmt(centre)}">\n'
            f'        <inertial pos="0 0 0" mass="{footpad_mass_kg:.6g}" diaginertia="0.01 0.01 0.01"/>\n'
            f'        <geom name="footpad{n}_visual" class="footpad_visual"/>\n'
            f'        <geom name="footpad{n}_geom" class="footpad"/>\n'
            f'        <site name="footpad{n}_site" class="footpad_zone"/>\n'
            f'      </body>'
        )
    sensors = "\n".join(
        f'    <touch name="footpad{n}_touch" site="footpad{n}_site"/>' for n in range(1, legs + 1)
    )
    return f"""<mujoco model="{name}">
  <!-- Generated by models/build_assets.py from twin/model_builders.py; do not edit. -->
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <!-- Footpad contacts: elliptic cone, impratio 10, noslip and Newton (see README). -->
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"
    noslip_iterations="10" solver="Newton"/>

  <default>
    <default class="{name}">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.75 0.75 0.78 1"/>
        <default class="leg">
          <geom type="capsule" size="0.04" rgba="0.4 0.4 0.45 1"/>
        </default>
        <default class="footpad_visual">
          <!-- footpad diameter d (§2.1.2; 0.3 m assumed as in the MISTRAL scenarios) -->
          <geom type="cylinder" size="{footpad_diameter_m / 2:.6g} 0.02" pos="0 0 {-contact_radius + 0.02:.6g}"/>
        </default>
      </default>
      <default class="collision">
        <geom group="3" density="0"/>
        <default class="footpad">
          <!-- point-like contact at the footpad centre D_n, friction mu (table 2.5) -->
          <geom type="sphere" size="{contact_radius:.6g}" condim="3" priority="1"
            friction="{footpad_mu:.6g} 0.005 0.0001"/>
        </default>
      </default>
      <default class="footpad_zone">
        <site type="sphere" size="{contact_radius * 1.5:.6g}" group="4"/>
      </default>
    </default>
  </default>

  <asset>
    <mesh name="{name}_deck" file="{name}_deck.stl"/>
  </asset>

  <worldbody>
    <body name="lander_link" childclass="{name}">
      <freejoint name="lander_joint"/>
      <!-- mass m, C_G (table 2.5), shifted so that body + footpads have their centre at C_G -->
      <inertial pos="{_fmt(body_cg)}" mass="{body_mass:.6g}" diaginertia="{_fmt(inertia)}"/>
      <geom name="deck_visual" class="visual" type="mesh" mesh="{name}_deck" pos="0 0 {deck_bottom_m:.6g}"/>
      <site name="lrf_site" group="4"/>
      <site name="cg_site" pos="{_fmt(cg)}" group="4"/>
      <!-- arm base on the deck at (R_Ax, R_Ay) (§2.1.2) -->
      <site name="arm_base_site" pos="{_fmt(arm_base_m)} {deck_top:.6g}"/>
{chr(10).join(lines)}
    </body>
  </worldbody>

  <keyframe>
    <key name="home" qpos="0 0 0 1 0 0 0"/>
  </keyframe>

  <sensor>
{sensors}
    <framepos name="cg_site_pos" objtype="site" objname="cg_site"/>
  </sensor>
</mujoco>
"""


def lander_scene_xml(*, legs: int = 3, gravity_mps2: float = 0.113,
                     slope_deg: tuple[float, float] = (0.0, 0.0), robot_file: str | None = None
                     ) -> str:
    """Scene: the lander on a terrain plane; the slope (δ_g, γ_g) tilts gravity in the LRF."""
    if not (isinstance(gravity_mps2, (int, float)) and gravity_mps2 > 0):
        raise InputError("lander.gravity_mps2", f"must be a positive number, got {gravity_mps2!r}")
    for k, value in enumerate(slope_deg):
        if not (isinstance(value, (int, float)) and abs(value) < 90):
            raise InputError(f"lander.slope_deg.{k}",
                             f"must be within (-90, 90) deg, got {value!r}")
    g = gravity_lrf(gravity_mps2, slope_deg)
    robot_file = robot_file or f"lander{legs}.xml"
    return _scene_xml(
        f"lander{legs} scene", robot_file,
        f"""<!-- Terrain-fixed frame: the ground slope (delta_g, gamma_g) = ({slope_deg[0]:g}, {slope_deg[1]:g})
       deg tilts gravity, |g| = {gravity_mps2:g} m/s^2 (table 2.5), as twin.mistral.weight_N. -->
  <option gravity="{_fmt(g)}"/>""",
        statistic='center="0 0 0.8" extent="4"', azimuth_deg=120, light_height_m=6,
        terrain='<geom name="terrain" type="plane" size="10 10 0.1" material="terrain" '
                'friction="0.1 0 0"/>')


def _load(files: dict[str, bytes], main: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(files[main].decode(), assets=files)


def lander_model(*, legs: int = 3, gravity_mps2: float = 0.113,
                 slope_deg: tuple[float, float] = (0.0, 0.0), **lander_params) -> mujoco.MjModel:
    """Compiled lander scene; `lander_params` are those of :func:`lander_xml`."""
    if legs not in (3, 4):
        raise InputError("lander.legs", f"must be 3 or 4, got {legs!r}")
    name = f"lander{legs}"
    body_radius = float(mistral.body_radius_m(
        legs, lander_params.get("body_side_m", 1.0), lander_params.get("leg_projection_m", 0.5),
        lander_params.get("footpad_diameter_m", 0.3)))
    deck = stl_bytes("lander_deck", {"n_sides": 2 * legs, "circumradius_m": body_radius,
                                     "thickness_m": lander_params.get("deck_thickness_m", 0.4)})
    files = {
        f"{name}.xml": lander_xml(legs=legs, **lander_params).encode(),
        "scene.xml": lander_scene_xml(legs=legs, gravity_mps2=gravity_mps2,
                                      slope_deg=slope_deg).encode(),
        f"{name}_deck.stl": deck,
    }
    return _load(files, "scene.xml")


def footpad_forces_N(model: mujoco.MjModel, data: mujoco.MjData, legs: int) -> np.ndarray:
    """Ground's force on each footpad (legs, 3) in the world frame (= LRF), summed over contacts."""
    out = np.zeros((legs, 3))
    geom_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"footpad{n}_geom")
                for n in range(1, legs + 1)]
    wrench = np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        for n, gid in enumerate(geom_ids):
            if gid in (contact.geom1, contact.geom2):
                mujoco.mj_contactForce(model, data, i, wrench)
                force = contact.frame.reshape(3, 3).T @ wrench[:3]  # on geom2 from geom1
                out[n] += force if contact.geom2 == gid else -force
    return out


def dual_rasp_model(*, inclination_deg: float = 30.0, retention: str = "none",
                    gravity_mps2: float = 0.113) -> mujoco.MjModel:
    """Compiled Dual-Rasp arm scene for any inclination and retention variant (in memory)."""
    if not (isinstance(gravity_mps2, (int, float)) and gravity_mps2 > 0):
        raise InputError("dual_rasp.gravity_mps2",
                         f"must be a positive number, got {gravity_mps2!r}")
    robot = dual_rasp_arm_xml(inclination_deg=inclination_deg, retention=retention)
    files = {"robot.xml": robot.encode(),
             "scene.xml": dual_rasp_scene_xml("robot.xml", gravity_mps2).encode()}
    for relative, (part, params) in ASSETS.items():
        if relative.startswith("dual_rasp_arm/"):
            files[Path(relative).name] = stl_bytes(part, params)
    return _load(files, "scene.xml")


# --------------------------------------------------------------------------------------------
# IBARM with the ultrasonic scoop (§3.3, §3.6)


def ibarm_scoop_scene_xml(gravity_mps2: float = 9.81) -> str:
    """Scene: the ultrasonic scoop attached to IBARM's ``attachment_site`` (MjSpec.attach).

    The tool's ``visual``/``collision`` classes are renamed ``scoop_visual``/``scoop_collision``
    so that the two models' default classes stay distinct in the combined file.
    """
    tool_text = (MODELS_DIR / "ultrasonic_scoop" / "ultrasonic_scoop.xml").read_text()
    for cls in ("visual", "collision"):
        tool_text = tool_text.replace(f'class="{cls}"', f'class="scoop_{cls}"')
    tool = mujoco.MjSpec.from_string(tool_text)
    tool.meshdir = str(MODELS_DIR / "ultrasonic_scoop" / "assets")
    tool.delete(tool.key("home"))
    arm = mujoco.MjSpec.from_file(str(MODELS_DIR / "ibarm" / "ibarm.xml"))
    with warnings.catch_warnings():
        # An empty prefix is safe here: the names and classes of the two models are distinct.
        warnings.filterwarnings("ignore", message="Attaching a spec with an empty prefix")
        arm.attach(tool, site=arm.site("attachment_site"), prefix="")
    arm.modelname = "ibarm_ultrasonic_scoop scene"
    arm.comment = (" Generated by models/build_assets.py (twin.model_builders."
                   "ibarm_scoop_scene_xml): ../ibarm/ibarm.xml with ultrasonic_scoop.xml attached"
                   " at attachment_site; do not edit. ")
    arm.option.gravity = [0.0, 0.0, -gravity_mps2]
    arm.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.05],
                           rgba=[0.5, 0.5, 0.55, 1])
    arm.worldbody.add_light(name="top", pos=[0, 0, 3], dir=[0, 0, -1])
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Attaching a spec with an empty prefix")
        arm.compile()
        arm.meshdir = "assets"
        return arm.to_xml()


# --------------------------------------------------------------------------------------------
# Two-DOF arm with the Dual-Rasp, guide four-bar, cup and door (§3.8, §4.3, §5.6)

GUIDE_CLOSE_RAD = math.pi / 3
"""Crank swing that carries the guide from its sampling pose over the cup (four-bar, §5.6)."""


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def dual_rasp_layout(inclination_deg: float = 30.0) -> dict[str, np.ndarray]:
    """Positions and axes (head frame, metres) of the Dual-Rasp sampling and collection system.

    Head frame: origin at the middle of the 2 mm tooth-tip gap at the cutters' mid-length (the
    rasp focus of the guide), x forward (away from the arm), y across (the cutters' spacing),
    z up. Cutter axes lie in x-z planes at y = +/-(13 + 2)/2 mm, inclined `inclination_deg` to
    the horizontal with their free ends down and back (tables 4.3, 4.30). The guide's major axis
    rises at 40 deg towards -x from the rasp focus to the cup focus (table 4.33, §4.3.2); the
    cup's inlet centroid sits at the cup focus, inlet parallel to the guide's azimuth plane, cup
    below the guide (table 4.34). The four-bar is a parallelogram (crank = rocker = 60 mm,
    ground = coupler = 80 mm, assumed) whose crank swing of 60 deg translates the guide 60 mm
    along its major axis towards the cup and 20 deg below it (fig. 5.27: the guide moves on top of
    the cup; exact proportions not given).
    """
    incl = math.radians(inclination_deg)
    a, b_el, b_az = 0.108, 0.068, 0.050
    cup_length, cup_height = 0.061, 0.037
    tilt = math.radians(40.0)
    focal = math.sqrt(a * a - b_el * b_el)
    e_x = np.array([-math.cos(tilt), 0.0, math.sin(tilt)])
    e_z = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
    e_y = np.cross(e_z, e_x)
    spacing = 0.013 + 0.002
    axis = np.array([-math.cos(incl), 0.0, -math.sin(incl)])
    length = 0.030
    centroid = 4 * cup_length / (3 * math.pi)
    cup_focus = 2 * focal * e_x
    cup_y = e_x
    cup_x = np.array([0.0, 1.0, 0.0])
    cup_z = np.cross(cup_x, cup_y)
    # Parallelogram four-bar: crank direction c0 such that a swing of GUIDE_CLOSE_RAD about +y
    # moves the guide by `travel` along `chord` (2D rotation in (x, z): R(t) c - c = chord).
    travel = 0.060
    chord = math.cos(math.radians(20)) * e_x - math.sin(math.radians(20)) * e_z
    c, s = math.cos(GUIDE_CLOSE_RAD), math.sin(GUIDE_CLOSE_RAD)
    rot = np.array([[c, s], [-s, c]])  # rotation about +y acting on (x, z)
    crank_len = travel / (2 * math.sin(GUIDE_CLOSE_RAD / 2))
    c0 = np.linalg.solve(rot - np.eye(2), chord[[0, 2]] * travel / crank_len)
    crank_dir = np.array([c0[0], 0.0, c0[1]])
    pivot_a = np.array([-0.04, 0.0, 0.17])
    pivot_d = pivot_a + np.array([-0.08, 0.0, 0.0])
    return {
        "cutter_left_base": np.array([0.0, spacing / 2, 0.0]) - axis * length / 2,
        "cutter_right_base": np.array([0.0, -spacing / 2, 0.0]) - axis * length / 2,
        "cutter_axis": axis,
        "guide_centre": focal * e_x,
        "guide_xaxis": e_x,
        "guide_yaxis": e_y,
        "cup_focus": cup_focus,
        "cup_origin": cup_focus - centroid * cup_y - cup_height * cup_z,
        "cup_xaxis": cup_x,
        "cup_yaxis": cup_y,
        "cup_inlet": np.array([0.0, centroid, cup_height]),
        "crank_a": pivot_a,
        "rocker_d": pivot_d,
        "crank_tip": crank_len * crank_dir,
        "ground": pivot_d - pivot_a,
        "cup_height": np.array([cup_height]),
    }


def dual_rasp_arm_xml(*, inclination_deg: float = 30.0, retention: str = "none") -> str:
    """MJCF of the two-DOF arm with the Dual-Rasp and its sample collection system (§5.6)."""
    if not (isinstance(inclination_deg, (int, float)) and 0 < inclination_deg < 90):
        raise InputError("dual_rasp.inclination_deg",
                         f"must be within (0, 90) deg, got {inclination_deg!r}")
    if retention not in geometry.RETENTION_KINDS:
        raise InputError("dual_rasp.retention",
                         f"{retention!r} is not allowed; allowed: "
                         f"{', '.join(geometry.RETENTION_KINDS)}")
    lay = dual_rasp_layout(inclination_deg)
    b0 = lay["crank_a"] + lay["crank_tip"]
    guide_pos = lay["guide_centre"] - b0
    boom, pitch_home = 2.0, 0.553
    # Mount height in the scene: arm base 1.2 m above the terrain, boom end 1.3 - 2 sin(pitch).
    incl = math.radians(inclination_deg)
    lowest = -0.015 * math.sin(incl) - 0.0065 * math.cos(incl)
    mount_z = 1.3 - boom * math.sin(pitch_home)
    head_drop = -(mount_z - lowest)
    name = "dual_rasp_arm" + ("" if inclination_deg == 30 else f"_{inclination_deg:g}deg") + (
        "" if retention == "none" else f"_{retention}")
    column = -head_drop - 0.1 - 0.025
    motors = "\n".join(
        f'              <geom name="cutter_{side}_motor_visual" class="visual" type="capsule" '
        f'size="0.005" fromto="{_fmt(lay[f"cutter_{side}_base"])} '
        f'{_fmt(lay[f"cutter_{side}_base"] - 0.022 * lay["cutter_axis"])}"/>'
        for side in ("left", "right"))
    cutter = "\n".join(
        f"""          <body name="cutter_{side}_link" pos="{_fmt(lay[f'cutter_{side}_base'])}" zaxis="{_fmt(lay['cutter_axis'])}">
            <!-- {'+' if side == 'left' else '-'}speed throws the cuttings up through the gap -->
            <joint name="cutter_{side}_joint" class="cutter"/>
            <geom name="cutter_{side}_visual" class="cutter_mesh" mesh="dual_rasp_cutter"/>
            <site name="cutter_{side}_mesh_site" group="4"/>
          </body>"""
        for side in ("left", "right"))
    return f"""<mujoco model="{name}">
  <!-- Generated by models/build_assets.py from twin/model_builders.py; do not edit.
       Two-DOF arm (§5.6, fig. 5.32) with the Dual-Rasp (§3.8; cutters of tables 4.3, 4.30,
       inclination {inclination_deg:g} deg), ellipsoidal guide (table 4.33) on a four-bar, collection
       cup (table 4.34, retention "{retention}", §4.3.2) and its door (§5.6). Meshes from
       dem.geometry; particle-touching parts have a <part>_mesh_site at their mesh frame. -->
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <!-- 0.2 ms: the cutters turn 0.2 rad per step at 10000 RPM; implicitfast for stiff servos -->
  <option timestep="0.0002" integrator="implicitfast" cone="elliptic" impratio="10"
    noslip_iterations="10" solver="Newton"/>

  <default>
    <default class="dual_rasp_arm">
      <joint type="hinge" damping="0.01"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" rgba="0.8 0.8 0.82 1"/>
        <default class="al6061">
          <!-- Al 6061-T6 (tables 4.30, 4.33, 4.34): the mesh gives mass and inertia -->
          <geom type="mesh" density="{ALUMINIUM_DENSITY_KGM3:g}"/>
          <default class="cutter_mesh">
            <geom rgba="0.55 0.75 0.95 1"/>
          </default>
        </default>
        <default class="bar">
          <geom type="capsule" size="0.003" mass="0.02" rgba="0.3 0.3 0.35 1"/>
        </default>
      </default>
      <default class="collision">
        <geom group="3" density="0"/>
      </default>
      <!-- role classes: joint range and servo control range set together -->
      <default class="shoulder_yaw">
        <joint axis="0 0 1" range="-1.5708 1.5708" damping="1"/>
        <position kp="50000" kv="1500" inheritrange="1"/>
      </default>
      <default class="shoulder_pitch">
        <joint axis="0 1 0" range="-0.5 1.2" damping="1"/>
        <position kp="50000" kv="1500" inheritrange="1"/>
      </default>
      <default class="plunge">
        <!-- plunge 10 mm at 2 mm/s (table 4.30), +z down -->
        <joint type="slide" axis="0 0 -1" range="0 0.015" damping="1"/>
        <position kp="50000" kv="500" inheritrange="1"/>
      </default>
      <default class="cutter">
        <!-- 2000 / 6000 / 10000 RPM (table 4.17) within +/- 1100 rad/s -->
        <joint axis="0 0 1" armature="1e-6" damping="0"/>
        <velocity kv="0.001" ctrlrange="-1100 1100"/>
      </default>
      <default class="guide_crank">
        <joint axis="0 1 0" range="-0.1 {GUIDE_CLOSE_RAD + 0.1:.6g}" damping="0.001"/>
        <position kp="10" kv="0.1" inheritrange="1"/>
      </default>
      <default class="four_bar_passive">
        <joint axis="0 1 0" damping="0.0001"/>
      </default>
      <default class="door">
        <!-- 0 closed on the rim, 3 rad folded open over the flat wall -->
        <joint axis="1 0 0" range="0 3.1" damping="0.0001"/>
        <position kp="0.1" kv="0.003" inheritrange="1"/>
      </default>
      <default class="ft_sensor">
        <site type="cylinder" size="0.03 0.005" group="4" rgba="0.9 0.5 0.1 1"/>
      </default>
    </default>
  </default>

  <asset>
    <mesh name="dual_rasp_cutter" file="dual_rasp_cutter.stl" inertia="exact"/>
    <mesh name="ellipsoidal_guide" file="ellipsoidal_guide.stl" inertia="exact"/>
    <mesh name="collection_cup" file="collection_cup_{retention}.stl" inertia="exact"/>
    <mesh name="cup_door" file="cup_door.stl" inertia="exact"/>
  </asset>

  <worldbody>
    <body name="arm_base_link" childclass="dual_rasp_arm">
      <inertial pos="0 0 0.05" mass="5" diaginertia="0.02 0.02 0.02"/>
      <geom name="arm_base_visual" class="visual" type="cylinder" size="0.08 0.05" pos="0 0 0.05"/>
      <site name="arm_base_ft_site" class="ft_sensor"/>
      <body name="shoulder_link" pos="0 0 0.1">
        <joint name="shoulder_yaw_joint" class="shoulder_yaw"/>
        <inertial pos="0 0 0.05" mass="3" diaginertia="0.01 0.01 0.01"/>
        <geom name="shoulder_visual" class="visual" type="cylinder" size="0.06 0.05" pos="0 0 0.05"/>
        <body name="boom_link" pos="0 0 0.1">
          <joint name="shoulder_pitch_joint" class="shoulder_pitch"/>
          <!-- 2-m-long arm (§2.2, fig. 2.23); mass assumed -->
          <inertial pos="{boom / 2:g} 0 0" mass="4" diaginertia="0.005 1.34 1.34"/>
          <geom name="boom_visual" class="visual" type="capsule" size="0.03" fromto="0 0 0 {boom:g} 0 0"/>
          <!-- mount levelled for the home pitch, so the plunge axis is vertical when sampling -->
          <body name="rasp_mount_link" pos="{boom:g} 0 0" euler="0 {-pitch_home:g} 0">
            <inertial pos="0 0 -0.05" mass="0.5" diaginertia="0.001 0.001 0.001"/>
            <geom name="rasp_mount_visual" class="visual" type="box" size="0.03 0.03 0.05" pos="0.047 0 -0.05"/>
            <site name="rasp_ft_site" class="ft_sensor"/>
            <!-- at zero plunge the lowest tooth tips touch the terrain plane of scene.xml -->
            <body name="rasp_head_link" pos="0 0 {head_drop:.6g}">
              <joint name="plunge_joint" class="plunge"/>
              <!-- cutter motors and housing (mass assumed) -->
              <inertial pos="0 0 0.04" mass="1" diaginertia="0.002 0.002 0.002"/>
              <!-- motors and column in front of the cutters, clear of the guide and the flow -->
              <geom name="rasp_housing_visual" class="visual" type="box" size="0.015 0.02 0.015" pos="0.047 0 0.01"/>
              <geom name="rasp_column_visual" class="visual" type="cylinder" size="0.01 {column / 2:.6g}" pos="0.047 0 {0.025 + column / 2:.6g}"/>
{motors}
              <site name="rasp_focus_site" group="4"/>
{cutter}
              <!-- four-bar: crank A-B (driven), coupler B-C carrying the guide, rocker D-C;
                   ground link A-D on a bracket from the column -->
              <geom name="guide_ground_visual" class="bar" fromto="{_fmt(lay['crank_a'])} {_fmt(lay['rocker_d'])}"/>
              <geom name="guide_bracket_visual" class="bar" fromto="0.047 0 {lay['crank_a'][2]:.6g} {_fmt(lay['crank_a'])}"/>
              <body name="guide_crank_link" pos="{_fmt(lay['crank_a'])}">
                <joint name="guide_crank_joint" class="guide_crank"/>
                <geom name="guide_crank_visual" class="bar" fromto="0 0 0 {_fmt(lay['crank_tip'])}"/>
                <body name="guide_link" pos="{_fmt(lay['crank_tip'])}">
                  <joint name="guide_coupler_joint" class="four_bar_passive"/>
                  <geom name="guide_coupler_visual" class="bar" fromto="0 0 0 {_fmt(lay['ground'])}"/>
                  <geom name="guide_visual" class="al6061" mesh="ellipsoidal_guide" pos="{_fmt(guide_pos)}"
                    xyaxes="{_fmt(lay['guide_xaxis'])} {_fmt(lay['guide_yaxis'])}" rgba="0.15 0.15 0.15 0.6"/>
                  <site name="guide_mesh_site" pos="{_fmt(guide_pos)}"
                    xyaxes="{_fmt(lay['guide_xaxis'])} {_fmt(lay['guide_yaxis'])}" group="4"/>
                  <site name="guide_coupler_site" pos="{_fmt(lay['ground'])}" group="4"/>
                </body>
              </body>
              <body name="guide_rocker_link" pos="{_fmt(lay['rocker_d'])}">
                <joint name="guide_rocker_joint" class="four_bar_passive"/>
                <geom name="guide_rocker_visual" class="bar" fromto="0 0 0 {_fmt(lay['crank_tip'])}"/>
                <site name="guide_rocker_site" pos="{_fmt(lay['crank_tip'])}" group="4"/>
              </body>
              <body name="cup_link" pos="{_fmt(lay['cup_origin'])}"
                xyaxes="{_fmt(lay['cup_xaxis'])} {_fmt(lay['cup_yaxis'])}">
                <geom name="cup_visual" class="al6061" mesh="collection_cup" rgba="0.95 0.55 0.2 0.7"/>
                <site name="cup_mesh_site" group="4"/>
                <site name="cup_inlet_site" pos="{_fmt(lay['cup_inlet'])}" group="4"/>
                <body name="door_link" pos="0 0 {lay['cup_height'][0]:g}">
                  <joint name="door_joint" class="door"/>
                  <geom name="door_visual" class="al6061" mesh="cup_door" rgba="0.95 0.75 0.3 0.8"/>
                  <site name="door_mesh_site" group="4"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- closes the four-bar loop: coupler end C on the rocker tip -->
    <connect name="guide_loop" site1="guide_coupler_site" site2="guide_rocker_site" solref="0.001 1"/>
  </equality>

  <actuator>
    <position name="shoulder_yaw" joint="shoulder_yaw_joint" class="shoulder_yaw"/>
    <position name="shoulder_pitch" joint="shoulder_pitch_joint" class="shoulder_pitch"/>
    <position name="plunge" joint="plunge_joint" class="plunge"/>
    <velocity name="cutter_left" joint="cutter_left_joint" class="cutter"/>
    <velocity name="cutter_right" joint="cutter_right_joint" class="cutter"/>
    <position name="guide_crank" joint="guide_crank_joint" class="guide_crank"/>
    <position name="door" joint="door_joint" class="door"/>
  </actuator>

  <keyframe>
    <!-- sampling pose: boom pitched down, plunge retracted, guide open, door folded open -->
    <key name="home" qpos="0 {pitch_home:g} 0 0 0 0 0 0 3" ctrl="0 {pitch_home:g} 0 0 0 0 3"/>
  </keyframe>

  <sensor>
    <force name="arm_base_ft_force" site="arm_base_ft_site"/>
    <torque name="arm_base_ft_torque" site="arm_base_ft_site"/>
    <force name="rasp_ft_force" site="rasp_ft_site"/>
    <torque name="rasp_ft_torque" site="rasp_ft_site"/>
    <jointpos name="shoulder_yaw_pos" joint="shoulder_yaw_joint"/>
    <jointpos name="shoulder_pitch_pos" joint="shoulder_pitch_joint"/>
    <jointpos name="plunge_pos" joint="plunge_joint"/>
    <jointvel name="cutter_left_vel" joint="cutter_left_joint"/>
    <jointvel name="cutter_right_vel" joint="cutter_right_joint"/>
    <jointpos name="guide_crank_pos" joint="guide_crank_joint"/>
    <jointpos name="door_pos" joint="door_joint"/>
  </sensor>
</mujoco>
"""


def dual_rasp_scene_xml(robot_file: str = "dual_rasp_arm.xml", gravity_mps2: float = 0.113) -> str:
    """Scene: the arm base on a 1.2 m deck (as lander3's), terrain plane, Enceladus gravity."""
    return _scene_xml(
        f"{robot_file[:-4]} scene", robot_file,
        f"""<!-- Enceladus (table 4.30: [9.81, 0.113] m/s^2) -->
  <option gravity="0 0 {-gravity_mps2:g}"/>""",
        statistic='center="1.6 0 0.4" extent="1.5"', azimuth_deg=150, light_height_m=4,
        terrain="""<!-- the arm base stands on the deck 1.2 m up (lander3: deck top); terrain below -->
    <geom name="terrain" type="plane" size="4 4 0.1" pos="0 0 -1.2" material="terrain"/>""")


def _scene_xml(model_name: str, robot_file: str, gravity_xml: str, *, statistic: str,
               azimuth_deg: int, light_height_m: int, terrain: str) -> str:
    """The scene file shared by the landers and the Dual-Rasp arm: the robot included, gravity,
    camera, checker terrain material, a sun and the terrain geom."""
    return f"""<mujoco model="{model_name}">
  <!-- Generated by models/build_assets.py from twin/model_builders.py; do not edit. -->
  <include file="{robot_file}"/>

  {gravity_xml}

  <statistic {statistic}/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="{azimuth_deg}" elevation="-20"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.55 0.55 0.6" rgb2="0.45 0.45 0.5"
      width="300" height="300" mark="edge" markrgb="0.2 0.2 0.2"/>
    <material name="terrain" texture="grid" texrepeat="8 8" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 {light_height_m}" dir="0 0 -1" directional="true"/>
    {terrain}
  </worldbody>
</mujoco>
"""


# --------------------------------------------------------------------------------------------
# Lander with an arm on its deck (the reaction path of the twin: tool -> arm -> lander -> pads)


def _quiet_attach() -> None:
    """Silence MjSpec.attach's notes: names and classes are made distinct before attaching, and
    the meshes of a child without an asset dict are resolved from its absolute mesh directory."""
    warnings.filterwarnings("ignore", message="Attaching a spec with an empty prefix")
    warnings.filterwarnings("ignore", message="Attaching a child without asset dict")


ARMS = {"dual_rasp_arm": "dual_rasp_arm/dual_rasp_arm.xml", "ibarm": "ibarm/ibarm.xml"}


def _child_spec(relative: str) -> tuple[mujoco.MjSpec, list[float], list[float]]:
    """Spec of a models/ file with its visual/collision classes prefixed by the model name,
    its mesh directory made absolute and its home keyframe removed (returned as qpos, ctrl)."""
    path = MODELS_DIR / relative
    stem = path.stem
    # the generated arm comes from its template, so one generator run is self-consistent
    text = dual_rasp_arm_xml() if stem == "dual_rasp_arm" else path.read_text()
    for cls in ("visual", "collision"):
        text = text.replace(f'class="{cls}"', f'class="{stem}_{cls}"')
    spec = mujoco.MjSpec.from_string(text)
    spec.meshdir = str(path.parent / "assets")
    key = spec.key("home")
    home = (list(key.qpos), list(key.ctrl))
    spec.delete(key)
    return spec, *home


def lander_with_arm_spec(*, legs: int = 3, arm: str = "dual_rasp_arm", gravity_mps2: float = 0.113,
                         slope_deg: tuple[float, float] = (0.0, 0.0), **lander_params
                         ) -> mujoco.MjSpec:
    """Lander scene with `arm` ("dual_rasp_arm" or "ibarm") attached at ``arm_base_site``.

    The arm's mass adds to the lander's `mass_kg`. The timestep is the finer of the two models';
    the ``home`` key combines the lander's rest pose with the arm's home pose.
    """
    if arm not in ARMS:
        raise InputError("twin.arm", f"unknown arm {arm!r}; known: {', '.join(ARMS)}")
    if legs not in (3, 4):
        raise InputError("lander.legs", f"must be 3 or 4, got {legs!r}")
    body_radius = float(mistral.body_radius_m(
        legs, lander_params.get("body_side_m", 1.0), lander_params.get("leg_projection_m", 0.5),
        lander_params.get("footpad_diameter_m", 0.3)))
    deck = stl_bytes("lander_deck", {"n_sides": 2 * legs, "circumradius_m": body_radius,
                                     "thickness_m": lander_params.get("deck_thickness_m", 0.4)})
    spec = mujoco.MjSpec.from_string(
        lander_scene_xml(legs=legs, gravity_mps2=gravity_mps2, slope_deg=slope_deg),
        include={f"lander{legs}.xml": lander_xml(legs=legs, **lander_params).encode()},
        assets={f"lander{legs}_deck.stl": deck})
    child, arm_qpos, arm_ctrl = _child_spec(ARMS[arm])
    lander_key = spec.key("home")
    qpos = list(lander_key.qpos)
    spec.option.timestep = child.option.timestep = min(spec.option.timestep,
                                                       child.option.timestep)
    with warnings.catch_warnings():
        _quiet_attach()
        spec.attach(child, site=spec.site("arm_base_site"), prefix="")
    spec.modelname = f"lander{legs} with {arm}"
    lander_key.qpos = qpos + arm_qpos
    lander_key.ctrl = arm_ctrl
    return spec


def lander_with_arm_model(**params) -> mujoco.MjModel:
    """Compiled :func:`lander_with_arm_spec` (same parameters)."""
    spec = lander_with_arm_spec(**params)
    with warnings.catch_warnings():
        _quiet_attach()
        return spec.compile()


def lander_with_arm_scene_xml(legs: int = 3, arm: str = "dual_rasp_arm") -> str:
    """Flattened default lander-with-arm scene for models/lander<legs>/ (mesh paths relative)."""
    spec = lander_with_arm_spec(legs=legs, arm=arm)
    spec.comment = (f" Generated by models/build_assets.py (twin.model_builders."
                    f"lander_with_arm_scene_xml): lander{legs}.xml with ../{ARMS[arm]} attached "
                    "at arm_base_site; do not edit. ")
    with warnings.catch_warnings():
        _quiet_attach()
        spec.compile()
        arm_dir = ARMS[arm].split("/")[0]
        for mesh in spec.meshes:
            if not mesh.file.startswith("lander"):
                mesh.file = f"../../{arm_dir}/assets/{Path(mesh.file).name}"
        return spec.to_xml()


# --------------------------------------------------------------------------------------------


def dual_rasp_variants() -> dict[str, dict]:
    """File stem -> parameters of the Dual-Rasp arm variants (sibling files in models/)."""
    variants = {"dual_rasp_arm": {}, "dual_rasp_arm_45deg": {"inclination_deg": 45.0}}
    for kind in geometry.RETENTION_KINDS[1:]:
        variants[f"dual_rasp_arm_{kind}"] = {"retention": kind}
    return variants


def generated_files() -> dict[str, bytes]:
    """Every generated file under models/ (relative path -> bytes): assets, variants, scenes."""
    files = {rel: stl_bytes(part, params) for rel, (part, params) in ASSETS.items()}
    for legs in (3, 4):
        files[f"lander{legs}/lander{legs}.xml"] = lander_xml(legs=legs).encode()
        files[f"lander{legs}/scene.xml"] = lander_scene_xml(legs=legs).encode()
        # fig. 2.23 design point: 10 deg slope, the arm pushing downhill (gamma_g < 0)
        files[f"lander{legs}/scene_slope10.xml"] = lander_scene_xml(
            legs=legs, slope_deg=(0.0, -10.0)).encode()
        # the twin's reaction path: the Dual-Rasp arm on the deck at (R_Ax, R_Ay)
        files[f"lander{legs}/scene_dual_rasp.xml"] = lander_with_arm_scene_xml(legs).encode()
    for stem, params in dual_rasp_variants().items():
        files[f"dual_rasp_arm/{stem}.xml"] = dual_rasp_arm_xml(**params).encode()
        suffix = stem[len("dual_rasp_arm"):]
        files[f"dual_rasp_arm/scene{suffix}.xml"] = dual_rasp_scene_xml(f"{stem}.xml").encode()
    files["ultrasonic_scoop/scene.xml"] = ibarm_scoop_scene_xml().encode()
    return files
