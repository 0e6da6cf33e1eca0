"""Measurement records (the "real" side of a sim-to-real diagnosis): loading and validation.

A record is a folder holding ``record.yaml`` and optional CSV files (format: docs/gap.md).
Every defect is reported as :class:`RecordError`, an ``InputError`` whose path is
``FILE:LINE:COLUMN`` (1-based; the YAML node or the CSV cell at fault), never a traceback.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from dem.errors import InputError

PROBES = {
    # probe name: (required argument keys, optional keys with defaults)
    "drop_restitution": (("drop_height_m",), {}),
    "pair_restitution": (("speed_mps",), {}),
    "rolling_distance": (("speed_mps", "duration_s"), {}),
    "collection_ratio": (("diameter_m", "reference_diameter_m"),
                         {"density_kgm3": 2650.0, "reference_density_kgm3": 2650.0,
                          "distance_m": 0.05, "tip_speed_mps": 6.8}),
}
"""Scalar observables a record may hold, by the twin probe that predicts them (twin.gap.probes)."""

SIGNAL_CHANNELS = ("scoop_acc_x_mps2", "scoop_acc_y_mps2", "scoop_acc_z_mps2")
"""Channels the twin's signal probe produces: the tool-site acceleration, world axes."""

TRACK_COLUMNS = ("track_id", "t_s", "x_m", "y_m", "z_m")
RECORD_KEYS = ("scenario", "conditions", "phases", "observables", "tracks", "signals",
               "provenance")


class RecordError(InputError):
    """A defect in a record file, located as ``FILE:LINE:COLUMN``."""

    def __init__(self, file: Path | str, line: int, column: int, message: str):
        super().__init__(f"{file}:{line}:{column}", message)

    def __reduce__(self):
        file, line, column = self.path.rsplit(":", 2)
        return (RecordError, (file, int(line), int(column), self.message))


@dataclass(frozen=True)
class Observable:
    """A scalar measurement predicted by a twin probe, or by a whole coupled study run (probe =
    the study kind of twin.gap.coupled), optionally of one phase or one region."""

    name: str
    probe: str
    value: float
    sigma: float
    args: dict[str, float]
    phase: str = ""
    region: str = ""


@dataclass(frozen=True)
class Tracks:
    """Particle tracks (figure 4.60): per track, times and positions in the scenario frame, and
    the named region (a box) its first sample lies in ("" without regions)."""

    t_s: list[np.ndarray]
    position_m: list[np.ndarray]
    diameter_m: np.ndarray
    ids: list[str]
    position_sigma_m: float
    region: tuple[str, ...] = ()

    def by_region(self) -> dict[str, list[int]]:
        """Track indices per region name ("" : all tracks when no regions are given)."""
        names = self.region or ("",) * len(self.t_s)
        out: dict[str, list[int]] = {}
        for k, name in enumerate(names):
            out.setdefault(name, []).append(k)
        return out

    def subset(self, indices: list[int]) -> "Tracks":
        """The tracks of `indices`."""
        return Tracks([self.t_s[k] for k in indices], [self.position_m[k] for k in indices],
                      self.diameter_m[indices], [self.ids[k] for k in indices],
                      self.position_sigma_m,
                      tuple(self.region[k] for k in indices) if self.region else ())


@dataclass(frozen=True)
class Signals:
    """Sampled sensor channels with their one-sigma white noise."""

    t_s: np.ndarray
    channels: dict[str, np.ndarray]
    noise_sigma: dict[str, float]
    band_hz: tuple[float, float]


@dataclass
class Record:
    """One measurement record (folder)."""

    folder: Path
    name: str
    scenario: str
    scenario_path: Path
    conditions: list[str]
    phases: dict[str, tuple[float, float]]
    observables: list[Observable]
    tracks: Tracks | None = None
    signals: Signals | None = None
    provenance: str = ""


class _Located:
    """A YAML document with the (line, column) of every node, for error messages."""

    def __init__(self, file: Path):
        self.file = file
        text = file.read_text()
        try:
            self.root = yaml.compose(text, Loader=yaml.SafeLoader)
            self.data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
            raise RecordError(file, line, col, f"not valid YAML: {exc}") from None
        if not isinstance(self.data, dict):
            raise RecordError(file, 1, 1, "expected a mapping with keys "
                                          f"{', '.join(RECORD_KEYS)}")

    def node(self, *keys) -> Any:
        node = self.root
        for key in keys:
            found = None
            if isinstance(node, yaml.MappingNode):
                for k, v in node.value:
                    if k.value == str(key):
                        found = v
            elif isinstance(node, yaml.SequenceNode) and isinstance(key, int):
                found = node.value[key] if key < len(node.value) else None
            if found is None:
                return node
            node = found
        return node

    def error(self, keys: tuple, message: str) -> RecordError:
        mark = self.node(*keys).start_mark
        return RecordError(self.file, mark.line + 1, mark.column + 1, message)


def _number(doc: _Located, keys: tuple, value: Any, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise doc.error(keys, f"{'.'.join(map(str, keys))}: expected a number, got {value!r}")
    try:
        number = float(value)
    except ValueError:
        raise doc.error(keys, f"{'.'.join(map(str, keys))}: expected a number, "
                              f"got {value!r}") from None
    if not math.isfinite(number):
        raise doc.error(keys, f"{'.'.join(map(str, keys))}: must be finite, got {value!r}")
    if positive and number <= 0:
        raise doc.error(keys, f"{'.'.join(map(str, keys))}: must be > 0, got {number:g}")
    return number


def load_record(folder: Path | str) -> Record:
    """Read and validate the record in `folder` (a folder or its ``record.yaml``).

    Raises:
        RecordError: naming the file, line and column of the first defect.
    """
    folder = Path(folder)
    if folder.name == "record.yaml":
        folder = folder.parent
    file = folder / "record.yaml"
    if not file.is_file():
        raise RecordError(file, 1, 1, "no record.yaml in this folder (a record is a folder "
                                      "holding record.yaml and optional CSV files)")
    doc = _Located(file)
    raw = doc.data
    for key in raw:
        if key not in RECORD_KEYS:
            raise doc.error((key,), f"unknown key {key!r}; allowed: {', '.join(RECORD_KEYS)}")
    if "scenario" not in raw:
        raise doc.error((), "missing key 'scenario' (a scenario name from scenarios/ or a path)")
    scenario = str(raw["scenario"])
    scenario_path = _scenario_path(doc, scenario, folder)
    conditions = _conditions(doc, raw.get("conditions") or {})
    phases = _phases(doc, raw.get("phases") or {})
    observables = _observables(doc, raw.get("observables") or {}, scenario_path)
    tracks = _tracks(doc, raw["tracks"], folder) if raw.get("tracks") else None
    signals = _signals(doc, raw["signals"], folder) if raw.get("signals") else None
    if not (observables or tracks or signals):
        raise doc.error((), "the record measures nothing: give observables, tracks or signals")
    if signals is not None and not phases:
        raise doc.error(("signals",), "signals need phases (named time windows) to be compared")
    return Record(folder, folder.name, scenario, scenario_path, conditions, phases, observables,
                  tracks, signals, str(raw.get("provenance", "")))


def _scenario_path(doc: _Located, scenario: str, folder: Path) -> Path:
    from twin.scenario import resolve_path

    local = folder / scenario
    if local.is_file():
        return local
    try:
        return resolve_path(scenario)
    except InputError as exc:
        raise doc.error(("scenario",), exc.message) from None


def _conditions(doc: _Located, raw: Any) -> list[str]:
    if isinstance(raw, dict):
        items = [(k, v) for k, v in raw.items()]
    else:
        raise doc.error(("conditions",), "conditions: expected a mapping of dotted keys to "
                                         "values (e.g. dem.effects.gas_drag.pressure_Pa: 101325)")
    out = []
    for key, value in items:
        if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
            raise doc.error(("conditions", key), f"conditions: {key!r} is not a dotted key")
        out.append(f"{key}={yaml.safe_dump(value, default_flow_style=True).strip()}"
                   .removesuffix("\n..."))
    return out


def _phases(doc: _Located, raw: Any) -> dict[str, tuple[float, float]]:
    if not isinstance(raw, dict):
        raise doc.error(("phases",), "phases: expected {name: [start_s, end_s]}")
    out = {}
    for name, window in raw.items():
        keys = ("phases", name)
        if not isinstance(window, list) or len(window) != 2:
            raise doc.error(keys, f"phases.{name}: expected [start_s, end_s]")
        start, end = (_number(doc, keys + (i,), window[i]) for i in range(2))
        if end <= start:
            raise doc.error(keys, f"phases.{name}: end {end:g} s must follow start {start:g} s")
        out[str(name)] = (start, end)
    return out


def _observables(doc: _Located, raw: Any, scenario_path: Path) -> list[Observable]:
    if not isinstance(raw, dict):
        raise doc.error(("observables",), "observables: expected {name: {probe, value, sigma, "
                                          "...}} or coupled-study observables {name: {value, "
                                          "sigma}}")
    out = []
    kind = None
    for name, item in raw.items():
        keys = ("observables", name)
        if not isinstance(item, dict):
            raise doc.error(keys, f"observables.{name}: expected a mapping with probe, value, "
                                  "sigma and the probe's arguments")
        if "probe" not in item:
            kind = kind or _study_kind(doc, scenario_path)
            out.extend(_study_observables(doc, keys, item, kind, scenario_path))
            continue
        probe = item.get("probe")
        if probe not in PROBES:
            raise doc.error(keys + ("probe",),
                            f"observables.{name}.probe: {probe!r} is not a probe; "
                            f"probes: {', '.join(PROBES)}")
        required, optional = PROBES[probe]
        for key in ("value", "sigma", *required):
            if key not in item:
                raise doc.error(keys, f"observables.{name}: missing {key!r} (probe {probe} "
                                      f"needs value, sigma, {', '.join(required)})")
        allowed = {"probe", "value", "sigma", *required, *optional}
        for key in item:
            if key not in allowed:
                raise doc.error(keys + (key,), f"observables.{name}: unknown key {key!r}; "
                                               f"allowed: {', '.join(sorted(allowed))}")
        value = _number(doc, keys + ("value",), item["value"])
        sigma = _number(doc, keys + ("sigma",), item["sigma"], positive=True)
        args = {k: _number(doc, keys + (k,), item[k], positive=True) for k in required}
        args.update({k: _number(doc, keys + (k,), item.get(k, v), positive=True)
                     for k, v in optional.items()})
        out.append(Observable(str(name), probe, value, sigma, args))
    return out


def _study_kind(doc: _Located, scenario_path: Path) -> str:
    """The coupled study kind of the record's scenario ("" if it is none)."""
    from dem.schema import load_yaml_file
    from twin.gap.coupled import study_kind

    try:
        return study_kind(load_yaml_file(scenario_path)) or ""
    except InputError as exc:
        raise doc.error(("scenario",), exc.message) from None


def _study_observables(doc: _Located, keys: tuple, item: dict, kind: str,
                       scenario_path: Path) -> list[Observable]:
    """A coupled-study observable: {value, sigma}, or {phase or region: {value, sigma}}."""
    from twin.gap.coupled import STUDIES

    name = keys[-1]
    if not kind:
        raise doc.error(keys, f"observables.{name}: no probe given, and scenario "
                              f"{scenario_path.name} is not a coupled study (a scoop chain or "
                              f"a Dual-Rasp collection); probes: {', '.join(PROBES)}")
    figures = STUDIES[kind]
    if name not in figures:
        raise doc.error(keys, f"observables.{name}: not an observable of {scenario_path.name} "
                              f"(a {kind.replace('_', ' ')}); observables: "
                              f"{', '.join(figures)}; or give a probe ({', '.join(PROBES)})")
    figure = figures[name]
    if not figure.dimension:
        return [_study_entry(doc, keys, item, kind, figure.unit, "", "")]
    out = []
    for label, entry in item.items():
        if label not in figure.labels:
            raise doc.error(keys + (label,), f"observables.{name}: {label!r} is not a "
                                             f"{figure.dimension} of this observable; "
                                             f"{figure.dimension}s: {', '.join(figure.labels)}")
        phase, region = (label, "") if figure.dimension == "phase" else ("", label)
        out.append(_study_entry(doc, keys + (label,), entry, kind, figure.unit, phase, region))
    if not out:
        raise doc.error(keys, f"observables.{name}: expected {{{figure.dimension}: {{value, "
                              f"sigma}}}} with {figure.dimension}s {', '.join(figure.labels)}")
    return out


def _study_entry(doc: _Located, keys: tuple, entry: Any, kind: str, unit: str, phase: str,
                 region: str) -> Observable:
    where = ".".join(map(str, keys))
    if not isinstance(entry, dict) or "value" not in entry or "sigma" not in entry:
        raise doc.error(keys, f"{where}: expected {{value, sigma}}")
    for key in entry:
        if key not in ("value", "sigma"):
            raise doc.error(keys + (key,), f"{where}: unknown key {key!r}; allowed: sigma, value")
    value = _number(doc, keys + ("value",), entry["value"])
    sigma = _number(doc, keys + ("sigma",), entry["sigma"], positive=True)
    low, high = (0.0, 1.0) if unit == "-" else (0.0, math.inf)
    if not low <= value <= high:
        raise doc.error(keys + ("value",), f"{where}.value: {value:g} outside "
                                           f"{'[0, 1] (a fraction)' if unit == '-' else '>= 0 g'}")
    return Observable(str(keys[1]), kind, value, sigma, {}, phase, region)


def _csv_rows(file: Path, required: tuple[str, ...], allowed_extra) -> tuple[list[str], list]:
    """Header and rows of `file`, each cell a finite float; errors name line and column."""
    if not file.is_file():
        raise RecordError(file, 1, 1, "file not found")
    with file.open(newline="") as handle:
        rows = list(csv.reader(handle))
    if not rows:
        raise RecordError(file, 1, 1, f"empty file; expected a header {','.join(required)}")
    header = [h.strip() for h in rows[0]]
    for name in required:
        if name not in header:
            raise RecordError(file, 1, len(header) + 1,
                              f"missing column {name!r}; header is {','.join(header)}")
    for col, name in enumerate(header, 1):
        if name not in required and not allowed_extra(name):
            raise RecordError(file, 1, col, f"unknown column {name!r}")
        if header.index(name) != col - 1:
            raise RecordError(file, 1, col, f"column {name!r} given twice")
    table = []
    for line, row in enumerate(rows[1:], 2):
        if not row:
            continue
        if len(row) != len(header):
            raise RecordError(file, line, min(len(row), len(header)) + 1,
                              f"{len(row)} cells; the header has {len(header)}")
        values = []
        for col, cell in enumerate(row, 1):
            if header[col - 1] == "track_id":
                values.append(cell.strip())
                continue
            try:
                number = float(cell)
            except ValueError:
                raise RecordError(file, line, col, f"{header[col - 1]}: {cell!r} is not a "
                                                   "number") from None
            if not math.isfinite(number):
                raise RecordError(file, line, col, f"{header[col - 1]}: {cell!r} is not finite")
            values.append(number)
        table.append((line, values))
    if not table:
        raise RecordError(file, 2, 1, "no data rows")
    return header, table


def _tracks(doc: _Located, raw: Any, folder: Path) -> Tracks:
    keys = ("tracks",)
    if not isinstance(raw, dict) or "file" not in raw or "position_sigma_m" not in raw:
        raise doc.error(keys, "tracks: expected {file: tracks.csv, position_sigma_m: ..., "
                              "regions: {name: {min_m, max_m}} (optional)}")
    for key in raw:
        if key not in ("file", "position_sigma_m", "regions"):
            raise doc.error(keys + (key,), f"tracks: unknown key {key!r}; allowed: file, "
                                           "position_sigma_m, regions")
    sigma = _number(doc, keys + ("position_sigma_m",), raw["position_sigma_m"], positive=True)
    boxes = _regions(doc, raw.get("regions") or {})
    file = folder / str(raw["file"])
    header, table = _csv_rows(file, TRACK_COLUMNS, lambda name: name == "diameter_m")
    col = {name: header.index(name) for name in header}
    by_id: dict[str, list] = {}
    for line, values in table:
        by_id.setdefault(values[col["track_id"]], []).append((line, values))
    t_s, pos, diam, ids, regions = [], [], [], [], []
    for track, rows in by_id.items():
        t = np.array([v[col["t_s"]] for _, v in rows])
        steps = np.diff(t)
        if np.any(steps <= 0):
            k = int(np.argmax(steps <= 0)) + 1
            raise RecordError(file, rows[k][0], col["t_s"] + 1,
                              f"t_s of track {track!r} does not increase "
                              f"({t[k - 1]:g} then {t[k]:g})")
        if len(rows) < 8:
            raise RecordError(file, rows[0][0], col["track_id"] + 1,
                              f"track {track!r} has {len(rows)} samples; at least 8 are needed "
                              "(a cubic fit per axis)")
        t_s.append(t)
        pos.append(np.array([[v[col[k]] for k in ("x_m", "y_m", "z_m")] for _, v in rows]))
        if "diameter_m" in col:
            d = rows[0][1][col["diameter_m"]]
            if d <= 0:
                raise RecordError(file, rows[0][0], col["diameter_m"] + 1,
                                  f"diameter_m must be > 0, got {d:g}")
            diam.append(d)
        else:
            diam.append(math.nan)
        ids.append(track)
        if boxes:
            start = pos[-1][0]
            inside = [name for name, (lo, hi) in boxes.items()
                      if np.all(start >= lo) and np.all(start <= hi)]
            if not inside:
                raise RecordError(file, rows[0][0], col["x_m"] + 1,
                                  f"track {track!r} starts at {start.tolist()} m, in no region "
                                  f"of tracks.regions ({', '.join(boxes)})")
            regions.append(inside[0])
    return Tracks(t_s, pos, np.array(diam), ids, sigma, tuple(regions))


def _regions(doc: _Located, raw: Any) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """tracks.regions: {name: {min_m: [x, y, z], max_m: [x, y, z]}}, boxes in the scenario
    frame; a track belongs to the first region holding its first sample."""
    keys = ("tracks", "regions")
    if not isinstance(raw, dict):
        raise doc.error(keys, "tracks.regions: expected {name: {min_m: [x, y, z], max_m: "
                              "[x, y, z]}}")
    out = {}
    for name, box in raw.items():
        where = keys + (name,)
        if not isinstance(box, dict) or set(box) != {"min_m", "max_m"}:
            raise doc.error(where, f"tracks.regions.{name}: expected {{min_m: [x, y, z], "
                                   "max_m: [x, y, z]}")
        corners = []
        for key in ("min_m", "max_m"):
            if not isinstance(box[key], list) or len(box[key]) != 3:
                raise doc.error(where + (key,), f"tracks.regions.{name}.{key}: expected [x, y, "
                                                "z] in m")
            corners.append(np.array([_number(doc, where + (key, i), box[key][i])
                                     for i in range(3)]))
        if np.any(corners[1] <= corners[0]):
            raise doc.error(where + ("max_m",), f"tracks.regions.{name}: max_m must exceed "
                                                "min_m on every axis")
        out[str(name)] = (corners[0], corners[1])
    return out


def _signals(doc: _Located, raw: Any, folder: Path) -> Signals:
    keys = ("signals",)
    if not isinstance(raw, dict) or "file" not in raw or "noise_sigma" not in raw:
        raise doc.error(keys, "signals: expected {file: signals.csv, noise_sigma: {channel: "
                              "one-sigma}, band_hz: [low, high]}")
    file = folder / str(raw["file"])
    header, table = _csv_rows(file, ("t_s",), lambda name: name in SIGNAL_CHANNELS)
    if len(header) < 2:
        raise RecordError(file, 1, 2, f"no channel columns; channels: {', '.join(SIGNAL_CHANNELS)}")
    data = np.array([v for _, v in table])
    t = data[:, 0]
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise RecordError(file, table[k][0], 1, f"t_s does not increase ({t[k - 1]:g} then "
                                                f"{t[k]:g})")
    if np.ptp(steps) > 1e-6 * steps.mean():
        k = int(np.argmax(np.abs(steps - steps[0]) > 1e-6 * steps.mean())) + 1
        raise RecordError(file, table[k][0], 1, "t_s must be uniformly sampled (spectra)")
    noise = raw["noise_sigma"]
    if not isinstance(noise, dict):
        raise doc.error(keys + ("noise_sigma",), "signals.noise_sigma: expected {channel: sigma}")
    channels, sigma = {}, {}
    for k, name in enumerate(header[1:], 1):
        if name not in noise:
            raise doc.error(keys + ("noise_sigma",), f"signals.noise_sigma: missing channel "
                                                     f"{name!r} of {file.name}")
        sigma[name] = _number(doc, keys + ("noise_sigma", name), noise[name], positive=True)
        channels[name] = data[:, k]
    band = raw.get("band_hz", [0.2, 30.0])
    if not isinstance(band, list) or len(band) != 2:
        raise doc.error(keys + ("band_hz",), "signals.band_hz: expected [low, high] in Hz")
    lo, hi = (_number(doc, keys + ("band_hz", i), band[i]) for i in range(2))
    if not 0 <= lo < hi:
        raise doc.error(keys + ("band_hz",), f"signals.band_hz: need 0 <= low < high, got "
                                             f"{lo:g}, {hi:g}")
    return Signals(t, channels, sigma, (lo, hi))


def load_records(folders) -> list[Record]:
    """:func:`load_record` for each folder; names must be unique."""
    records = [load_record(f) for f in folders]
    seen = {}
    for r in records:
        if r.name in seen:
            raise RecordError(r.folder / "record.yaml", 1, 1,
                              f"two records named {r.name!r} ({seen[r.name]} and {r.folder})")
        seen[r.name] = r.folder
    return records
