"""Scoop sample chain (§4.4): the disturbances of the three library chains, the working pose, the
reach margin and path of every chain on IBARM's kinematics per size, the deploy's timing, the
chain figures of a recorded run directory (:func:`twin.studies.run_dir_figures`) on a synthetic
run, the three-grain arch that holds a ci sample in the scoop through the deposit, and how far
the 0.1 g deposit line brings the pour of a rim-full scoop forward."""

import inspect
import json
import math

import numpy as np
import pytest

from dem.schema import load
from dem.status import IN_BED
from twin import studies
from twin.disturbances import TABLE_4_41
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


SCOOP_ORIGIN_M = np.array([0.0, 0.0, 0.2])
"""Where the scoop-alone DEM tests put the scoop's frame (its wrist axis)."""
END_OF_SCOOPING_DEG, DEPOSIT_RATE_DEGPS = -8.1, 5.0
"""The chain's tool pitch at the end of scooping (mouth up) and its deposit tilt rate (table
4.38); the deposit turns the scoop to +31.9 deg."""


def _turn(angle_rad: float):
    """Rotation matrix and quaternion (wxyz) of the scoop pitched by `angle_rad` about its wrist
    axis (+y): mouth (+x) down for > 0."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return (np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            [math.cos(angle_rad / 2), 0, math.sin(angle_rad / 2), 0])


def _scoop_alone(points_m, gravity_mps2: float, pitch_rad: float):
    """A DEM of ci grains at `points_m` [N,3] (world) with the curved scoop alone at
    SCOOP_ORIGIN_M pitched by `pitch_rad`, at rest; the chain's materials and pairs."""
    from dem.geometry import curved_scoop
    from dem.simulation import Simulation

    size = studies.SCOOP_SIZES["ci"]
    sim = Simulation.from_dict({
        "gravity_mps2": [0.0, 0.0, -gravity_mps2], "dt_s": size.dem_dt_s,
        "materials": studies._materials(size), "pairs": studies._pairs(),
        "particles": {"explicit": [{"material": "particle", "radius_m": size.radius_m,
                                    "position_m": [float(v) for v in p]} for p in points_m]}})
    mesh = curved_scoop()
    sim.add_mesh("scoop", mesh.vertices, mesh.faces, "al6061")
    sim.set_mesh_motion("scoop", SCOOP_ORIGIN_M, _turn(pitch_rad)[1], np.zeros(3), np.zeros(3))
    return sim


def _cavity_box():
    return np.array(studies.SCOOP_CAVITY_MIN_M), np.array(studies.SCOOP_CAVITY_MAX_M)


def _pour_lattice(middle_behind: bool, gravity_mps2: float) -> tuple[int, int]:
    """(grains left in the cavity, grains) after the chain's deposit tilt of a ci lattice in the
    scoop alone: 7 rows of three on the floor from the lip back, two grains against the side
    walls and the third between them, touching both, behind (towards the back wall) or ahead of
    them; scoop from −8.1° (mouth up) to +31.9° at 5 °/s, 1 s at rest before and after."""
    from dem.geometry import curved_scoop

    r = studies.SCOOP_SIZES["ci"].radius_m
    shape = inspect.signature(curved_scoop).parameters
    y = shape["width_m"].default / 2 - shape["wall_thickness_m"].default - r   # 2.3 mm
    rc = shape["bottom_radius_m"].default - shape["wall_thickness_m"].default - r
    pitch = 2 * r * (1 - 1e-4) / rc                          # rows touching along the arc
    out_of_line = math.sqrt((2 * r) ** 2 - y**2) * (1 - 1e-4) / rc * (1 if middle_behind else -1)
    arcs = [(math.radians(-5.06) + k * pitch + da, yy) for k in range(7)
            for da, yy in ((0.0, -y), (0.0, y), (out_of_line, 0.0))]
    start, end = math.radians(END_OF_SCOOPING_DEG), math.radians(31.9)
    rate = math.radians(DEPOSIT_RATE_DEGPS)
    rot, quat = _turn(start)
    points = [SCOOP_ORIGIN_M + rot @ [-rc * math.sin(a), yy, -rc * math.cos(a)]
              for a, yy in arcs]
    sim = _scoop_alone(points, gravity_mps2, start)
    sim.step(int(round(1.0 / sim.dt_s)))
    n = int(round((end - start) / rate / sim.dt_s))
    sim.set_mesh_motion("scoop", SCOOP_ORIGIN_M, quat, np.zeros(3), [0.0, rate, 0.0])
    sim.step(n)
    _, quat = _turn(start + n * sim.dt_s * rate)
    sim.set_mesh_motion("scoop", SCOOP_ORIGIN_M, quat, np.zeros(3), np.zeros(3))
    sim.step(int(round(1.0 / sim.dt_s)))
    inside = studies.in_box(sim.state.position_m, SCOOP_ORIGIN_M, quat, _cavity_box())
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


def _rim_full_scoop(gravity_mps2: float):
    """A ci scoop filled to its rim at the end-of-scooping pitch, at rest: a jittered lattice
    (seed 0) over the cavity up to two grains above the rim, settled 1.5 s at `gravity_mps2`;
    the grains outside the cavity box or with the centre above the rim (scoop-frame radius
    < 94 mm) removed, 0.5 s more at rest (docs/studies.md, the heap experiment)."""
    r = studies.SCOOP_SIZES["ci"].radius_m
    start = math.radians(END_OF_SCOOPING_DEG)
    rot, quat = _turn(start)
    rng = np.random.default_rng(0)
    y_max, rho, half, spacing = 0.0035 - r, 0.0995 - r, 0.1, 2.05 * r   # 0.5 mm walls
    points, layer = [], 0
    while rho >= 0.094 - 2 * r:
        for a in np.arange(-half + r / rho + layer % 2 * spacing / 2 / rho,
                           half - (0.0005 + r) / rho, spacing / rho):
            for y in np.arange(-y_max + layer % 2 * spacing / 2, y_max + 1e-12, spacing):
                points.append(SCOOP_ORIGIN_M + rot @ ([-rho * math.sin(a), y, -rho * math.cos(a)]
                                                      + rng.uniform(-0.02, 0.02, 3) * r))
        rho -= spacing * 0.87
        layer += 1
    sim = _scoop_alone(points, gravity_mps2, start)
    sim.step(int(round(1.5 / sim.dt_s)))
    local = (sim.state.position_m - SCOOP_ORIGIN_M) @ rot
    keep = (studies.in_box(sim.state.position_m, SCOOP_ORIGIN_M, quat, _cavity_box())
            & (np.hypot(local[:, 0], local[:, 2]) >= 0.094))
    sim = _scoop_alone(sim.state.position_m[keep], gravity_mps2, start)
    sim.step(int(round(0.5 / sim.dt_s)))
    return sim


def _pour_onset_deg(with_line: bool) -> float:
    """Tool pitch (deg) at which 10 % of a rim-full ci scoop has left its cavity in the chain's
    deposit tilt (from −8.1° at 5 °/s) at 0.981 m/s², the scoop carrying the 0.1 g chain's
    deposit line (its DisturbanceModel from the deposit's start: 3.04 mm on x and z at
    1.107 Hz) or not; sampled every 0.01 s (0.05°)."""
    run, model = chain_disturbance("0p1g")
    t0 = run.plan.window("deposit").start_s
    sim = _rim_full_scoop(0.981)
    n, chunk = sim.n_particles, int(round(0.01 / sim.dt_s))
    rate = math.radians(DEPOSIT_RATE_DEGPS)
    tau = 0.0
    while True:
        pitch = math.radians(END_OF_SCOOPING_DEG) + rate * tau
        offset, velocity, _ = model.evaluate(t0 + tau) if with_line else (np.zeros(3),) * 3
        quat = _turn(pitch)[1]
        out = n - studies.in_box(sim.state.position_m, SCOOP_ORIGIN_M + offset, quat,
                                 _cavity_box()).sum()
        if out >= 0.1 * n or pitch > math.radians(20.0):
            return math.degrees(pitch)
        sim.set_mesh_motion("scoop", SCOOP_ORIGIN_M + offset, quat, velocity, [0.0, rate, 0.0])
        sim.step(chunk)
        tau += chunk * sim.dt_s


def test_deposit_line_at_0p1g_tilts_the_pour_forward_by_at_most_the_apparent_gravity():
    # docs/studies.md, "The 0.1 g loss" (measured in session 6): a scoop filled to the rim (or
    # heaped) loses grains from its mouth early in the deposit, while the lip is still in front
    # of the twin's chamber; at 0.1 g the deposit line adds to it (rim-full chain replays
    # without the line 2 % lost, with it 15 %; none in the deposit with a chamber reaching
    # 34 mm further forward). The line's acceleration is table 4.41's A = 0.015 g on x and
    # z in phase: the apparent gravity tilts towards the mouth by at most atan(A / (g - A)) =
    # 10.0° at 0.981 m/s² (0.9° at 9.81), and a quasi-static pour cannot start earlier than that
    # tilt allows. Measured (lattice seed 0): onset +4.5° without, −1.9° with the line (6.4°
    # forward; runs/scoop6/lip.py with lattice seed 1: 3.8°). The lower bound 1° is 20 sampling
    # steps and above the most the 1 g line could tilt (0.9°): a line not applied gives exactly
    # 0, one too strong > 10°.
    amplitude = TABLE_4_41["deposit"]["acceleration_amplitude_g"] * 9.81
    bound_deg = math.degrees(math.atan(amplitude / (0.981 - amplitude)))
    assert bound_deg == pytest.approx(10.0, abs=0.05)
    shift = _pour_onset_deg(False) - _pour_onset_deg(True)
    assert 1.0 < shift <= bound_deg, shift
