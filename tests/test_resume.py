"""Resumable runs: a run killed (SIGKILL) or interrupted (SIGINT) mid-way and resumed from its
checkpoint reaches the same results as an uninterrupted run with the same seed."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from twin.checkpoint import Checkpointer, Interrupted, restore_rng, rng_state

# A stepping loop with the structure of the DEM/twin runners: state arrays, a seeded generator
# drawn from every step, an output buffer, checkpoints at a simulated-time interval.
LOOP = r'''
import json, sys, time
import numpy as np
from twin.checkpoint import Checkpointer, Interrupted, restore_rng, rng_state
from twin.rundir import atomic_write_json

out, seed, n_steps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
dt = 1e-3
with Checkpointer(out + "/checkpoint", interval_s=20 * dt) as ck:
    saved = ck.load()
    if saved is None:
        rng = np.random.default_rng(seed)
        x = np.zeros((50, 3)); v = np.zeros((50, 3)); step = 0; trace = np.zeros(0)
    else:
        rng = restore_rng(saved.meta["rng"])
        x, v, trace = saved.arrays["x"], saved.arrays["v"], saved.arrays["trace"]
        step = saved.meta["step"]
    try:
        while step < n_steps:
            v += dt * rng.normal(size=v.shape)
            x += dt * v
            step += 1
            trace = np.append(trace, x[:, 2].mean())
            time.sleep(0.002)
            ck.poll(step * dt, step, lambda: ({"x": x, "v": v, "trace": trace},
                                              {"rng": rng_state(rng)}))
    except Interrupted as exc:
        print(f"{exc}; resume by running again", file=sys.stderr)
        sys.exit(130)
atomic_write_json(out + "/results.json", {"x_mean": x.mean(), "steps": step,
                                          "v_rms": float(np.sqrt((v**2).mean())),
                                          "trace_sum": trace.sum()})
'''

N_STEPS = 300


def _start(out: Path, seed: int = 7) -> subprocess.Popen:
    out.mkdir(parents=True, exist_ok=True)
    return subprocess.Popen([sys.executable, "-c", LOOP, str(out), str(seed), str(N_STEPS)],
                            stderr=subprocess.PIPE, text=True)


def _wait_for(path: Path, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not path.exists():
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.02)


def _results(out: Path) -> dict:
    return json.loads((out / "results.json").read_text())


@pytest.fixture(scope="module")
def clean_results(tmp_path_factory):
    out = tmp_path_factory.mktemp("clean")
    assert _start(out).wait(timeout=120) == 0
    return _results(out)


def test_sigkill_then_resume_equals_clean_run(tmp_path, clean_results):
    process = _start(tmp_path)
    _wait_for(tmp_path / "checkpoint" / "checkpoint.npz")
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)
    assert not (tmp_path / "results.json").exists()
    # The npz is the atomic record (the json beside it is a readable copy written after it, so a
    # kill may fall between the two).
    step_at_kill = Checkpointer(tmp_path / "checkpoint").load().meta["step"]
    assert 0 < step_at_kill < N_STEPS
    assert _start(tmp_path).wait(timeout=120) == 0
    # bit-identical: same seed, generator state restored from the checkpoint
    assert _results(tmp_path) == clean_results


def test_sigint_checkpoints_and_exits_cleanly(tmp_path, clean_results):
    process = _start(tmp_path)
    _wait_for(tmp_path / "checkpoint" / "checkpoint.npz")
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 130
    assert "interrupted at t =" in stderr and "Traceback" not in stderr
    assert _start(tmp_path).wait(timeout=120) == 0
    assert _results(tmp_path) == clean_results


def test_checkpoint_interval_and_rng_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    rng.normal(size=10)
    ck = Checkpointer(tmp_path, interval_s=0.5)
    assert not ck.due(0.0)
    assert not ck.due(0.4)
    assert ck.due(0.5)
    ck.save(0.5, 5, {"a": np.arange(3)}, {"rng": rng_state(rng)})
    assert not ck.due(0.9)
    saved = Checkpointer(tmp_path).load()
    assert saved.meta["step"] == 5 and saved.meta["time_s"] == 0.5
    np.testing.assert_array_equal(saved.arrays["a"], np.arange(3))
    assert restore_rng(saved.meta["rng"]).normal() == rng.normal()


def test_poll_after_stop_request_saves_then_raises(tmp_path):
    ck = Checkpointer(tmp_path, interval_s=None)
    ck.poll(0.1, 1, lambda: pytest.fail("no checkpoint is due"))
    ck.request_stop()
    with pytest.raises(Interrupted):
        ck.poll(0.2, 2, lambda: ({"a": np.ones(2)}, {}))
    assert Checkpointer(tmp_path).load().meta["step"] == 2


# --- the real thing: `twin run` of a DEM scenario killed mid-way, then `twin run --resume` ------

TIMING_KEYS = {"wall_s", "wall_time_s", "coupling_wall_time_s"}  # differ run to run


def _twin(*args: str, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "twin.cli", *args], stderr=subprocess.PIPE,
                            text=True, **popen)


def _figures(run_dir: Path) -> dict:
    return {k: v for k, v in _results(run_dir).items() if k not in TIMING_KEYS}


def _clean_and_killed_then_resumed(args: list[str], tmp_path: Path) -> tuple[Path, Path]:
    """Run directories of `twin run ARGS`: one run clean, one SIGKILLed once it has written a
    checkpoint and then resumed (the test is skipped if that run finished before the kill)."""
    clean, killed = tmp_path / "clean", tmp_path / "killed"
    assert _twin("run", *args, "--out", str(clean)).wait(timeout=600) == 0
    process = _twin("run", *args, "--out", str(killed))
    _wait_for(killed / "checkpoint" / "checkpoint.npz", timeout_s=600)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=60)
    if (killed / "results.json").exists():
        pytest.skip("the run finished before it could be killed")
    resumed = _twin("run", "--resume", str(killed))
    assert resumed.wait(timeout=600) == 0, resumed.stderr.read()
    return clean, killed


def test_dem_run_killed_or_interrupted_then_resumed_equals_clean_run(tmp_path):
    args = ["drop_ysz_150mm", "--set", "dem.duration_s=1.5e-3", "--set", "output.interval_s=1e-5",
            "--checkpoint-every", "1e-4", "--no-progress"]
    clean, killed = _clean_and_killed_then_resumed(args, tmp_path)
    assert _figures(killed) == _figures(clean)

    # Ctrl-C: checkpoint, one line telling how to resume, exit 130; the resume ends the same
    stopped = tmp_path / "stopped"
    process = _twin("run", *args, "--out", str(stopped))
    _wait_for(stopped / "checkpoint" / "checkpoint.npz", timeout_s=600)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    if (stopped / "results.json").exists():
        pytest.skip("the run finished before it could be interrupted")
    assert process.returncode == 130, stderr
    assert f"resume with: twin run --resume {stopped}" in stderr and "Traceback" not in stderr
    assert _twin("run", "--resume", str(stopped)).wait(timeout=600) == 0
    assert _figures(stopped) == _figures(clean)


ARM_MJCF = """
<mujoco model="resume_arm">
  <option integrator="implicitfast" timestep="0.0002"/>
  <worldbody>
    <body name="arm_link" pos="0 0 0.1">
      <joint name="shoulder_joint" type="hinge" axis="0 1 0"/>
      <geom name="arm_geom" type="capsule" size="0.01 0.05" pos="0.05 0 0" zaxis="1 0 0"/>
    </body>
  </worldbody>
  <actuator><position name="shoulder" joint="shoulder_joint" kp="10"/></actuator>
</mujoco>
"""


def test_twin_run_killed_then_resumed_equals_clean_run(tmp_path):
    import yaml

    (tmp_path / "arm.xml").write_text(ARM_MJCF)
    scenario = tmp_path / "arm.yaml"
    scenario.write_text(yaml.safe_dump({
        "kind": "twin", "name": "arm_resume", "reference": "test (MuJoCo only)",
        "twin": {"model": {"file": str(tmp_path / "arm.xml"), "keyframe": None},
                 "motions": [{"type": "rotate", "name": "swing", "joint": "shoulder_joint",
                              "angle_deg": 30, "rate_degps": 10, "ramp_s": 0.5}],
                 "coupling": {"servo_frequency_hz": 100.0}, "duration_s": 4.0}}))
    args = [str(scenario), "--checkpoint-every", "0.05", "--no-progress"]
    clean, killed = _clean_and_killed_then_resumed(args, tmp_path)
    assert _figures(killed) == _figures(clean)
    with np.load(clean / "timeseries.npz") as a, np.load(killed / "timeseries.npz") as b:
        assert a.files == b.files
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
