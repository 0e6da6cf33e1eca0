"""Scoop sample chain (§4.4): the disturbances of the three library chains, the 0.01 g chain's
path on IBARM's kinematics per size, and the chain figures of a recorded run directory
(:func:`twin.studies.run_dir_figures`) on a synthetic run."""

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
    ("1g", 1.0, 0.304), ("0p1g", 0.1, 3.04), ("0p01g", 0.113 / 9.81, 26.4)])
def test_chain_stiffness_and_deposit_line(gravity, ratio, deposit_mm):
    # §4.4.1: k ∝ g, f ∝ √k, eq. 4.32 peak A / (2πf)² (0.015 g at 3.5 Hz: 0.304 mm at 1 g); the
    # 0.01 g chain keeps 1.15 %, not case study 3's 1 % (studies.SCOOP_STIFFNESS: IBARM cannot
    # realise the 30 mm line at the deposit pose). Closed forms to 0.5 % (26.4 is rounded).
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


@pytest.mark.parametrize("size", [
    "ci",
    pytest.param("study", marks=pytest.mark.xfail(strict=True, reason=(
        "measured: at study size (70 Hz servos) the 0.01 g deposit line drives IBARM into its "
        "elbow singularity at 21.56 s (smallest Jacobian singular value 0.0006 m/rad, the elbow "
        "whips round); docs/studies.md, 'The disturbances against §4.4.1-4.4.2'"))),
])
def test_enceladus_chain_stays_on_its_path(size):
    # MuJoCo only, the whole 0.01 g chain (the largest disturbance lines): the scoop site stays
    # in the chain's workspace, x 0.75-0.95 m, z -0.01-0.12 m (planned path plus the 26 mm
    # deposit line: x 0.78-0.92, z 0.00-0.08). A servo that loses the arm throws it metres off.
    raw = studies.scoop_chain_scenario("0p01g", size)
    raw["twin"]["gravity_mps2"] = raw["dem"]["gravity_mps2"]
    run = TwinRun(load(TwinConfig, raw["twin"], "twin"), None)
    site = run.model.site("scoop_site").id
    low, high = np.full(3, np.inf), np.full(3, -np.inf)

    def hook(time_s, steps, n):
        np.minimum(low, run.data.site_xpos[site], out=low)
        np.maximum(high, run.data.site_xpos[site], out=high)

    run.run(None, hook)
    assert run.data.time >= studies.CHAIN_END_S - 1e-9
    assert low[0] >= 0.75 and high[0] <= 0.95 and low[2] >= -0.01 and high[2] <= 0.12, (low, high)
