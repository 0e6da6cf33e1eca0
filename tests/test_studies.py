"""Scoop sample chain (§4.4): the disturbances of the three library chains, the working pose, the
reach margin and path of every chain on IBARM's kinematics per size, the deploy's timing, the
chain figures of a recorded run directory (:func:`twin.studies.run_dir_figures`) on a synthetic
run, and the three-grain arch that holds a ci sample in the scoop through the deposit."""

import inspect
import json
import math

import numpy as np
import pytest

from dem.schema import load
from dem.status import IN_BED
from twin import studies
from twin.twin_config import TwinConfig
from twin.twin_run import TwinRun


def chain_disturbance(gravity: str):
    raw = studies.scoop_chain_scenario(gravity, "ci")
    raw["twin"]["gravity_mps2"] = raw["dem"]["gravity_mps2"]
    run = TwinRun(load(TwinConfig, raw["twin"], "twin"), None)
    return run, run.disturbance


@pytest.mark.parametrize("gravity, lifts", [("1g", False), ("0p1g", False), ("0p01g", True)])
def test_disturbance_lifts_grains_only_at_enceladus_gravity(gravity, lifts):
    # Eq. 4.31 keeps table 4.41's acceleration amplitude (0.015 g at most, deposit) at every
    # gravity: 1.5 % of g at 1 g, 15 % at 0.1 g, 130 % at 0.113 m/s². Only at 0.01 g can the
    # disturbance accelerate the scoop away from a grain faster than gravity pulls it back
    # (docs/studies.md: why 1 g and 0.1 g lose the same 0-2 grains at ci size). The envelope's
    # ramps add 2 v/ramp: the peak over the whole chain is checked, sampled at 1 ms (the line
    # is >= 0.35 Hz: the sampled peak is within 0.1 % of the true one).
    run, model = chain_disturbance(gravity)
    t = np.arange(0.0, studies.CHAIN_END_S, 1e-3)
    _, _, a = model.evaluate(t)
    peak = np.linalg.norm(a, axis=1).max()
    g = studies.SCOOP_GRAVITIES[gravity]
    assert (peak > g) == lifts, (gravity, peak, g)
    # the deposit line's own amplitude is the table's 0.015 g on each of x and z
    assert peak >= 0.015 * 9.81 * math.sqrt(2) * 0.999


@pytest.mark.parametrize("gravity, ratio, deposit_mm", [
    ("1g", 1.0, 0.304), ("0p1g", 0.1, 3.04), ("0p01g", 0.01, 30.4)])
def test_chain_stiffness_and_deposit_line(gravity, ratio, deposit_mm):
    # §4.4.2 case studies 1-3: full, 10 % and 1 % arm stiffness; f ∝ √k, eq. 4.32 peak
    # A / (2πf)² (0.015 g at 3.5 Hz: 0.304 mm at 1 g; at 1 %, 0.35 Hz: 30.4 mm, the case study's
    # "about 30 mm"). Closed forms to 0.5 % (the expected values are rounded to 3 digits).
    _, model = chain_disturbance(gravity)
    assert model.stiffness_ratio == pytest.approx(ratio, rel=1e-12)
    assert model.peak_position_m("deposit") * 1e3 == pytest.approx(deposit_mm, rel=5e-3)
    assert model.frequency_hz("deposit") == pytest.approx(3.5 * math.sqrt(ratio), rel=1e-12)


def test_run_dir_figures_follow_the_recorded_scoop(tmp_path):
    # A synthetic run directory: the arm still in its home pose for the whole record, three
    # grains in the cavity box (scoop frame) at the end of scooping. Grain 0 stays (retained),
    # grain 1 leaves during ascend and lies on the ground (lost in ascend), grain 2 leaves
    # during the deposit into the chamber (delivered); grain 3 is a bed grain. The figures are
    # exact counts: 1 of 3 lost, 1 of 3 delivered, 1 of 3 retained.
    import mujoco

    raw = studies.scoop_chain_scenario("1g", "ci")
    model = mujoco.MjModel.from_xml_path(str(studies.SCENARIO_DIR.parent
                                             / raw["twin"]["model"]["file"]))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_kinematics(model, data)
    body = model.body("scoop_link").id
    rotation = data.xmat[body].reshape(3, 3)
    centre = (np.array(studies.SCOOP_CAVITY_MIN_M) + studies.SCOOP_CAVITY_MAX_M) / 2
    in_cavity = data.xpos[body] + rotation @ centre
    ground = np.array([0.95, -0.005, -0.012])
    chamber = np.array([0.80, 0.03, -0.01])
    phases = {"scooping": [1.0, 2.0], "ascend": [2.0, 3.0], "move_to_lander": [3.0, 4.0],
              "deposit": [4.0, 5.0]}
    t = np.array([0.5, 1.5, 2.0, 2.5, 3.5, 4.5, 5.5])
    position = np.tile(ground, (len(t), 4, 1))
    position[:, :3] = in_cavity
    position[:1, :3] = ground            # before scooping: in the bed
    position[3:, 1] = ground             # grain 1 gone in ascend
    position[6:, 2] = chamber            # grain 2 last in the scoop at 4.5 s, in the chamber
    status = np.full((len(t), 4), IN_BED, dtype=np.int8)
    np.savez(tmp_path / "particles.npz", t_s=t, position_m=position,
             velocity_mps=np.zeros_like(position), status=status,
             radius_m=np.full(4, studies.SCOOP_SIZES["ci"].radius_m))
    series_t = np.arange(0.0, 6.0, 0.01)
    np.savez(tmp_path / "timeseries.npz", time_s=series_t,
             joint_qpos=np.tile(data.qpos, (len(series_t), 1)))
    (tmp_path / "resolved.json").write_text(json.dumps({"twin": raw["twin"]}))
    (tmp_path / "results.json").write_text(json.dumps({"phases": phases}))
    figures = studies.run_dir_figures(tmp_path)
    assert figures["sample_particles"] == 3
    assert figures["loss_pct"] == pytest.approx({"ascend": 100 / 3, "move_to_lander": 0.0,
                                                 "deposit": 0.0}, abs=1e-4)
    assert figures["total_loss_pct"] == pytest.approx(100 / 3, abs=1e-4)
    assert figures["delivered_pct"] == pytest.approx(100 / 3, abs=1e-4)
    assert figures["retained_pct"] == pytest.approx(100 / 3, abs=1e-4)
    end = figures["accounting"]["end"]
    assert (end["in_scoop"], end["delivered"], end["lost"], end["in_bed"]) == (1, 1, 1, 1)


def test_working_pose_keeps_the_scoop_pose_of_home():
    # The working pose (studies.SCOOP_KEYFRAME) bends the elbow but leaves the scoop as in the
    # home pose (orientation, height: the bed and the scooping arc are those of the home chain),
    # 43.9 mm nearer the base; the offload cable end sits on the elbow. Forward kinematics of
    # the same model: exact up to the keyframe's 9 printed digits (1e-8 rad -> < 1e-8 m).
    import mujoco

    model, data = studies.scoop_work_pose()
    mujoco.mj_kinematics(model, data)
    body = model.body("scoop_link").id
    work = data.xpos[body].copy(), data.xquat[body].copy(), data.site("scoop_site").xpos.copy()
    np.testing.assert_allclose(data.xpos[model.body("offload_link").id],
                               data.xpos[model.body("forearm_link").id], atol=1e-8)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(work[0][[1, 2]], data.xpos[body][[1, 2]], atol=1e-8)
    np.testing.assert_allclose(work[1], data.xquat[body], atol=1e-8)
    assert work[2][0] - data.site("scoop_site").xpos[0] == pytest.approx(-0.0439, abs=5e-5)


def test_deploy_lowers_the_scoop_at_the_linear_speed_of_table_4_38():
    # The deploy's rate is derived from its angle (studies.DEPLOY_DEG / DEPLOY_S): every
    # generated chain's deploy cruises for DEPLOY_S (to the printed 9 digits of the rate), and on
    # the MJCF kinematics of the working pose that angle lowers the pre-tilted scoop site by
    # 5.39 mm (measured), i.e. at 9.8 mm/s: table 4.38's 10 mm/s within 3 % (the lever is not
    # horizontal: the site also moves 2.2 mm along x). A pose change that keeps the old angle,
    # or a literal rate left behind, fails here.
    import mujoco

    for file, (template, arguments) in studies.GENERATED.items():
        deploy = next(m for m in template(*arguments)["twin"]["motions"]
                      if m["name"] == "deploy")
        assert deploy["angle_deg"] / deploy["rate_degps"] == pytest.approx(
            studies.DEPLOY_S, rel=1e-8), file
    model, data = studies.scoop_work_pose()
    data.qpos[model.joint("scoop_wrist_joint").qposadr[0]] += math.radians(studies.PRE_TILT_DEG)
    mujoco.mj_kinematics(model, data)
    z0 = data.site("scoop_site").xpos[2]
    data.qpos[model.joint("shoulder_pitch_joint").qposadr[0]] += math.radians(studies.DEPLOY_DEG)
    mujoco.mj_kinematics(model, data)
    speed_mps = (z0 - data.site("scoop_site").xpos[2]) / studies.DEPLOY_S
    assert speed_mps == pytest.approx(0.010, rel=0.03)


@pytest.mark.parametrize("size", ["ci", "study"])
@pytest.mark.parametrize("gravity", list(studies.SCOOP_GRAVITIES))
def test_chain_keeps_reach_margin_and_its_path(gravity, size):
    # MuJoCo only, the whole chain with its disturbances (1 % stiffness at 0.01 g: the 30 mm
    # deposit line): the smallest singular value of the pitch/yaw/elbow Jacobian at the scoop
    # site stays >= studies.REACH_MARGIN_M_PER_RAD (0.15 m/rad) in every phase (measured in the
    # working pose: >= 0.198 at every gravity and size; the home pose starts at 0.063 and its
    # 1 % chain fell to 0.0006 and diverged at 21.56 s). A pose change that loses a quarter of
    # the margin fails here. The scoop site stays in the chain's workspace, x 0.70-0.91 m, z
    # -0.01-0.12 m (measured: x 0.747-0.868, z -0.003-0.075 at 0.01 g); a servo that loses the
    # arm throws it metres off.
    margin = studies.reach_margin_m_per_rad(studies.scoop_chain_scenario(gravity, size))
    assert margin["end_s"] >= studies.CHAIN_END_S - 1e-9
    assert min(margin["sigma_min"].values()) >= studies.REACH_MARGIN_M_PER_RAD, margin
    low, high = margin["site_min_m"], margin["site_max_m"]
    assert low[0] >= 0.70 and high[0] <= 0.91 and low[2] >= -0.01 and high[2] <= 0.12, (low, high)


def _pour_lattice(middle_behind: bool, gravity_mps2: float) -> tuple[int, int]:
    """(grains left in the cavity, grains) after the chain's deposit tilt of a ci lattice in the
    scoop alone: 7 rows of three on the floor from the lip back, two grains against the side
    walls and the third between them, touching both, behind (towards the back wall) or ahead of
    them; scoop from −8.1° (mouth up) to +31.9° at 5 °/s, 1 s at rest before and after."""
    from dem.geometry import curved_scoop
    from dem.simulation import Simulation

    size = studies.SCOOP_SIZES["ci"]
    r = size.radius_m
    shape = inspect.signature(curved_scoop).parameters
    y = shape["width_m"].default / 2 - shape["wall_thickness_m"].default - r   # 2.3 mm
    rc = shape["bottom_radius_m"].default - shape["wall_thickness_m"].default - r
    pitch = 2 * r * (1 - 1e-4) / rc                          # rows touching along the arc
    out_of_line = math.sqrt((2 * r) ** 2 - y**2) * (1 - 1e-4) / rc * (1 if middle_behind else -1)
    arcs = [(math.radians(-5.06) + k * pitch + da, yy) for k in range(7)
            for da, yy in ((0.0, -y), (0.0, y), (out_of_line, 0.0))]
    origin = np.array([0.0, 0.0, 0.2])

    def turn(angle):  # the scoop's pitch about its wrist axis (+y): mouth (+x) down for > 0
        c, s = math.cos(angle), math.sin(angle)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]), [math.cos(angle / 2), 0,
                                                              math.sin(angle / 2), 0]

    start, end, rate = math.radians(-8.1), math.radians(31.9), math.radians(5.0)
    rot, quat = turn(start)
    points = [origin + rot @ [-rc * math.sin(a), yy, -rc * math.cos(a)] for a, yy in arcs]
    sim = Simulation.from_dict({
        "gravity_mps2": [0.0, 0.0, -gravity_mps2], "dt_s": size.dem_dt_s,
        "materials": studies._materials(size), "pairs": studies._pairs(),
        "particles": {"explicit": [{"material": "particle", "radius_m": r,
                                    "position_m": [float(v) for v in p]} for p in points]}})
    mesh = curved_scoop()
    sim.add_mesh("scoop", mesh.vertices, mesh.faces, "al6061")
    sim.set_mesh_motion("scoop", origin, quat, np.zeros(3), np.zeros(3))
    sim.step(int(round(1.0 / sim.dt_s)))
    n = int(round((end - start) / rate / sim.dt_s))
    sim.set_mesh_motion("scoop", origin, quat, np.zeros(3), [0.0, rate, 0.0])
    sim.step(n)
    _, quat = turn(start + n * sim.dt_s * rate)
    sim.set_mesh_motion("scoop", origin, quat, np.zeros(3), np.zeros(3))
    sim.step(int(round(1.0 / sim.dt_s)))
    box = (np.array(studies.SCOOP_CAVITY_MIN_M), np.array(studies.SCOOP_CAVITY_MAX_M))
    inside = studies.in_box(sim.state.position_m, origin, quat, box)
    return int(inside.sum()), len(points)


@pytest.mark.parametrize("middle_behind, gravity_mps2", [(True, 0.981), (True, 9.81),
                                                         (False, 0.981)])
def test_three_ci_grains_abreast_arch_across_the_mouth(middle_behind, gravity_mps2):
    # docs/studies.md, "The 0.1 g deposit that keeps the sample": the cavity is 7.0 mm wide,
    # 2.92 ci grain diameters, so three grains abreast do not fit and the middle one sits 0.69
    # mm out of line. Behind the two wall grains it is a wedge that the grains behind it push
    # between them, onto the side walls, whose friction then holds the whole sample through the
    # deposit tilt, at 0.1 g and at 1 g alike (the arch the chain formed on bed seeds 3 and 4);
    # ahead of them the sample rolls out (as on the delivering beds). Measured: 21 of 21 kept
    # at both gravities, 0 of 21 (0 also at 9.81 m/s²); all-or-nothing, so no tolerance.
    kept, total = _pour_lattice(middle_behind, gravity_mps2)
    assert kept == (total if middle_behind else 0), (kept, total)
