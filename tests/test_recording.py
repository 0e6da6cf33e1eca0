"""Rerun recordings: body tree mirroring the MJCF, decimated particles, forces, plots, phase."""

import mujoco
import numpy as np
import pytest

from twin.recording import Recorder, body_paths, record_particle_file, summarise

MJCF = """
<mujoco model="recorder_test">
  <asset>
    <mesh name="tooth" vertex="0 0 0  0.01 0 0  0 0.01 0  0 0 0.01"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0.2 0.2 0.01"/>
    <body name="arm_link" pos="0 0 0.1">
      <joint name="shoulder_joint" type="hinge" axis="0 0 1"/>
      <geom name="arm_geom" type="capsule" size="0.01 0.05"/>
      <body name="tool_link" pos="0.1 0 0">
        <joint name="spin_joint" type="hinge" axis="1 0 0"/>
        <geom name="cutter" type="mesh" mesh="tooth"/>
        <geom name="core" type="cylinder" size="0.0035 0.015"/>
      </body>
    </body>
    <body name="lander" pos="0.5 0 0">
      <geom name="deck" type="box" size="0.1 0.1 0.02"/>
    </body>
  </worldbody>
</mujoco>
"""

N_STEPS = 12
PARTICLE_EVERY = 3  # 12 calls -> calls 0, 3, 6, 9 are logged
MAX_PARTICLES = 40


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "recording.rrd"
    model = mujoco.MjModel.from_xml_string(MJCF)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    position = rng.uniform(-0.05, 0.05, (100, 3))
    with Recorder(path, model, application_id="twin-test", particle_every=PARTICLE_EVERY,
                  max_particles=MAX_PARTICLES) as rec:
        for step in range(N_STEPS):
            data.qvel[:] = [1.0, 20.0]
            mujoco.mj_step(model, data)
            t = data.time
            rec.log_bodies(t, data)
            rec.log_particles(t, position, np.full(100, 5e-4), rng.normal(size=(100, 3)))
            rec.log_force(t, "tool_wrench", data.xpos[2], [0.0, 0.0, 1.0], 0.01)
            rec.log_scalars(t, {"wrist_ft/force_N": [0.1, 0.2, 0.3 * step], "volume_mass": step},
                            series={"wrist_ft/force_N": ["x", "y", "z"]})
            rec.log_phase(t, "plunge" if step < 6 else "retract")
    return path, data.xpos.copy(), data.xmat.copy()


def test_body_paths_mirror_mjcf_tree():
    model = mujoco.MjModel.from_xml_string(MJCF)
    assert body_paths(model) == ["world", "world/arm_link", "world/arm_link/tool_link",
                                 "world/lander"]


def test_entities_and_frames(recording):
    path = recording[0]
    entities = summarise(path)
    for body in ("world/arm_link", "world/arm_link/tool_link", "world/lander"):
        assert entities[body]["frames"] == N_STEPS
    for geom in ("world/floor", "world/arm_link/arm_geom", "world/arm_link/tool_link/cutter",
                 "world/arm_link/tool_link/core", "world/lander/deck"):
        assert entities[geom]["static"], geom
    assert "Mesh3D:vertex_positions" in entities["world/arm_link/tool_link/cutter"]["components"]
    # decimation: every PARTICLE_EVERY-th call -> N_STEPS / PARTICLE_EVERY frames
    assert entities["world/particles"]["frames"] == N_STEPS // PARTICLE_EVERY
    assert entities["world/forces/tool_wrench"]["frames"] == N_STEPS
    assert entities["plots/wrist_ft/force_N"]["frames"] == N_STEPS
    assert entities["plots/volume_mass"]["frames"] == N_STEPS
    # the phase is logged only when it changes
    assert entities["phase"]["frames"] == 2


def _last_transform(path, entity):
    from rerun.chunk import RrdReader

    for chunk in RrdReader(path).stream():
        if str(chunk.entity_path) == "/" + entity and not chunk.is_static:
            batch = chunk.to_record_batch()
            translation = np.array(batch.column("Transform3D:translation").to_pylist()[-1][0])
            flat = batch.column("Transform3D:mat3x3").to_pylist()[-1][0]
            return translation, np.array(flat).reshape(3, 3).T  # Rerun stores column-major
    raise AssertionError(entity)


def test_parent_relative_transforms_compose_to_world_pose(recording):
    path, xpos, xmat = recording
    t_arm, r_arm = _last_transform(path, "world/arm_link")
    t_tool, r_tool = _last_transform(path, "world/arm_link/tool_link")
    # float32 storage in Rerun: 1e-6 relative is the representable precision
    np.testing.assert_allclose(t_arm + r_arm @ t_tool, xpos[2], atol=1e-6)
    np.testing.assert_allclose(r_arm @ r_tool, xmat[2].reshape(3, 3), atol=1e-6)


def test_particle_subsample_limits_points(recording):
    from rerun.chunk import RrdReader

    path = recording[0]
    counts = []
    for chunk in RrdReader(path).stream():
        if str(chunk.entity_path) == "/world/particles":
            for row in chunk.to_record_batch().column("Points3D:positions").to_pylist():
                counts.append(len(row))
    assert counts == [MAX_PARTICLES] * (N_STEPS // PARTICLE_EVERY)


def test_record_particle_file(tmp_path):
    t = np.linspace(0.0, 1e-3, 11)
    position = np.zeros((11, 5, 3))
    position[:, :, 2] = t[:, None]
    npz = tmp_path / "particles.npz"
    np.savez(npz, t_s=t, position_m=position, velocity_mps=np.ones_like(position))
    frames = record_particle_file(npz, tmp_path / "r.rrd", "twin-drop", max_frames=4)
    # 11 frames with at most 4 kept -> stride 3 -> frames 0, 3, 6, 9
    assert frames == 4
    assert summarise(tmp_path / "r.rrd")["world/particles"]["frames"] == 4


def test_record_timeseries_of_a_twin_run(tmp_path):
    from twin.recording import record_timeseries

    model = mujoco.MjModel.from_xml_string(MJCF)
    t = np.arange(10) * 0.01
    arrays = {
        "time_s": t,
        "joint_qpos": np.column_stack([t, 10 * t]),
        "sensor.wrist_ft_force": np.ones((10, 3)),
        "tool.cutter.force_N": np.zeros((10, 3)),
        "footpad.deck.force_N": np.tile([0.0, 0.0, 5.0], (10, 1)),
        "region.cup.count": np.arange(10),
        "volume.cup.mass_kg": 1e-6 * np.arange(10),
    }
    path = tmp_path / "twin.rrd"
    with Recorder(path, model, application_id="twin-test") as rec:
        frames = record_timeseries(rec, arrays, {"plunge": (0.0, 0.05), "retract": (0.05, 1.0)},
                                   max_frames=5, tool_bodies={"cutter": "tool_link"})
    assert frames == 5  # 10 rows, at most 5 -> every second row
    entities = summarise(path)
    for entity in ("world/arm_link/tool_link", "plots/wrist_ft/force",
                   "plots/tool_wrench/cutter/force_N",
                   "plots/footpad_loads/deck", "plots/particles_per_region/region_cup",
                   "plots/volume_mass/cup", "world/forces/deck", "world/forces/tool_cutter"):
        assert entities[entity]["frames"] == 5, entity
    assert entities["phase"]["frames"] == 2  # plunge, then retract


def test_blueprint_opens_the_key_plots_of_a_run():
    from twin.recording import key_plot_groups

    arrays = {"time_s": [], "sensor.base_ft_force": [], "sensor.plunge_pos": [],
              "tool.cutter.force_N": [], "volume.cup.mass_kg": [], "sensor.wrist_ft_torque": []}
    # F/T sensors first, joint-position sensors left out of the blueprint
    assert key_plot_groups(arrays) == ("base_ft", "wrist_ft", "tool_wrench", "volume_mass")


ROWS = 20  # 4 ms of the coupled lander run at the 0.2 ms MuJoCo step, every step recorded


@pytest.fixture(scope="module")
def lander_recording(tmp_path_factory):
    """`twin run dual_rasp_lander_reaction_check`, shrunk: 4 ms, 10 ms settling, 240 particles."""
    from twin import cli

    out = tmp_path_factory.mktemp("lander") / "run"
    status = cli.main(["run", "dual_rasp_lander_reaction_check", "--out", str(out), "--scale",
                       "0.1", "--no-progress", "--set", "twin.duration_s=0.004",
                       "--set", "twin.lander_check.settle_s=0.01",
                       "--set", "twin.particle_frames=4"])
    assert status == 0
    return out


def test_lander_run_recording_is_complete(lander_recording):
    """Issue 2: body tree under MJCF names, meshes, decimated particles with radii and colours,
    force arrows (tool wrench, footpad reactions), the scalar series, phase text, on sim_time."""
    from twin.twin_run import build_model
    from twin.scenario import load_raw, validate

    entities = summarise(lander_recording / "recording.rrd")
    model = build_model(validate(load_raw("dual_rasp_lander_reaction_check")).blocks["twin"].model)
    for path in body_paths(model)[1:]:  # lander, arm and tool bodies
        assert entities[path]["frames"] == ROWS, path
    assert "world/lander_link/arm_base_link" in body_paths(model)
    for mesh in ("world/lander_link/deck_visual",
                 "world/lander_link/arm_base_link/shoulder_link/boom_link/rasp_mount_link/"
                 "rasp_head_link/cutter_left_link/cutter_left_visual"):
        assert entities[mesh]["static"]
        assert "Mesh3D:vertex_positions" in entities[mesh]["components"]
    particles = entities["world/particles"]
    assert particles["frames"] == 4  # particle_frames = 4 snapshots
    assert {"Points3D:radii", "Points3D:colors"} <= set(particles["components"])
    arrows = ["tool_cutter_left", "tool_cup", "sampling_force", "footpad1_geom",
              "footpad1_geom_mistral", "footpad3_geom"]
    plots = ["rasp_ft/force", "arm_base_ft/torque", "tool_wrench/cutter_left/force_N",
             "tool_wrench/sampling_force_N", "footpad_loads/footpad2_geom",
             "footpad_loads/footpad2_geom_mistral", "margins/footpad1_geom/slide_N",
             "margins/footpad1_geom/lift_N", "margins/footpad1_geom/slide_mistral_N",
             "margins/utilisation", "particles_per_region/status_in_flight",
             "volume_mass/cup"]
    for entity in [f"world/forces/{a}" for a in arrows] + [f"plots/{p}" for p in plots]:
        assert entities[entity]["frames"] == ROWS, entity
    assert entities["phase"]["frames"] == 1  # spin+approach throughout the first 4 ms
    # everything that changes is on the sim_time timeline (frames counts its distinct values)
    assert all(e["frames"] > 0 for e in entities.values() if not e["static"])


def test_lander_run_blueprint_opens_3d_view_and_key_plots(lander_recording):
    from twin.recording import blueprint_views

    views = blueprint_views(lander_recording / "recording.rrd")
    assert ("3D", "world", "3-D") in views
    plots = {origin for kind, origin, _ in views if kind == "TimeSeries"}
    assert {"plots/rasp_ft", "plots/arm_base_ft", "plots/footpad_loads", "plots/margins",
            "plots/particles_per_region", "plots/volume_mass", "plots/tool_wrench"} <= plots
    assert ("TextLog", "phase", "phase") in views


def arrow_lengths(path) -> dict[str, float]:
    """Longest arrow drawn at each ``world/forces/<name>`` entity of a recording, m."""
    from rerun.chunk import RrdReader

    lengths = {}
    for chunk in RrdReader(path).stream():
        entity = str(chunk.entity_path).lstrip("/")
        if entity.startswith("world/forces/") and not chunk.is_static:
            vectors = chunk.to_record_batch().column("Arrows3D:vectors").to_pylist()
            longest = max(np.linalg.norm(np.array(v), axis=1).max() for v in vectors)
            name = entity[len("world/forces/"):]
            lengths[name] = max(lengths.get(name, 0.0), longest)
    return lengths


def test_footpad_arrows_share_one_scale(lander_recording):
    lengths = arrow_lengths(lander_recording / "recording.rrd")
    # the largest footpad reaction (MuJoCo or MISTRAL) is drawn 0.5 m long (float32: 1e-6)
    reactions = [v for k, v in lengths.items() if k.startswith("footpad")]
    assert len(reactions) == 6 and max(reactions) == pytest.approx(0.5, rel=1e-6)


def test_tool_arrows_are_scaled_apart_from_reactions(tmp_path):
    from twin.recording import ARROW_LENGTH_M, record_timeseries

    model = mujoco.MjModel.from_xml_string(MJCF)
    t = np.arange(4) * 0.01
    arrays = {"time_s": t, "joint_qpos": np.zeros((4, 2)),
              "tool.cutter.force_N": np.outer(t, [0.0, 0.3, 0.4]),   # millinewtons, peak 15 mN
              "footpad.deck.force_N": np.tile([0.0, 0.0, 50.0], (4, 1))}
    with Recorder(tmp_path / "r.rrd", model) as rec:
        record_timeseries(rec, arrays, tool_bodies={"cutter": "tool_link"})
    lengths = arrow_lengths(tmp_path / "r.rrd")
    assert lengths["tool_cutter"] == pytest.approx(ARROW_LENGTH_M["tool"], rel=1e-6)
    assert lengths["deck"] == pytest.approx(ARROW_LENGTH_M["reactions"], rel=1e-6)
