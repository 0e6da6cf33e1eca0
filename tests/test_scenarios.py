"""The scenario library: every file validates and runs at a small --scale; bad inputs give one
clear line naming the key and a non-zero exit, never a traceback."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from dem.errors import InputError
from twin import cli
from twin.scenario import library, load_raw, min_scale, scale_scenario, validate

FILES = library()
SMOKE_SCALE = 0.001  # a 187,500-particle bed becomes ~190 particles (small beds: less shrunk)
SMOKE_DURATION_S = 2e-3  # longer runs are cut to this (a drop test's bounce takes 0.3 ms)


def _smoke(raw: dict) -> dict:
    """A scenario shrunk in time for the smoke run (--scale shrinks it in particles): durations
    cut to SMOKE_DURATION_S, an inclined-plane experiment to a 1 degree bracket; a sweep keeps
    two values of its first set (and no factorial). Beds settle as the scenario says (a bed
    that is still moving can blow up a scenario's fixed time step); they are cached."""
    for key in ("dem", "twin"):
        block = raw.get(key)
        if isinstance(block, dict):
            duration = block.get("duration_s")
            if duration is None or duration > SMOKE_DURATION_S:
                block["duration_s"] = SMOKE_DURATION_S
    if isinstance(raw.get("experiment"), dict) and raw["experiment"]["type"] == "inclined_plane":
        raw["experiment"]["tolerance_deg"] = 1.0
    sweep = raw.get("sweep")
    if raw["kind"] == "sweep":
        _smoke(sweep["base"])
        sweep["one_at_a_time"] = [{**s, "values": s["values"][:2]}
                                  for s in sweep.get("one_at_a_time", [])[:1]]
        sweep["factorial"] = [{**f, "values": f["values"][:2]} for f in sweep.get("factorial", [])]
        sweep["workers"] = 1
    return raw


def test_library_is_not_empty():
    assert len(FILES) >= 9  # 6 drop tests + 3 MISTRAL cases at least


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_scenario_validates_and_names_its_reference(path):
    raw = load_raw(path)
    scenario = validate(raw, deep=True)
    assert scenario.name == path.stem  # file name = scenario name: `twin run <name>` works
    assert "§" in scenario.header.reference or "table" in scenario.header.reference


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_scenario_runs_at_small_scale(path, tmp_path, capsys):
    raw = _smoke(load_raw(path))
    validate(raw)
    out = tmp_path / "run"
    smoke_file = tmp_path / path.name
    smoke_file.write_text(yaml.safe_dump(raw))
    scale = max(SMOKE_SCALE, min_scale(raw))
    status = cli.main(["run", str(smoke_file), "--scale", repr(scale), "--out", str(out),
                       "--no-progress"])
    assert status == 0, capsys.readouterr().err
    results = json.loads((out / "results.json").read_text())
    assert results["wall_time_s"] > 0
    info = json.loads((out / "run.json").read_text())
    assert info["versions"]["mujoco"] and info["git"]["commit"]
    assert (out / "scenario.yaml").is_file() and (out / "run.log").is_file()


BASE = "drop_ysz_150mm"
MESH = "{type: mesh, name: cutter, material: al6061, file: /nonexistent/cutter.stl}"
BAD_INPUTS = [
    # (id, --set overrides, key that the message must name, words it must contain)
    ("unknown_key", ["dem.materials.ysz.youngs_modulus=2e11"],
     "dem.materials.ysz.youngs_modulus", "did you mean 'youngs_modulus_Pa'"),
    ("wrong_type", ["dem.duration_s=[1, 2]"], "dem.duration_s", "expected a number"),
    ("negative_radius", ["dem.particles.explicit.0.radius_m=-0.0005"],
     "dem.particles.explicit.0.radius_m", "out of range"),
    ("restitution_1.5", ["dem.pairs.0.restitution=1.5"], "dem.pairs.0.restitution",
     "out of range"),
    ("missing_mesh_file", [f"dem.walls=[{MESH}]"], "cutter.file", "/nonexistent/cutter.stl"),
    ("dt_above_rayleigh", ["dem.dt_s=1e-6"], "dem.dt_s", "Rayleigh"),
    ("unknown_top_level_key", ["outputs.interval_s=1e-6"], "outputs", "did you mean 'output'"),
    ("bad_kind", ["kind=dme"], "kind", "allowed"),
]


def _validate(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "twin.cli", "validate", *args],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("case", BAD_INPUTS, ids=[c[0] for c in BAD_INPUTS])
def test_bad_input_gives_one_line_naming_the_key(case):
    _, overrides, key, words = case
    done = _validate(BASE, *(f"--set={o}" for o in overrides))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert key in lines[0] and words in lines[0], lines[0]
    assert "Traceback" not in done.stderr


def test_non_integer_time_step_ratio_names_both_steps():
    # the twin scenario's DEM step is 2e-6 s; a MuJoCo step of 201 us is 100.5 DEM steps
    done = _validate("dual_rasp_sampling_enceladus",
                     "--set=twin.coupling.mujoco_timestep_s=0.000201")
    assert done.returncode == 2
    line, = done.stderr.strip().splitlines()
    assert "twin.coupling.mujoco_timestep_s" in line and "0.000201 s" in line and "2e-06 s" in line
    assert "not an integer multiple" in line


def test_malformed_yaml_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("kind: dem\nname: bad\ndem:\n  materials: {ysz: [1, 2\n")
    done = _validate(str(bad))
    assert done.returncode == 2
    line, = done.stderr.strip().splitlines()
    assert "bad.yaml" in line and "malformed YAML at line" in line


def test_unknown_scenario_name_lists_the_library():
    done = _validate("drop_ysz_15mm")
    assert done.returncode == 2
    assert "did you mean drop_ysz_150mm" in done.stderr and "available:" in done.stderr


def test_scale_multiplies_bed_scale_only():
    raw = {"kind": "dem", "name": "b", "dem": {
        "particles": {"bed": {"scale": 0.5, "height_m": 0.03}},
        "walls": [], "duration_s": 0.1}}
    scaled = scale_scenario(raw, 0.1)
    assert scaled["dem"]["particles"]["bed"] == {"scale": pytest.approx(0.05), "height_m": 0.03}
    assert scaled["dem"]["duration_s"] == 0.1
    assert raw["dem"]["particles"]["bed"]["scale"] == 0.5  # input untouched
    explicit = {"kind": "dem", "name": "e", "dem": {"particles": {"explicit": [{"radius_m": 1}]}}}
    assert scale_scenario(explicit, 0.1) == explicit
    with pytest.raises(InputError, match="--scale"):
        scale_scenario(raw, 1.5)
    # 75 mm x sqrt(0.5 F) must stay >= 4 diameters of the default 1 mm spheres
    least = (4 * 1e-3 / (0.075 * 0.5**0.5)) ** 2
    assert min_scale(raw) == pytest.approx(least)
    with pytest.raises(InputError, match=f"use at least {least:.3g}"):
        scale_scenario(raw, 0.5 * least)


def test_flow_analysis_pools_particles_in_the_control_volume(tmp_path):
    import numpy as np

    from dem.schema import load
    from twin.analysis import AnalysisConfig, analyse

    # 2 frames x 3 particles; particle 2 is outside the box; frame 0 is before start_s
    position = np.array([[[0.5, 0, 0], [0.5, 0, 0], [5, 0, 0]]] * 2, dtype=float)
    velocity = np.array([[[9, 0, 0], [9, 0, 0], [9, 0, 0]],
                         [[1, 0, 1], [2, 0, 0], [7, 0, 0]]], dtype=float)
    np.savez(tmp_path / "particles.npz", t_s=np.array([0.0, 1.0]), position_m=position,
             velocity_mps=velocity)
    config = load(AnalysisConfig, {"flow": {"volume": {"type": "box", "min_m": [0, -1, -1],
                                                         "max_m": [1, 1, 1]}, "start_s": 0.5}})
    flow = analyse(config, tmp_path)["flow"]
    assert flow["speed_mps"]["count"] == 2
    assert flow["speed_mps"]["mean"] == pytest.approx((2**0.5 + 2) / 2, rel=1e-12)
    # elevation = atan2(v·up, v·forward): 45 deg and 0 deg
    assert sorted([flow["elevation_deg"]["p25"], flow["elevation_deg"]["p75"]]) == \
        pytest.approx([11.25, 33.75])  # linear interpolation between 0 and 45


def test_drop_test_experiment_reads_the_rebound(tmp_path):
    import numpy as np

    from twin.experiment import measure

    raw = load_raw("drop_ysz_150mm")
    scenario = validate(raw)
    # a sampled bounce: falls at 1.7 m/s, touches (z < r), leaves at 1.1 m/s
    z = np.array([0.6, 0.52, 0.49, 0.48, 0.49, 0.51, 0.55]) * 1e-3
    vz = np.array([-1.7, -1.7, -1.2, 0.0, 0.8, 1.1, 1.1])
    position = np.zeros((7, 1, 3))
    position[:, 0, 2] = z
    velocity = np.zeros((7, 1, 3))
    velocity[:, 0, 2] = vz
    np.savez(tmp_path / "particles.npz", t_s=np.arange(7.0), position_m=position,
             velocity_mps=velocity)
    figures = measure(scenario.blocks["experiment"], scenario.blocks["dem"], tmp_path)
    assert figures["restitution_realised"] == pytest.approx(1.1 / 1.7)
    assert figures["restitution_input"] == 0.6612


def test_unknown_awake_mesh_is_refused_by_validate():
    # The twin adds its coupled meshes (cutters, guide, cup) after building the DEM, so
    # `dem.freeze.awake_meshes` is checked once they are in: validate names the bad entry and
    # lists the meshes that do exist.
    done = _validate("dual_rasp_collection_1g_10000rpm_ci_steady",
                     "--set=dem.freeze.awake_meshes=[cutter_left, no_such_mesh]")
    assert done.returncode == 2, done.stderr
    line = done.stderr.strip()
    assert "dem.freeze.awake_meshes.1" in line and "'no_such_mesh'" in line, line
    assert "cutter_left" in line and "cup" in line and "Traceback" not in line, line
