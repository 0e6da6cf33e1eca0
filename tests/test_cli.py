"""The twin command: list, validate, run into a run directory, mistral, sweep, and clean errors."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from twin import cli
from twin.scenario import LIBRARY_DIR, library


def _twin(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "twin.cli", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


def test_list_shows_every_scenario_with_kind_and_reference(capsys):
    assert cli.main(["list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(library())
    by_name = {line.split()[0]: line.split()[1] for line in lines}
    assert by_name["mistral_phoenix"] == "mistral"
    assert by_name["drop_ysz_150mm"] == "dem"
    assert all("table" in line or "§" in line for line in lines)


def test_validate_ok_message(capsys):
    assert cli.main(["validate", "mistral_phoenix"]) == 0
    assert "ok (mistral scenario 'mistral_phoenix')" in capsys.readouterr().out


def test_run_writes_a_complete_run_directory(tmp_path):
    # default directory: runs/<name>-<UTC timestamp> under the working directory
    done = _twin("run", str(LIBRARY_DIR / "mistral_enceladus_3leg.yaml"),
                 "--set", "lander.footpad_mu=0.75", "--seed", "3", "--no-progress", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert run_dir.name.startswith("mistral_enceladus_3leg-20") and run_dir.name.endswith("Z")
    results = json.loads((run_dir / "results.json").read_text())
    # the override reached the model: fig. 2.23 reads about 8 N at mu = 0.75 (model: 8.02 N)
    assert results["fs_max_N"] == pytest.approx(8.02, abs=0.01)
    assert results["wall_time_s"] > 0
    info = json.loads((run_dir / "run.json").read_text())
    assert info["overrides"] == ["lander.footpad_mu=0.75"] and info["seed"] == 3
    assert set(info["versions"]) >= {"python", "mujoco", "numba", "numpy", "rerun-sdk"}
    assert len(info["git"]["commit"]) == 40 and isinstance(info["git"]["dirty"], bool)
    scenario = yaml.safe_load((run_dir / "scenario.yaml").read_text())
    assert scenario["lander"]["footpad_mu"] == 0.75
    resolved = json.loads((run_dir / "resolved.json").read_text())
    assert resolved["lander"]["footpad_mu"] == 0.75
    assert "running mistral scenario" in (run_dir / "run.log").read_text()
    assert sorted(run_dir.glob("*.png"))  # the envelope plot
    # replayable: the saved scenario runs again to the same figure
    again = _twin("run", str(run_dir / "scenario.yaml"), "--out", str(tmp_path / "again"),
                  "--no-progress")
    assert again.returncode == 0, again.stderr
    assert json.loads((tmp_path / "again" / "results.json").read_text())["fs_max_N"] == \
        results["fs_max_N"]


def test_run_refuses_a_finished_run_directory(tmp_path):
    out = tmp_path / "r"
    assert cli.main(["run", "mistral_phoenix", "--out", str(out), "--no-progress"]) == 0
    done = _twin("run", "mistral_phoenix", "--out", str(out))
    assert done.returncode == 2 and "already holds a finished run" in done.stderr
    done = _twin("run", "--resume", str(out))
    assert done.returncode == 2 and "already finished" in done.stderr


def test_resume_needs_a_run_directory(tmp_path):
    done = _twin("run", "--resume", str(tmp_path))
    assert done.returncode == 2
    assert "run.json" in done.stderr or "scenario.yaml" in done.stderr
    assert "Traceback" not in done.stderr


def test_mistral_json(tmp_path):
    done = _twin("mistral", "mistral_enceladus_3leg", "--json", "--out", str(tmp_path),
                 "--set", "sweep.x.num=3")
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert {"fs_max_N", "limit", "footpad", "reactions_N"} <= set(report)
    assert report["limit"] == "slide"


def test_mistral_refuses_other_kinds():
    done = _twin("mistral", "drop_ysz_150mm")
    assert done.returncode == 2 and "kind: mistral" in done.stderr


def test_sweep_command_with_base_file(tmp_path):
    base = yaml.safe_load((LIBRARY_DIR / "mistral_enceladus_3leg.yaml").read_text())
    del base["sweep"]
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    (tmp_path / "sweep.yaml").write_text(yaml.safe_dump({
        "kind": "sweep", "name": "mu_sweep", "reference": "fig. 2.23",
        "sweep": {"base": "base.yaml", "workers": 1,
                  "factorial": [{"field": "lander.footpad_mu", "values": [0.5, 0.75]}],
                  "metrics": [{"name": "fs", "kind": "other",
                               "statistics": {"average": "fs_max_N"}}]}}))
    assert _twin("validate", "sweep.yaml", cwd=tmp_path).returncode == 0
    done = _twin("sweep", "sweep.yaml", "--out", "out", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "2 of 2 points finished, 0 failed" in done.stdout
    rows = (tmp_path / "out" / "points.csv").read_text().splitlines()
    assert rows[0] == "id,labels,lander.footpad_mu,fs average,status"
    assert sorted(float(r.split(",")[3]) for r in rows[1:]) == pytest.approx([2.353, 8.021],
                                                                              abs=1e-3)


def test_sweep_with_invalid_point_names_the_entry(tmp_path):
    base = yaml.safe_load((LIBRARY_DIR / "mistral_enceladus_3leg.yaml").read_text())
    (tmp_path / "sweep.yaml").write_text(yaml.safe_dump({
        "kind": "sweep", "name": "bad_sweep",
        "sweep": {"base": base, "one_at_a_time": [
            {"code": "L", "field": "lander.legs", "values": [3, 5]}]}}))
    done = _twin("validate", str(tmp_path / "sweep.yaml"))
    assert done.returncode == 2
    assert "sweep.one_at_a_time.0.values.1" in done.stderr and "lander.legs" in done.stderr


def test_errors_are_one_line_without_traceback(tmp_path):
    for args in (["validate", str(tmp_path / "missing.yaml")],
                 ["run", "mistral_phoenix", "--scale", "2"],
                 ["run", "mistral_phoenix", "--set", "novalue"],
                 ["run"]):
        done = _twin(*args)
        assert done.returncode == 2, args
        assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr, args


TWIN_MJCF = """
<mujoco model="twin_cli_test">
  <option integrator="implicitfast" timestep="0.0002"/>
  <worldbody>
    <geom name="floor" type="plane" size="0.2 0.2 0.01"/>
    <body name="arm_link" pos="0 0 0.1">
      <joint name="shoulder_joint" type="hinge" axis="0 1 0"/>
      <geom name="arm_geom" type="capsule" size="0.01 0.05" pos="0.05 0 0" zaxis="1 0 0"/>
      <body name="tool_link" pos="0.1 0 0">
        <geom name="tool_geom" type="box" size="0.01 0.01 0.01"/>
      </body>
    </body>
  </worldbody>
  <actuator><position name="shoulder" joint="shoulder_joint" kp="10"/></actuator>
</mujoco>
"""


def test_twin_run_records_the_body_tree(tmp_path):
    from twin.recording import summarise

    (tmp_path / "arm.xml").write_text(TWIN_MJCF)
    (tmp_path / "arm.yaml").write_text(yaml.safe_dump({
        "kind": "twin", "name": "arm_only", "reference": "test (MuJoCo only, no particles)",
        "twin": {"model": {"file": str(tmp_path / "arm.xml"), "keyframe": None},
                 "hold_joints": ["shoulder_joint"], "duration_s": 0.01}}))
    out = tmp_path / "run"
    assert cli.main(["run", str(tmp_path / "arm.yaml"), "--out", str(out), "--no-progress"]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["mujoco_steps"] == 50  # 0.01 s / 0.0002 s
    entities = summarise(out / "recording.rrd")
    # one frame per recorded MuJoCo step, under paths mirroring the MJCF body tree
    assert entities["world/arm_link"]["frames"] == 50
    assert entities["world/arm_link/tool_link"]["frames"] == 50
    assert entities["world/arm_link/tool_link/tool_geom"]["static"]
    assert (out / "timeseries.png").stat().st_size > 0


@pytest.mark.parametrize("kind, key", [("dem", "dem.pairs.restitution"),
                                       ("sweep", "sweep.one_at_a_time.baseline"),
                                       ("mistral", "lander.footpad_mu")])
def test_schema_documents_every_key(kind, key, capsys):
    assert cli.main(["schema", kind]) == 0
    rows = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    assert key in rows and len(rows[key].split()) > 2  # type and documentation follow the key


def test_bench_dem_json():
    done = _twin("bench", "dem", "--particles", "500", "--steps", "5", "--mode", "tsuji", "--json")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert {"particles", "threads", "steps", "wall_s", "particle_steps_per_s"} <= set(result)
    assert result["particles"] == 500 and result["steps"] == 5
    assert result["restitution_mode"] == "tsuji"


def test_bench_dem_missing_bed_file():
    done = _twin("bench", "dem", "--bed", "/nonexistent/bed.npz")
    assert done.returncode == 2 and "--bed: /nonexistent/bed.npz: no such file" in done.stderr
