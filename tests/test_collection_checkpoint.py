"""A library case run with on-disk checkpoints (``collection_studies.run_tracked``, the ``run``
command): stopped after a checkpoint and resumed, it gives the uninterrupted run's tracker
history, entered set and figures bit for bit."""

import json

import numpy as np
import pytest
import yaml

from twin import collection_studies as cs

CASE = "dual_rasp_collection_1g_10000rpm_ci.yaml"
# 1 g, 10000 RPM: the first grains enter the cup at 0.044-0.046 s (seed 0; the instant moves
# between hosts by a sample, as their floating point differs); 11 are in by 0.060 s on an AMD EPYC
END_S = 0.060
NOT_COMPARED = {"coupling_wall_time_s", "wall_time_s", "end_s", "cpu_s"}  # timings, legs


def _stop_between_entries(cup_history: list) -> float:
    """A stop instant with some but not all of the run's entries before it: 1 ms after the
    first tracker sample (every 2 ms) that counts an entry, where the sample with the final count
    comes two samples later or more, so the count at the stop is between the two."""
    entered = [(row[0], row[2]) for row in cup_history]
    first = next(t for t, count in entered if count >= 1)
    last = next(t for t, count in entered if count == entered[-1][1])
    assert last - first >= 0.004 - 1e-9, (first, last)  # else the entered set is not carried
    return first + 0.001


class StopAfterSave(cs.Checkpointer):
    """A checkpointer that asks for a stop (as SIGINT does) once it has saved a checkpoint."""

    def save(self, *args, **kwargs):
        super().save(*args, **kwargs)
        self.request_stop()


def _figures(figures: dict) -> dict:
    return json.loads(json.dumps({k: v for k, v in figures.items() if k not in NOT_COMPARED},
                                 default=float))


def test_stopped_after_a_checkpoint_then_resumed_equals_the_uninterrupted_run(tmp_path,
                                                                              monkeypatch):
    raw = cs.scenario(CASE)
    raw["twin"]["duration_s"] = END_S
    _, clean_tracker, clean = cs.run_tracked(raw, seed=0)
    stop_s = _stop_between_entries(clean["cup_history"])

    monkeypatch.setattr(cs, "Checkpointer", StopAfterSave)
    stopped = tmp_path / "stopped" / "checkpoint"
    try:
        cs.run_tracked(raw, 0, checkpoint_dir=stopped, checkpoint_every_s=stop_s)
    except cs.CaseInterrupted as exc:
        partial = exc.figures
    else:
        raise AssertionError("the run was not stopped")
    monkeypatch.undo()
    # the partial figures: the state at the stop, its history the clean run's up to there
    assert stop_s < partial["end_s"] < END_S
    assert 1 <= partial["entered_particles"] < clean["entered_particles"]
    assert partial["cup_history"][:-1] == [
        row for row in clean["cup_history"] if row[0] <= partial["end_s"]]

    # resumed (a copy of the checkpoint resumes through the command below)
    command = tmp_path / "command"
    (command / "checkpoint").mkdir(parents=True)
    for file in stopped.iterdir():
        (command / "checkpoint" / file.name).write_bytes(file.read_bytes())
    _, tracker, resumed = cs.run_tracked(raw, 0, checkpoint_dir=stopped,
                                         checkpoint_every_s=stop_s)
    assert tracker.history == clean_tracker.history
    np.testing.assert_array_equal(tracker.entered, clean_tracker.entered)
    np.testing.assert_array_equal(tracker.retained, clean_tracker.retained)
    assert _figures(resumed) == _figures(clean)
    assert abs(resumed["end_s"] - END_S) < 1e-9  # MuJoCo's time, a sum of 0.2 ms steps
    assert resumed["cpu_s"] >= partial["cpu_s"]  # the legs' CPU times add up

    # the command: stopped again 1 ms into its leg (exit 130, the figures so far in
    # partial.json), then run on to the end by the same command
    file = tmp_path / "case.yaml"
    file.write_text(yaml.safe_dump(raw, sort_keys=False))
    args = ["run", str(file), str(command), "--checkpoint-every-s", "0.001", "--no-progress"]
    monkeypatch.setattr(cs, "Checkpointer", StopAfterSave)
    assert cs.main(args) == 130
    monkeypatch.undo()
    again = json.loads((command / "partial.json").read_text())
    assert partial["end_s"] < again["end_s"] < END_S and not (command / "figures.json").exists()
    assert cs.main(args) == 0
    written = json.loads((command / "figures.json").read_text())
    assert _figures(written) == _figures(clean)
    assert written["cpu_s"] >= again["cpu_s"] >= partial["cpu_s"]
    with pytest.raises(SystemExit):  # a finished run is not run again
        cs.main(args)


def test_a_checkpoint_without_tracker_state_is_refused_in_one_line(tmp_path, capsys):
    # A twin run checkpoint holds the simulation but not which grains entered the cup: resuming
    # from it would count entries from the resume on only, so the command refuses it (exit 2,
    # one line naming the file) instead of a KeyError traceback.
    ck = cs.Checkpointer(tmp_path / "checkpoint", 1.0)
    ck.save(0.01, 5, {"step_count": np.array(5)}, {})
    assert cs.main(["run", CASE, str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "checkpoint.npz" in err and "tracker" in err and "Traceback" not in err, err
    assert len(err.splitlines()) == 1, err


def test_a_checkpoint_resumes_only_with_the_scenario_and_seed_it_was_started_with(tmp_path,
                                                                                   capsys):
    # A leg run with another --set or --seed would continue one case as another and mix their
    # figures: the command refuses it in one line (exit 2) and names the recorded setup.
    from twin.rundir import RunDir
    from twin.scenario import load_raw

    started = ["--set", "dem.pairs.1.restitution=0.5"]
    cs._check_same_setup(RunDir(tmp_path), load_raw(cs.SCENARIO_DIR / CASE, started[1:]), 0)
    assert yaml.safe_load((tmp_path / "scenario.yaml").read_text())["dem"]["pairs"][1][
        "restitution"] == 0.5
    cs.Checkpointer(tmp_path / "checkpoint", 1.0).save(0.01, 5, {"step_count": np.array(5)}, {})
    for changed in (["--set", "dem.pairs.1.restitution=0.6"], [*started, "--seed", "1"], []):
        assert cs.main(["run", CASE, str(tmp_path), "--no-progress", *changed]) == 2
        err = capsys.readouterr().err.strip()
        assert "another scenario" in err and "Traceback" not in err, err
        assert len(err.splitlines()) == 1, err
    # the recorded setup passes, on to the checkpoint's own check (it has no tracker state)
    assert cs.main(["run", CASE, str(tmp_path), "--no-progress", *started]) == 2
    assert "tracker" in capsys.readouterr().err
