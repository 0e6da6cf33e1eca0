"""MuJoCo–DEM coupling: frames, load transfer, servo tracking, bit-exactness, momentum balance."""

import math

import mujoco
import numpy as np
import pytest

from dem.errors import InputError
from dem.schema import load
from tests.test_disturbances import spectrum_peak
from twin.coupling import Coupler, CouplingConfig, ServoDrive, substep_ratio
from twin.disturbances import TABLE_4_41, DisturbanceConfig, DisturbanceModel
from twin.motions import MotionPlan, Phase

ARM_XML = """
<mujoco>
  <compiler angle="radian"/>
  <option integrator="implicitfast" timestep="5e-4" gravity="0 0 -0.981"/>
  <worldbody>
    <body name="upper_arm_link" pos="0 0 0.3">
      <joint name="shoulder_joint" axis="0 1 0" range="-3 3"/>
      <geom name="upper_arm" type="capsule" fromto="0 0 0 0.25 0 0" size="0.02" mass="1"/>
      <body name="forearm_link" pos="0.25 0 0">
        <joint name="elbow_joint" axis="0 1 0" range="-3 3"/>
        <geom name="forearm" type="capsule" fromto="0 0 0 0.25 0 0" size="0.015" mass="0.5"/>
        <body name="scoop_link" pos="0.25 0 0" quat="0.9239 0 0.3827 0">
          <joint name="wrist_joint" axis="0 1 0" range="-3 3"/>
          <geom name="scoop" type="box" pos="0.03 0 0.01" size="0.01 0.004 0.003" mass="0.05"/>
          <site name="attachment_site" pos="0.02 0.001 0.005" quat="0.7071 0.7071 0 0"/>
        </body>
      </body>
    </body>
    <body name="cutter_link" pos="0.6 0 0.1">
      <joint name="cutter_joint" axis="1 0 0"/>
      <geom name="cutter" type="cylinder" size="0.0035 0.015" euler="0 90 0" mass="0.01"/>
    </body>
  </worldbody>
  <actuator>
    <position name="shoulder" joint="shoulder_joint" kp="100"/>
    <position name="elbow" joint="elbow_joint" kp="100"/>
    <position name="wrist" joint="wrist_joint" kp="100"/>
    <position name="cutter" joint="cutter_joint" kp="1"/>
  </actuator>
  <keyframe><key name="home" qpos="0.6 -1.4 0.3 0"/></keyframe>
</mujoco>
"""

COUPLED = {"bodies": [{"mesh": "scoop", "body": "scoop_link", "site": "attachment_site"},
                      {"mesh": "cutter", "body": "cutter_link"}]}


class ConstantWrenchSim:
    """Stand-in DEM exposing the Simulation coupling API with a fixed wrench per mesh."""

    def __init__(self, dt_s, wrenches):
        self.dt_s, self.wrenches, self.mesh_names = dt_s, wrenches, list(wrenches)
        self.motion, self.steps = {}, 0

    def set_mesh_motion(self, name, *motion):
        self.motion[name] = [np.array(m) for m in motion]

    def step(self, n_steps=1):
        self.steps += n_steps

    def mesh_wrench(self, name):
        return self.wrenches[name]


def arm():
    model = mujoco.MjModel.from_xml_string(ARM_XML)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    return model, data


def plan_for(model, phases):
    initial = model.key_qpos[0] if model.nkey else None
    return MotionPlan(model, load(list[Phase], phases, "twin.motions"), initial_qpos=initial)


def test_non_integer_substep_ratio_is_refused_with_both_values():
    assert substep_ratio(1e-4, 1e-6) == 100
    with pytest.raises(InputError) as err:
        substep_ratio(1e-4, 3e-6)
    assert "0.0001" in err.value.message and "3e-06" in err.value.message
    model, data = arm()
    with pytest.raises(InputError, match="integer multiple"):
        Coupler(model, data, load(CouplingConfig, COUPLED), sim=ConstantWrenchSim(3e-4, {}))


def test_mesh_frames_match_mujoco_sites_and_xbody_velocity():
    model, data = arm()
    data.qpos[:] = [0.3, -0.7, 0.4, 1.0]
    data.qvel[:] = [0.5, -1.2, 2.0, 200.0]
    coupler = Coupler(model, data, load(CouplingConfig, COUPLED))
    mujoco.mj_step1(model, data)
    position, quaternion, velocity, omega = coupler.frames()
    site = model.site("attachment_site").id
    np.testing.assert_allclose(position[0], data.site_xpos[site], atol=1e-15)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, quaternion[0])
    np.testing.assert_allclose(rotation, data.site_xmat[site], atol=1e-12)
    for i, (kind, obj) in enumerate([(mujoco.mjtObj.mjOBJ_SITE, site),
                                     (mujoco.mjtObj.mjOBJ_XBODY, model.body("cutter_link").id)]):
        expected = np.zeros(6)
        mujoco.mj_objectVelocity(model, data, kind, obj, expected, 0)
        np.testing.assert_allclose(omega[i], expected[:3], atol=1e-12)
        np.testing.assert_allclose(velocity[i], expected[3:], atol=1e-12)


def test_particle_wrench_enters_as_the_same_load_at_the_mesh_origin():
    model, data = arm()
    data.qpos[:] = [0.3, -0.7, 0.4, 1.0]
    wrenches = {"scoop": (np.array([0.3, -0.2, 1.5]), np.array([0.01, 0.02, -0.03])),
                "cutter": (np.array([0.0, 0.4, -0.1]), np.array([0.002, 0.0, 0.001]))}
    sim = ConstantWrenchSim(5e-5, wrenches)
    coupler = Coupler(model, data, load(CouplingConfig, COUPLED), sim=sim)
    mujoco.mj_step1(model, data)
    position = coupler.frames()[0]
    coupler._exchange()
    assert sim.steps == 10
    expected = np.zeros(model.nv)
    for i, name in enumerate(["scoop", "cutter"]):
        body = coupler.body_ids[i]
        mujoco.mj_applyFT(model, data, *wrenches[name], position[i], body, expected)
    got = np.zeros(model.nv)
    for body in coupler.body_ids:
        mujoco.mj_applyFT(model, data, data.xfrc_applied[body, :3], data.xfrc_applied[body, 3:],
                          data.xipos[body], body, got)
    # Same generalized force as the wrench applied at the mesh origin: round-off only.
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


def test_run_without_particles_equals_plain_mujoco_bit_for_bit():
    phases = [{"type": "rotate", "name": "deposit", "joint": "wrist", "angle_deg": 40,
               "rate_degps": 5, "ramp_s": 0.5},
              {"type": "spin", "name": "spin", "joint": "cutter", "speed_rpm": 2000,
               "duration_s": 1.0, "start_s": 0.0}]
    cfg = load(CouplingConfig, {**COUPLED, "servo_frequency_hz": 100.0})
    model, data = arm()
    drive = ServoDrive(model, data, plan_for(model, phases), cfg)
    coupler = Coupler(model, data, cfg, drive=drive)
    plain_model, plain = arm()
    ServoDrive(plain_model, plain, plan_for(plain_model, phases), cfg)
    for _ in range(2000):
        coupler.step()
        drive.apply(plain_model, plain, plain.time)
        mujoco.mj_step(plain_model, plain)
    assert np.array_equal(data.qpos, plain.qpos) and np.array_equal(data.qvel, plain.qvel)
    assert np.array_equal(data.sensordata, plain.sensordata)


def test_servo_tracks_plunge_like_rotation_and_2000_rpm_spin():
    phases = [{"type": "rotate", "name": "deposit", "joint": "wrist", "angle_deg": 40,
               "rate_degps": 5, "ramp_s": 0.5},
              {"type": "spin", "name": "spin", "joint": "cutter", "speed_rpm": 2000,
               "duration_s": 1.0, "ramp_s": 0.2, "start_s": 0.0}]
    model, data = arm()
    plan = plan_for(model, phases)
    cfg = load(CouplingConfig, {"servo_frequency_hz": 100.0})
    drive = ServoDrive(model, data, plan, cfg, held_joints=["shoulder_joint", "elbow_joint"])
    coupler = Coupler(model, data, cfg, drive=drive)
    errors = []
    while data.time < 9.0:
        coupler.step()
        q, qd, _ = plan.evaluate(data.time)
        errors.append(np.abs(data.qpos[plan.qpos_adr] - q))
    errors = np.array(errors)
    # 100 Hz servo with feed-forward: the gravity sag of the wrist (m g l / kp) and the one-step
    # lag of the 209 rad/s cutter (ω dt = 0.1 rad is the scale; we demand < 1 %% of it).
    assert errors[:, plan.joint_names.index("wrist_joint")].max() < math.radians(0.05)
    assert errors[:, plan.joint_names.index("cutter_joint")].max() < 1e-3
    assert data.qvel[3] == pytest.approx(0.0, abs=1e-6)


def ibarm_scoop():
    """IBARM with the ultrasonic scoop (models helper), at a 0.5 ms step for the 100 Hz servos."""
    from twin.twin_run import REPO_DIR

    model = mujoco.MjModel.from_xml_path(str(REPO_DIR / "models/ultrasonic_scoop/scene.xml"))
    model.opt.timestep = 5e-4
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    return model, data


RIGS = {  # model, deposit joint, displaced site, disturbance joints, held joints
    "test_arm": (arm, "wrist", "attachment_site", ["shoulder_joint", "elbow_joint", "wrist_joint"],
                 ["shoulder_joint", "elbow_joint"]),
    "ibarm_scoop": (ibarm_scoop, "scoop_wrist", "scoop_site",
                    ["shoulder_pitch_joint", "elbow_joint", "scoop_wrist_joint"],
                    ["shoulder_yaw_joint", "shoulder_pitch_joint", "elbow_joint"]),
}


@pytest.fixture(scope="module", params=list(RIGS))
def deposit_site_z(request):
    """Site position during a deposit rotation, with and without disturbances, per gravity."""
    make, joint, site_name, moved, held = RIGS[request.param]
    phases = [{"type": "rotate", "name": "deposit", "joint": joint, "angle_deg": 40,
               "rate_degps": 5, "ramp_s": 0.5}]
    table = {"phases": {"deposit": TABLE_4_41["deposit"]}, "enabled": True}
    runs = {}
    for g_fraction in (1.0, 0.1, 0.01, None):
        model, data = make()
        model.opt.gravity[:] = [0, 0, -9.81 * (g_fraction or 1.0)]
        plan = plan_for(model, phases)
        disturbance = None
        if g_fraction is not None:
            disturbance = DisturbanceModel(load(DisturbanceConfig, table), plan.windows,
                                           9.81 * g_fraction)
        cfg = load(CouplingConfig, {"servo_frequency_hz": 100.0})
        drive = ServoDrive(model, data, plan, cfg, disturbance, site_name, moved, held)
        coupler = Coupler(model, data, cfg, drive=drive)
        z = []
        site = model.site(site_name).id
        for _ in range(int(8.5 / model.opt.timestep)):
            coupler.step()
            z.append(data.site_xpos[site].copy())
        runs[g_fraction] = np.array(z)
    return runs, plan.window("deposit"), model.opt.timestep


@pytest.mark.parametrize("g_fraction, peak_mm, freq_ratio", [
    (1.0, 0.30, 1.0), (0.1, 3.0, 0.316), (0.01, 30.0, 0.1)])
def test_simulated_tool_site_shows_gravity_scaled_disturbance(deposit_site_z, g_fraction,
                                                              peak_mm, freq_ratio):
    runs, window, dt = deposit_site_z
    t = dt * np.arange(1, len(runs[None]) + 1)
    plateau = (t > window.start_s + 0.5) & (t < window.end_s - 0.5)
    # Subtracting the undisturbed 1 g run isolates the disturbance; the servos' gravity sag
    # differs between gravities by a slowly varying ~0.05 mm that the mean removal and the
    # window push far below the disturbance line.
    base = runs[None]
    f1, _ = spectrum_peak((runs[1.0] - base)[plateau, 2], dt)
    f, amplitude = spectrum_peak((runs[g_fraction] - base)[plateau, 2], dt)
    fx, amplitude_x = spectrum_peak((runs[g_fraction] - base)[plateau, 0], dt)
    # Eq. 4.32 closed form 0.304 / 3.04 / 30.4 mm (quoted 0.30 / 3.0 / 30). The servo lag is
    # < 0.2 %; the first-order Jacobian realisation adds ~ (offset / link length) x offset:
    # negligible up to 3 mm, 2 % for the 30 mm swing on 0.25 m links, hence 1 % / 3 %.
    closed_form = 0.015 * 9.81 / (2 * np.pi * 3.5) ** 2 / g_fraction
    tolerance = 0.01 if g_fraction >= 0.1 else 0.03
    assert amplitude == pytest.approx(closed_form, rel=tolerance)
    assert amplitude_x == pytest.approx(closed_form, rel=tolerance)
    assert amplitude * 1e3 == pytest.approx(peak_mm, rel=0.03)
    assert f / f1 == pytest.approx(freq_ratio, rel=0.01)
    assert f1 == pytest.approx(3.5, rel=0.01)


def test_twin_run_records_time_series(tmp_path):
    from twin.twin_run import run_twin_scenario

    model_file = tmp_path / "arm.xml"
    model_file.write_text(ARM_XML)
    raw = {"kind": "twin", "name": "arm", "twin": {
        "model": {"file": str(model_file)},
        "hold_joints": ["shoulder_joint", "elbow_joint"],
        "motions": [{"type": "rotate", "name": "deposit", "joint": "wrist", "angle_deg": 40,
                     "rate_degps": 5, "ramp_s": 0.5}],
        "coupling": {"servo_frequency_hz": 100.0, "record_every": 10},
        "effects": {"disturbances": {"enabled": True, "phases": {"deposit": TABLE_4_41["deposit"]},
                                     "joints": ["shoulder_joint", "elbow_joint", "wrist_joint"]}},
    }}
    results = run_twin_scenario(raw, tmp_path, seed=0)
    series = np.load(tmp_path / "timeseries.npz")
    # 8.5 s of 5e-4 s steps recorded every 10th step.
    assert results["mujoco_steps"] == 17000 and series["time_s"].size == 1700
    wrist = series["joint.wrist_joint.qpos"]
    assert wrist[-1] - wrist[0] == pytest.approx(math.radians(40), abs=math.radians(0.1))
    # The model's gravity (0.1 g) scales the disturbance: deposit line at 3.5 Hz x sqrt(0.1).
    assert results["disturbance"]["frequency_hz"]["deposit"] == pytest.approx(3.5 * 0.1**0.5)
    raw["twin"]["effects"]["disturbances"]["phases"] = {"digging": TABLE_4_41["deposit"]}
    with pytest.raises(InputError, match="no motion phase named 'digging'"):
        run_twin_scenario(raw, tmp_path)


CUTTER_PASS_XML = """
<mujoco>
  <compiler angle="radian"/>
  <option integrator="implicitfast" timestep="1e-4" gravity="0 0 0"/>
  <worldbody>
    <body name="cutter_link" pos="-0.009 0 0">
      <joint name="feed_joint" type="slide" axis="1 0 0"/>
      <joint name="cutter_joint" axis="0 0 1"/>
      <geom name="cutter" type="cylinder" pos="0 0 0.015" size="0.0035 0.015" mass="0.01"/>
    </body>
  </worldbody>
  <actuator>
    <position name="feed" joint="feed_joint" kp="1"/>
    <position name="cutter" joint="cutter_joint" kp="1"/>
  </actuator>
</mujoco>
"""


def cutter_pass_dem(positions):
    return {
        "gravity_mps2": [0.0, 0.0, 0.0], "dt_s": 2e-6,
        "materials": {
            "ysz": {"youngs_modulus_Pa": 1e8, "poisson_ratio": 0.35, "density_kgm3": 3000},
            "al6061": {"youngs_modulus_Pa": 6.89e10, "poisson_ratio": 0.33, "density_kgm3": 2700}},
        "pairs": [  # table 4.32 (YSZ)
            {"materials": ["ysz", "ysz"], "restitution": 0.5, "static_friction": 0.5,
             "rolling_friction": 0.005},
            {"materials": ["ysz", "al6061"], "restitution": 0.6424, "static_friction": 0.154,
             "rolling_friction": 0.005}],
        "particles": {"explicit": [{"material": "ysz", "radius_m": 5e-4, "position_m": list(p)}
                                   for p in positions]},
    }


def coupled_cutter(positions, duration_s):
    """Cutter spinning at 2000 RPM fed 18 mm along x through `positions`; returns the pieces."""
    from dem import geometry
    from dem.simulation import Simulation

    sim = Simulation.from_dict(cutter_pass_dem(positions))
    mesh = geometry.dual_rasp_cutter()
    sim.add_mesh("cutter", mesh.vertices, mesh.faces, "al6061")
    model = mujoco.MjModel.from_xml_string(CUTTER_PASS_XML)
    data = mujoco.MjData(model)
    plan = plan_for(model, [
        {"type": "spin", "name": "spin", "joint": "cutter", "speed_rpm": 2000,
         "duration_s": duration_s, "ramp_s": 0.0, "start_s": 0.0},
        {"type": "translate", "name": "pass", "joint": "feed", "distance_m": 0.018,
         "speed_mps": 0.3, "ramp_s": 0.005, "start_s": 0.0}])
    cfg = load(CouplingConfig, {"bodies": [{"mesh": "cutter", "body": "cutter_link"}]})
    coupler = Coupler(model, data, cfg, ServoDrive(model, data, plan, cfg), sim)
    return sim, model, data, coupler


def test_cutter_pass_conserves_momentum_between_particles_and_tool():
    rng = np.random.default_rng(0)
    points = []
    while len(points) < 16:
        p = rng.uniform([-0.002, -0.004, 0.004], [0.004, 0.004, 0.026])
        if all(np.linalg.norm(p - q) > 1.2e-3 for q in points):
            points.append(p)
    sim, model, data, coupler = coupled_cutter(points, 0.08)
    momentum_0 = (sim.state.mass_kg[:, None] * sim.state.velocity_mps).sum(axis=0)
    for _ in range(800):  # 0.08 s: the cutter passes through and leaves the cloud behind
        coupler.step()
    assert np.all(coupler.wrench == 0.0), "the pass must end out of contact"
    momentum = (sim.state.mass_kg[:, None] * sim.state.velocity_mps).sum(axis=0)
    received = momentum - momentum_0
    applied = coupler.applied_impulse_Ns
    # Zero gravity, no other walls: the particles' momentum changes only through the cutter.
    # 1 % (the bound); the averaged wrench and velocity Verlet differ only by the
    # half-kicks at the ends of the pass, which are out of contact.
    assert np.linalg.norm(received) > 1e-7  # the pass did hit particles
    np.testing.assert_allclose(received, -applied, rtol=0, atol=0.01 * np.linalg.norm(received))


def test_run_with_untouched_particles_equals_plain_mujoco_bit_for_bit():
    sim, model, data, coupler = coupled_cutter([[0.2, 0.2, 0.2]], 0.01)
    plain_model = mujoco.MjModel.from_xml_string(CUTTER_PASS_XML)
    plain = mujoco.MjData(plain_model)
    drive = coupler.drive
    ServoDrive(plain_model, plain, drive.plan, coupler.config)
    for _ in range(100):
        coupler.step()
        drive.apply(plain_model, plain, plain.time)
        mujoco.mj_step(plain_model, plain)
    assert sim.time_s == pytest.approx(data.time, rel=1e-12)
    assert np.array_equal(data.qpos, plain.qpos) and np.array_equal(data.qvel, plain.qvel)


def test_lander_loaded_through_the_arm_rests_on_its_footpads_in_equilibrium():
    from twin.model_builders import lander_with_arm_model

    model = lander_with_arm_model(legs=3, arm="dual_rasp_arm", gravity_mps2=0.113,
                                  slope_deg=(0.0, -10.0))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    arm_joints = ["shoulder_yaw_joint", "shoulder_pitch_joint", "plunge_joint",
                  "cutter_left_joint", "cutter_right_joint", "guide_crank_joint", "door_joint"]
    load_N = np.array([0.5, -0.3, -2.0])  # a plunge reaction of the order of table 4.30 runs
    sim = ConstantWrenchSim(2e-5, {"cutter_left": (load_N / 2, np.zeros(3)),
                                   "cutter_right": (load_N / 2, np.zeros(3))})
    cfg = load(CouplingConfig, {
        "bodies": [{"mesh": "cutter_left", "body": "cutter_left_link"},
                   {"mesh": "cutter_right", "body": "cutter_right_link"}],
        "footpad_geoms": ["footpad1_geom", "footpad2_geom", "footpad3_geom"]})
    drive = ServoDrive(model, data, plan_for(model, []), cfg, held_joints=arm_joints)
    coupler = Coupler(model, data, cfg, drive, sim)
    for _ in range(int(1.5 / model.opt.timestep)):
        coupler.step()
    normal = coupler.footpad_forces()[:, 2].sum()
    weight = model.body_mass.sum() * -model.opt.gravity[2]  # g cos(slope) along the normal z
    # Rigid-body equilibrium: the ground carries the weight's normal part and the tool load.
    assert normal == pytest.approx(weight - load_N[2], rel=0.005)
    assert weight == pytest.approx(model.body_mass.sum() * 0.113 * math.cos(math.radians(10)))
    # Split between the three footpads: statically determinate in the vertical. With moments
    # about a point on the ground plane, the footpads' tangential forces drop out of the x and
    # y moments, so N_i follow from the total load and the two moments of weight and tool load.
    pads = [model.geom(f"footpad{k}_geom").id for k in (1, 2, 3)]
    contacts = data.contact.geom[: data.ncon]
    points = np.array([data.contact.pos[: data.ncon][(contacts == g).any(axis=1)].mean(axis=0)
                       for g in pads])
    ground = np.array([0.0, 0.0, points[:, 2].mean()])
    gravity_N = model.body_mass.sum() * model.opt.gravity
    tool_points = [data.xpos[model.body(b).id] for b in ("cutter_left_link", "cutter_right_link")]
    moment = np.cross(data.subtree_com[0] - ground, gravity_N)
    moment += sum(np.cross(p - ground, load_N / 2) for p in tool_points)
    lever = points - ground
    statics = np.linalg.solve(np.array([np.ones(3), lever[:, 1], -lever[:, 0]]),
                              -np.array([gravity_N[2] + load_N[2], moment[0], moment[1]]))
    assert coupler.footpad_forces()[:, 2] == pytest.approx(statics, rel=0.02)  # issue: 2 %


def test_guide_closes_through_the_four_bar_and_door_closes():
    from twin.twin_run import REPO_DIR

    model = mujoco.MjModel.from_xml_path(str(REPO_DIR / "models/dual_rasp_arm/scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    plan = plan_for(model, [
        {"type": "rotate", "name": "guide_close", "joint": "guide_crank", "angle_deg": 60,
         "rate_degps": 60, "ramp_s": 0.2},
        {"type": "rotate", "name": "door_close", "joint": "door", "angle_deg": -171.8,
         "rate_degps": 180, "ramp_s": 0.2}])
    cfg = load(CouplingConfig, {})
    drive = ServoDrive(model, data, plan, cfg,
                       held_joints=["shoulder_yaw_joint", "shoulder_pitch_joint", "plunge_joint"])
    coupler = Coupler(model, data, cfg, drive)
    coupler_site = model.site("guide_coupler_site").id
    rocker_site = model.site("guide_rocker_site").id
    guide_start = data.site_xpos[model.site("guide_mesh_site").id].copy()
    error, gap = 0.0, 0.0
    while data.time < plan.end_s + 0.1:
        coupler.step()
        q, _, _ = plan.evaluate(data.time)
        error = max(error, np.abs(data.qpos[plan.qpos_adr] - q).max())
        gap = max(gap, np.linalg.norm(data.site_xpos[coupler_site] - data.site_xpos[rocker_site]))
    # The crank servo drags the closed four-bar loop; the loop stays closed (equality, solref
    # 1 ms) to a micrometre and both joints track their profiles to 0.01 deg.
    assert error < math.radians(0.01) and gap < 1e-6
    assert data.qpos[model.jnt_qposadr[model.joint("door_joint").id]] < math.radians(0.5)
    moved = data.site_xpos[model.site("guide_mesh_site").id] - guide_start
    assert np.linalg.norm(moved) > 0.03  # the guide swung over the cup


def test_interrupted_twin_run_resumes_bit_for_bit(tmp_path):
    from twin.checkpoint import Checkpointer, Interrupted
    from twin.twin_run import run_twin_scenario

    model_file = tmp_path / "cutter.xml"
    model_file.write_text(CUTTER_PASS_XML)
    points = [[0.0, 0.0, 0.010], [0.002, 0.001, 0.015], [0.001, -0.002, 0.020]]
    raw = {"twin": {
        "model": {"file": str(model_file)}, "duration_s": 0.03, "particle_frames": 5,
        "motions": [{"type": "spin", "name": "spin", "joint": "cutter", "speed_rpm": 2000,
                     "duration_s": 1.0, "ramp_s": 0.0, "start_s": 0.0},
                    {"type": "translate", "name": "pass", "joint": "feed", "distance_m": 0.018,
                     "speed_mps": 0.3, "ramp_s": 0.005, "start_s": 0.0}],
        "coupling": {"bodies": [{"mesh": "cutter", "body": "cutter_link",
                                 "part": "dual_rasp_cutter"}]}},
        "dem": cutter_pass_dem(points)}
    clean = tmp_path / "clean"
    clean.mkdir()
    expected = run_twin_scenario(raw, clean)

    resumed = tmp_path / "resumed"
    resumed.mkdir()

    def stop_halfway(time_s, step, n_particles):
        if time_s > 0.015:
            checkpointer.request_stop()

    with Checkpointer(resumed / "checkpoint", None) as checkpointer:
        with pytest.raises(Interrupted):
            run_twin_scenario(raw, resumed, progress=stop_halfway, checkpointer=checkpointer)
    with Checkpointer(resumed / "checkpoint", None) as checkpointer:
        results = run_twin_scenario(raw, resumed, checkpointer=checkpointer)
    assert expected["peak_tool_force_N"]["cutter"] > 0  # the pass touched particles
    for name in ("timeseries.npz", "particles.npz"):
        with np.load(clean / name) as a, np.load(resumed / name) as b:
            assert sorted(a.files) == sorted(b.files)
            for key in a.files:
                assert np.array_equal(a[key], b[key]), (name, key)
    assert results["applied_impulse_Ns"] == expected["applied_impulse_Ns"]


def test_drive_without_servoed_joints_leaves_the_model_free():
    # No motion phase and no held joint: the drive servoes nothing, so a coupled run is a plain
    # passive MuJoCo run (regression: empty index arrays used to be float and raise IndexError).
    cfg = load(CouplingConfig, {**COUPLED, "servo_frequency_hz": 100.0})
    model, data = arm()
    drive = ServoDrive(model, data, plan_for(model, []), cfg)
    assert drive.actuator_ids.size == 0
    coupler = Coupler(model, data, cfg, drive=drive)
    plain_model, plain = arm()
    for _ in range(200):
        coupler.step()
        mujoco.mj_step(plain_model, plain)
    assert np.array_equal(data.qpos, plain.qpos)
