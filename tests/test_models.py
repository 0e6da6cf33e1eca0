"""MJCF models: scenes step cleanly, names, layout, regenerated assets, statics and mechanisms."""

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from dem.errors import InputError
from twin import mistral, model_builders

MODELS = Path(__file__).resolve().parent.parent / "models"
SCENES = sorted(MODELS.glob("*/scene*.xml"))
FOLDERS = sorted(p for p in MODELS.iterdir() if p.is_dir() and not p.name.startswith(("_", ".")))
ROBOTS = sorted(p for f in FOLDERS for p in f.glob(f"{f.name}*.xml"))
NAMED = {
    "body": mujoco.mjtObj.mjOBJ_BODY,
    "joint": mujoco.mjtObj.mjOBJ_JOINT,
    "geom": mujoco.mjtObj.mjOBJ_GEOM,
    "site": mujoco.mjtObj.mjOBJ_SITE,
    "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR,
    "sensor": mujoco.mjtObj.mjOBJ_SENSOR,
    "equality": mujoco.mjtObj.mjOBJ_EQUALITY,
}
COUNTS = {"body": "nbody", "joint": "njnt", "geom": "ngeom", "site": "nsite",
          "actuator": "nu", "sensor": "nsensor", "equality": "neq"}


def load(path: Path) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    home = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if home >= 0:
        mujoco.mj_resetDataKeyframe(model, data, home)
    return model, data


def step_for(model, data, seconds: float) -> None:
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)


def warnings(data) -> dict[str, int]:
    return {mujoco.mjtWarning(i).name: data.warning[i].number
            for i in range(mujoco.mjtWarning.mjNWARNING) if data.warning[i].number}


def test_models_are_found():
    assert len(SCENES) >= 12 and {f.name for f in FOLDERS} >= {
        "ibarm", "ultrasonic_scoop", "dual_rasp_arm", "lander3", "lander4"}


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_scene_steps_one_second_without_warnings(scene):
    model, data = load(scene)
    step_for(model, data, 1.0)
    assert warnings(data) == {}
    assert np.isfinite(data.qpos).all() and np.isfinite(data.sensordata).all()


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_element_is_named(scene):
    model = mujoco.MjModel.from_xml_path(str(scene))
    for kind, obj in NAMED.items():
        first = 1 if kind == "body" else 0  # the world body is MuJoCo's own
        unnamed = [i for i in range(first, getattr(model, COUNTS[kind]))
                   if not mujoco.mj_id2name(model, obj, i)]
        assert unnamed == [], f"unnamed {kind} ids {unnamed}"
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home") >= 0


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda p: p.name)
def test_robot_file_compiles_and_steps_alone(robot):
    model, data = load(robot)
    step_for(model, data, 0.1)
    assert warnings(data) == {}


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.name)
def test_each_model_folder_has_its_files(folder):
    assert (folder / f"{folder.name}.xml").is_file()
    assert (folder / "scene.xml").is_file()
    assert (folder / "assets").is_dir()
    assert (folder / "README.md").is_file()


def test_committed_files_equal_a_fresh_generation():
    # Assets come from dem.geometry and variants from twin.model_builders: one source of truth.
    for relative, content in model_builders.generated_files().items():
        path = MODELS / relative
        assert path.is_file(), f"{relative} missing: run python models/build_assets.py"
        assert path.read_bytes() == content, f"{relative} stale: run python models/build_assets.py"


def test_assets_have_the_geometry_vertices():
    import trimesh

    for relative, (part, params) in model_builders.ASSETS.items():
        mesh = trimesh.load(MODELS / relative, file_type="stl")
        fresh = model_builders.geometry.build(part, params)
        # STL stores float32: vertices agree to float32 rounding (relative 6e-8).
        expected = np.unique(fresh.vertices.astype(np.float32), axis=0)
        np.testing.assert_allclose(np.sort(mesh.vertices, axis=0), np.sort(expected, axis=0),
                                   rtol=0, atol=1e-7 * np.abs(fresh.vertices).max())


@pytest.mark.parametrize("legs", [3, 4])
@pytest.mark.parametrize("slope_deg", [(0.0, -10.0), (5.0, -10.0)])
def test_static_lander_on_a_slope_matches_statics(legs, slope_deg):
    model = model_builders.lander_model(legs=legs, slope_deg=slope_deg, footpad_mu=0.5)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    step_for(model, data, 3.0)
    mass = mujoco.mj_getTotalmass(model)
    normal = mass * 0.113 * math.cos(math.radians(slope_deg[0])) * math.cos(
        math.radians(slope_deg[1]))
    touch = sum(data.sensor(f"footpad{n}_touch").data[0] for n in range(1, legs + 1))
    # Rigid-body statics is exact once the lander is at rest (|qvel| < 1e-6 checked); 0.5 % is
    # the brief's bound and leaves room for the soft contacts' residual settling.
    assert np.abs(data.qvel).max() < 1e-6
    assert touch == pytest.approx(normal, rel=5e-3)
    # The split matches MISTRAL's rigid-lander reactions (eq. 2.10-2.12) within 2 % of the sum.
    pads = mistral.footpad_positions_m(legs, 1.0, 0.5, 0.3)
    weight = mistral.weight_N(mass, 0.113, *slope_deg)
    predicted = mistral.footpad_reactions_N(pads, mistral.wrench(weight, np.array([0, 0, 1.0])))
    measured = model_builders.footpad_forces_N(model, data, legs)
    assert np.abs(measured[:, 2] - predicted[:, 2]).max() < 0.02 * normal
    # Footpads hold: tangential forces within the friction cone mu = 0.5.
    assert np.all(np.hypot(measured[:, 0], measured[:, 1]) <= 0.5 * measured[:, 2])


def test_lander_builder_rejects_bad_parameters():
    with pytest.raises(InputError) as err:
        model_builders.lander_model(legs=5)
    assert err.value.path == "lander.legs"
    with pytest.raises(InputError) as err:
        model_builders.lander_model(legs=3, slope_deg=(0.0, 95.0))
    assert err.value.path == "lander.slope_deg.1"


def dual_rasp():
    return load(MODELS / "dual_rasp_arm" / "scene.xml")


def test_four_bar_closes_and_translates_the_guide_over_the_cup():
    model, data = dual_rasp()
    mujoco.mj_forward(model, data)
    start = data.site("guide_mesh_site").xpos.copy()
    rotation = data.site("guide_mesh_site").xmat.copy()
    for angle in (0.3, model_builders.GUIDE_CLOSE_RAD):
        data.actuator("guide_crank").ctrl[0] = angle
        step_for(model, data, 1.0)
        gap = data.site("guide_coupler_site").xpos - data.site("guide_rocker_site").xpos
        assert np.linalg.norm(gap) < 1e-6  # equality `guide_loop` holds the loop closed
    assert data.joint("guide_crank_joint").qpos[0] == pytest.approx(
        model_builders.GUIDE_CLOSE_RAD, abs=1e-3)
    # Parallelogram: the coupler translates by the crank chord 2 l sin(theta / 2) = 60 mm,
    # without turning (error terms: servo offset 1e-3 rad x 60 mm).
    moved = data.site("guide_mesh_site").xpos - start
    assert np.linalg.norm(moved) == pytest.approx(0.060, abs=1e-4)
    np.testing.assert_allclose(data.site("guide_mesh_site").xmat, rotation, atol=1e-4)
    # ... towards the cup: closer to the cup inlet than in the sampling pose.
    inlet = data.site("cup_inlet_site").xpos
    assert np.linalg.norm(data.site("guide_mesh_site").xpos - inlet) < np.linalg.norm(
        start - inlet)


def test_cutters_counter_rotate_at_the_commanded_speed():
    model, data = dual_rasp()
    omega = 2000 * 2 * math.pi / 60  # table 4.30, Enceladus
    data.actuator("cutter_left").ctrl[0] = omega
    data.actuator("cutter_right").ctrl[0] = -omega
    step_for(model, data, 0.2)
    left = data.sensor("cutter_left_vel").data[0]
    right = data.sensor("cutter_right_vel").data[0]
    # Velocity servo time constant armature / kv = 1 ms: after 0.2 s the error is nil.
    assert left == pytest.approx(omega, rel=1e-6) and right == pytest.approx(-omega, rel=1e-6)
    # Parallel axes, opposite spins: counter-rotating.
    axis_l = data.body("cutter_left_link").xmat.reshape(3, 3)[:, 2]
    axis_r = data.body("cutter_right_link").xmat.reshape(3, 3)[:, 2]
    assert axis_l @ axis_r == pytest.approx(1.0)


@pytest.mark.parametrize("stem, inclination", [("dual_rasp_arm", 30.0),
                                               ("dual_rasp_arm_45deg", 45.0)])
def test_cutter_gap_and_inclination(stem, inclination):
    model, data = load(MODELS / "dual_rasp_arm" / f"scene{stem[len('dual_rasp_arm'):]}.xml")
    mujoco.mj_forward(model, data)
    axis = data.body("cutter_left_link").xmat.reshape(3, 3)[:, 2]
    # 1e-6 deg: the files hold 9 significant digits
    assert math.degrees(math.asin(-axis[2])) == pytest.approx(inclination, abs=1e-6)
    # Tooth-tip circles (13 mm) 2 mm apart: axes 15 mm apart (tables 4.3, 4.30).
    between = data.body("cutter_left_link").xpos - data.body("cutter_right_link").xpos
    assert np.linalg.norm(between - (between @ axis) * axis) == pytest.approx(0.015, abs=1e-9)


def test_door_closes_onto_the_cup_rim():
    model, data = dual_rasp()
    data.actuator("door").ctrl[0] = 0.0
    step_for(model, data, 2.0)
    # Closed: the door frame coincides with the rim plane (cup frame z = height).
    door = data.site("door_mesh_site").xmat.reshape(3, 3)
    cup = data.site("cup_mesh_site").xmat.reshape(3, 3)
    assert abs(data.joint("door_joint").qpos[0]) < 2e-3
    np.testing.assert_allclose(door, cup, atol=2e-3)


def test_ibarm_offloading_reduces_the_base_load():
    model, data = load(MODELS / "ibarm" / "scene.xml")
    step_for(model, data, 1.0)
    arm_mass = sum(model.body_mass[model.body(name).id] for name in (
        "base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_ft_link"))
    offload = data.sensor("offload_force").data[0]
    assert offload == pytest.approx(30.0)
    # Statics: the base carries the arm's weight minus the off-loading force (load cell).
    assert data.sensor("base_ft_force").data[2] == pytest.approx(arm_mass * 9.81 - offload,
                                                               rel=1e-4)


def test_scoop_wrist_drives_the_scooping_arc():
    model, data = load(MODELS / "ultrasonic_scoop" / "scene.xml")
    mujoco.mj_forward(model, data)
    axis_point = data.body("scoop_link").xpos.copy()
    before = data.site("scoop_site").xpos - axis_point
    data.actuator("scoop_wrist").ctrl[0] = math.radians(17)  # scooping span (table 4.38)
    step_for(model, data, 1.0)
    after = data.site("scoop_site").xpos - data.body("scoop_link").xpos
    # The scoop turns about the wrist axis on a circle of its own radius (§3.6).
    assert np.linalg.norm(after) == pytest.approx(np.linalg.norm(before), rel=1e-9)
    turned = math.degrees(math.acos(before @ after / (before @ before)))
    assert turned == pytest.approx(17.0, abs=0.1)
    assert np.linalg.norm(data.body("scoop_link").xpos - axis_point) < 1e-3


def test_lander_carrying_the_dual_rasp_arm_rests_on_its_footpads():
    model = model_builders.lander_with_arm_model(legs=3, arm="dual_rasp_arm",
                                                 slope_deg=(0.0, -10.0))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    step_for(model, data, 2.0)
    assert warnings(data) == {}
    assert data.joint("shoulder_pitch_joint").qpos[0] == pytest.approx(0.553, abs=1e-3)
    # Lander + arm weight reaches the ground through the pads (0.5 %: as the bare lander).
    total = mujoco.mj_getTotalmass(model) * 0.113 * math.cos(math.radians(10))
    forces = model_builders.footpad_forces_N(model, data, 3)
    assert forces[:, 2].sum() == pytest.approx(total, rel=5e-3)


@pytest.mark.parametrize("params, scene", [({"inclination_deg": 45.0}, "scene_45deg.xml"),
                                           ({"retention": "grid"}, "scene_grid.xml")])
def test_in_memory_builder_equals_the_committed_variant(params, scene):
    built = model_builders.dual_rasp_model(**params)
    committed = mujoco.MjModel.from_xml_path(str(MODELS / "dual_rasp_arm" / scene))
    np.testing.assert_array_equal(built.body_pos, committed.body_pos)
    np.testing.assert_array_equal(built.body_mass, committed.body_mass)
    np.testing.assert_array_equal(built.opt.gravity, committed.opt.gravity)


@pytest.mark.parametrize("scene, part, mesh_site, geom", [
    ("dual_rasp_arm/scene.xml", "dual_rasp_arm/assets/dual_rasp_cutter.stl",
     "cutter_left_mesh_site", "cutter_left_visual"),
    ("dual_rasp_arm/scene.xml", "dual_rasp_arm/assets/ellipsoidal_guide.stl",
     "guide_mesh_site", "guide_visual"),
    ("dual_rasp_arm/scene.xml", "dual_rasp_arm/assets/collection_cup_none.stl",
     "cup_mesh_site", "cup_visual"),
    ("dual_rasp_arm/scene.xml", "dual_rasp_arm/assets/cup_door.stl",
     "door_mesh_site", "door_visual"),
    ("ultrasonic_scoop/scene.xml", "ultrasonic_scoop/assets/curved_scoop.stl", "scoop_site", None),
])
def test_mesh_sites_carry_the_dem_mesh_frame(scene, part, mesh_site, geom):
    # The DEM places the dem.geometry mesh at the site's pose: it must land where MuJoCo draws it
    # (MuJoCo re-centres mesh geoms on their centre of mass, so the geom frame is not the mesh's).
    import trimesh
    from scipy.spatial import cKDTree

    model, data = load(MODELS / scene)
    mujoco.mj_forward(model, data)
    if geom is None:  # the scoop's mesh frame is its body frame
        geom, frame = "scoop_visual", data.body("scoop_link")
    else:
        frame = data.site(mesh_site)
    local = trimesh.load(MODELS / part, file_type="stl").vertices
    placed = frame.xpos + local @ frame.xmat.reshape(3, 3).T
    g = data.geom(geom)
    mesh_id = model.geom_dataid[g.id]
    start, count = model.mesh_vertadr[mesh_id], model.mesh_vertnum[mesh_id]
    drawn = g.xpos + model.mesh_vert[start:start + count] @ g.xmat.reshape(3, 3).T
    distance, _ = cKDTree(drawn).query(placed)
    assert distance.max() < 1e-6  # float32 STL vertices


def test_tool_masses_come_from_the_geometry():
    # One source of truth: MuJoCo's mass of each mesh body = Al 6061 density x mesh volume.
    model = mujoco.MjModel.from_xml_path(str(MODELS / "dual_rasp_arm" / "scene.xml"))
    for body, asset in (("cutter_left_link", "dual_rasp_arm/assets/dual_rasp_cutter.stl"),
                        ("cup_link", "dual_rasp_arm/assets/collection_cup_none.stl"),
                        ("door_link", "dual_rasp_arm/assets/cup_door.stl")):
        part, params = model_builders.ASSETS[asset]
        volume = model_builders.geometry.build(part, params).volume
        # float32 vertices in the STL: relative 1e-5 on a volume
        assert model.body(body).mass[0] == pytest.approx(2700 * volume, rel=1e-5)


def test_coupled_shape_parameters_reach_the_mjcf_mesh():
    # One shape for MuJoCo and DEM: a --set on the cup's plate length rebuilds the MJCF cup mesh
    # (mass = density x volume of the reshaped part) and leaves an unchanged scenario's model
    # exactly the committed file's.
    from twin.scenario import load_raw, validate
    from twin.twin_run import build_model

    name = "dual_rasp_retention_labyrinth3_ci_steady"
    key = "twin.coupling.bodies.3.params.labyrinth_top_length_fraction"
    default = validate(load_raw(name)).blocks["twin"]
    varied = validate(load_raw(name, [f"{key}=0.25"])).blocks["twin"]
    assert varied.coupling.bodies[3].body == "cup_link"
    committed = mujoco.MjModel.from_xml_path(str(MODELS / "dual_rasp_arm" /
                                                 "scene_labyrinth3.xml"))
    unchanged = build_model(default.model, bodies=default.coupling.bodies)
    assert unchanged.body("cup_link").mass[0] == committed.body("cup_link").mass[0]
    reshaped = build_model(varied.model, bodies=varied.coupling.bodies)
    part, params = model_builders.ASSETS["dual_rasp_arm/assets/collection_cup_labyrinth3.stl"]
    volume = model_builders.geometry.build(
        part, {**params, "labyrinth_top_length_fraction": 0.25}).volume
    mass = reshaped.body("cup_link").mass[0]
    assert mass == pytest.approx(2700 * volume, rel=1e-5)  # float32 vertices, as above
    # a 5.9 mm shorter tilted plate: a few % of the cup's mass, far beyond the 1e-5
    assert abs(mass / committed.body("cup_link").mass[0] - 1) > 0.01


def test_coupled_meshes_shared_with_other_parameters_are_refused():
    from twin.scenario import load_raw, validate
    from twin.twin_run import build_model

    raw = load_raw("dual_rasp_retention_labyrinth3_ci_steady")
    bodies = raw["twin"]["coupling"]["bodies"]
    assert [b["body"] for b in bodies[:2]] == ["cutter_left_link", "cutter_right_link"]
    bodies[0]["params"] = {"n_teeth": 4}  # both cutters' geoms use one MJCF mesh
    twin = validate(raw).blocks["twin"]
    with pytest.raises(InputError, match="shared with another coupled body"):
        build_model(twin.model, bodies=twin.coupling.bodies)


@pytest.mark.parametrize("legs", [3, 4])
def test_footpads_sit_where_mistral_puts_them(legs):
    params = dict(body_side_m=1.2, leg_projection_m=0.7, footpad_diameter_m=0.4)
    model = model_builders.lander_model(legs=legs, **params)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    expected = mistral.footpad_positions_m(legs, params["body_side_m"], params["leg_projection_m"],
                                           params["footpad_diameter_m"])
    for n in range(legs):
        centre = data.geom(f"footpad{n + 1}_geom").xpos
        radius = model.geom(f"footpad{n + 1}_geom").size[0]
        np.testing.assert_allclose(centre - [0, 0, radius], expected[n], atol=1e-6)


def test_wrist_sensor_carries_the_tool():
    model, data = load(MODELS / "ultrasonic_scoop" / "scene.xml")
    step_for(model, data, 1.0)
    # At rest the wrist sensor holds up its own link and the tool: the subtree weight.
    subtree = model.body_subtreemass[model.body("wrist_ft_link").id]
    tool = model.body_subtreemass[model.body("scoop_mount_link").id]
    assert tool > 0.5  # the scoop tool hangs below the sensor
    force = data.sensor("wrist_ft_force").data
    assert np.linalg.norm(force) == pytest.approx(subtree * 9.81, rel=1e-4)
