"""Measurement records of the sim-to-real diagnosis: bad files fail naming file, line, column."""

import numpy as np
import pytest

from twin.gap import selftest
from twin.gap.records import RecordError, load_record


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """A synthetic tracks record and a signals record written by the selftest generator."""
    root = tmp_path_factory.mktemp("records")
    rng = np.random.default_rng(0)
    specs = {s["name"]: s for s in selftest.campaign(holdout=False)}
    out = {}
    for name in ("tracks_train", "arm_1g_train", "impacts_train"):
        spec = specs[name]
        raw = selftest._truth_raw(spec["scenario"], spec.get("conditions", {}), "none", {}, [])
        out[name] = selftest.write_record(root / name, spec, raw, rng)
    return out


def _copy(src, dst):
    dst.mkdir()
    for f in src.iterdir():
        (dst / f.name).write_text(f.read_text())
    return dst


def _error(folder) -> RecordError:
    with pytest.raises(RecordError) as err:
        load_record(folder)
    return err.value


def test_good_records_load(good):
    tracks = load_record(good["tracks_train"]).tracks
    assert len(tracks.t_s) == 16 and tracks.position_m[0].shape == (41, 3)
    signals = load_record(good["arm_1g_train"]).signals
    assert set(signals.channels) == {"scoop_acc_x_mps2", "scoop_acc_z_mps2"}
    assert len(load_record(good["impacts_train"]).observables) == 5


def test_missing_column(good, tmp_path):
    folder = _copy(good["tracks_train"], tmp_path / "r")
    text = (folder / "tracks.csv").read_text().replace("z_m,", "height_m,", 1)
    (folder / "tracks.csv").write_text(text)
    err = _error(folder)
    assert err.path.endswith("tracks.csv:1:7") and "missing column 'z_m'" in err.message


def test_unknown_channel(good, tmp_path):
    folder = _copy(good["arm_1g_train"], tmp_path / "r")
    text = (folder / "signals.csv").read_text().replace("scoop_acc_z_mps2", "scoop_jerk", 1)
    (folder / "signals.csv").write_text(text)
    err = _error(folder)
    assert err.path.endswith("signals.csv:1:3") and "unknown column 'scoop_jerk'" in err.message


def test_non_monotonic_time_and_nan(good, tmp_path):
    folder = _copy(good["tracks_train"], tmp_path / "r")
    lines = (folder / "tracks.csv").read_text().splitlines()
    cells = lines[5].split(",")
    cells[1] = "0.0"  # line 6 of the file: track t0, 5th sample back at t = 0
    lines[5] = ",".join(cells)
    (folder / "tracks.csv").write_text("\n".join(lines) + "\n")
    err = _error(folder)
    assert err.path.endswith("tracks.csv:6:2") and "does not increase" in err.message
    cells[1], cells[3] = "0.004", "nan"
    lines[5] = ",".join(cells)
    (folder / "tracks.csv").write_text("\n".join(lines) + "\n")
    err = _error(folder)
    assert err.path.endswith("tracks.csv:6:4") and "not finite" in err.message


def test_unknown_scenario_points_at_the_yaml_node(good, tmp_path):
    folder = _copy(good["impacts_train"], tmp_path / "r")
    text = (folder / "record.yaml").read_text()
    first = text.splitlines()[0]
    (folder / "record.yaml").write_text(text.replace(first, "scenario: drop_ysz_150", 1))
    err = _error(folder)
    assert err.path.endswith("record.yaml:1:11") and "no such scenario" in err.message
    assert "drop_ysz_150mm" in err.message  # close-match suggestion


def test_bad_observable_names_the_key(good, tmp_path):
    folder = _copy(good["impacts_train"], tmp_path / "r")
    text = (folder / "record.yaml").read_text().replace("probe: drop_restitution",
                                                       "probe: drop_test", 1)
    (folder / "record.yaml").write_text(text)
    err = _error(folder)
    line = next(i for i, s in enumerate(text.splitlines(), 1) if "probe: drop_test" in s)
    assert err.path.endswith(f"record.yaml:{line}:12") and "not a probe" in err.message


def _with_track_regions(good, tmp_path, regions: str):
    folder = _copy(good["tracks_train"], tmp_path / "r")
    text = (folder / "record.yaml").read_text()
    text = text.replace("  position_sigma_m:", f"  regions:\n{regions}  position_sigma_m:", 1)
    (folder / "record.yaml").write_text(text)
    return folder


def test_track_regions_split_the_tracks_term(good, tmp_path):
    from twin.gap.diagnose import Twin

    folder = _with_track_regions(good, tmp_path, (
        "    west: {min_m: [-1, -1, -1], max_m: [0, 1, 1]}\n"
        "    east: {min_m: [0, -1, -1], max_m: [1, 1, 1]}\n"))
    record = load_record(folder)
    groups = record.tracks.by_region()
    assert set(groups) == {"west", "east"} and sum(map(len, groups.values())) == 16
    split = [t for t in Twin().terms(record) if t.kind == "tracks"]
    whole = [t for t in Twin().terms(load_record(good["tracks_train"])) if t.kind == "tracks"]
    assert sorted(t.region for t in split) == ["east", "west"] and whole[0].region == ""
    # the χ² is a sum over tracks: the regions' terms add up to the whole (round-off)
    assert sum(t.deviance for t in split) == pytest.approx(whole[0].deviance, rel=1e-9)
    assert sum(t.n_points for t in split) == whole[0].n_points


def test_track_outside_every_region_names_its_first_row(good, tmp_path):
    folder = _with_track_regions(good, tmp_path,
                                 "    east: {min_m: [0, -1, -1], max_m: [1, 1, 1]}\n")
    err = _error(folder)
    rows = (folder / "tracks.csv").read_text().splitlines()
    firsts = {}  # track id -> (line, x of its first sample), in file order
    for i, row in enumerate(rows[1:], 2):
        firsts.setdefault(row.split(",")[0], (i, float(row.split(",")[2])))
    track, (line, _) = next((k, v) for k, v in firsts.items() if v[1] < 0)
    assert f"track {track!r}" in err.message and "in no region" in err.message
    # the first track starting west, at its first row and its x_m column
    assert err.path.endswith(f"tracks.csv:{line}:3")
