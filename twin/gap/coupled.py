"""Observables of whole coupled study runs: the scoop sample chain and the Dual-Rasp collection.

A record whose scenario is a coupled study (a ``kind: twin`` scenario of ``twin/studies.py``,
the scoop chain, or of ``twin/collection_studies.py``, a Dual-Rasp collection) may measure the
study's figures. The twin predicts them by running the whole study at the record's conditions
with the study module's own runner (``run_scoop_chain``, ``run_case``) and figures
(``regression_figures``, plus the grains per region at the end):

* scoop chain (§4.4): ``collection_efficiency`` (sample over the full cavity's capacity),
  ``collected_mass_g`` (the sample), ``total_loss``, ``delivered_fraction``,
  ``retained_fraction`` (shares of the sample), ``loss_by_phase`` per phase, and
  ``mass_in_region_g`` per region at the end: ``scoop`` (in the cavity), ``chamber`` (delivered
  into the instrument chamber), ``spilled`` (sample grains resting elsewhere), ``bed`` (grains
  never in the sample);
* Dual-Rasp collection (§4.3.2): ``collection_efficiency`` (retained by the cup at the end,
  ``twin.cup_retention.cup_contents``, over mobilised),
  ``collected_mass_g``, ``retention``, ``entered_fraction``, and ``mass_in_region_g`` at the end:
  ``cup`` (retained), ``spilled`` (mobilised grains resting outside the cup or gone), ``bed`` (never
  mobilised).

Shares are fractions (0-1), masses grams (grain count times the bed grain's mass).

Seed-to-seed scatter: the study is run with bed seeds 0 .. :data:`SEEDS` - 1 (the seed varies
the bed, as in ``twin regress``); the twin's value is their mean and its sigma
``s sqrt(1 + 1/n)`` (one more realisation: the record is one test, one bed) with s the standard
deviation over the seeds. Three seeds estimate s only to about 50 %, so it has a floor: a
figure counting c of a pool of N grains (the sample, the mobilised grains, all grains) has at
least the binomial scatter ``sqrt(c (1 - c / N))`` grains (each grain is in or out: the
measured seed scatter of the ci chains is of this size), and every figure at least one grain
(three seeds that lose no grain in a phase do not show a zero scatter). Where the record's
conditions leave the scenario equal to a ci study of the regress baseline
(``regress/baseline.json``), the baseline's per-seed figures are used and nothing is run;
otherwise finished runs are cached (:func:`run_figures`).

A run that blows up (``dem.errors.BlowUpError``, e.g. a scoop pinching grains when an effect
drives the arm into its elbow singularity: docs/studies.md) is not a figure: :func:`predict`
raises :class:`RunFailed` naming the scenario and the seed, and the diagnosis records the
parameter point as failed (twin.gap.diagnose). Failures are remembered for the session only
(not cached on disk: a fixed solver runs them again).
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from dem.errors import BlowUpError, InputError
from twin.rundir import atomic_write_text

SEEDS = 3
"""Bed seeds per twin prediction (the regress baseline's count)."""


@dataclass(frozen=True)
class Figure:
    """One observable of a study: its unit, its dimension and labels, and how it is read.

    ``read(figures, label)`` returns (count, pool, scale) from the flat figures of one run
    (:func:`run_figures`): the observable is ``count * scale`` (a share: scale = 1 / pool; a
    mass: the grain's mass), and `count` grains of a `pool` of N (0: no pool) are each in or
    out, so the twin's sigma is at least the binomial ``sqrt(c (1 - c / N))`` grains and at
    least one grain. ``needs(label)`` lists the flat keys it reads.
    """

    unit: str
    dimension: str                    # "" (scalar) | "phase" | "region"
    labels: tuple[str, ...]
    needs: Callable[[str], tuple[str, ...]]
    read: Callable[[dict, str], tuple[float, float, float]]

    def floor(self, count: float, pool: float, scale: float) -> float:
        """Least one-sigma scatter of the figure at mean `count`, `pool` and `scale`."""
        binomial = math.sqrt(max(count * (1.0 - count / pool), 0.0)) if pool > 0 else 0.0
        return max(binomial, 1.0) * scale


def _share(key: str, of: str, dimension: str = "", labels: tuple = ()) -> Figure:
    """A percentage figure `key` of the grain count `of`, as a fraction."""
    def read(f: dict, label: str) -> tuple[float, float, float]:
        n = max(f[of], 1.0)
        return f[key.format(label)] / 100.0 * n, n, 1.0 / n
    return Figure("-", dimension, labels, lambda label: (key.format(label), of), read)


def _mass(key: str, pool: dict | str | None, dimension: str = "", labels: tuple = ()) -> Figure:
    """A grain count `key` as grams, of the grain count `pool` (per label if a mapping)."""
    def of(label: str) -> str | None:
        return pool.get(label) if isinstance(pool, dict) else pool

    def read(f: dict, label: str) -> tuple[float, float, float]:
        return f[key.format(label)], f[of(label)] if of(label) else 0.0, f["grain_mass_g"]
    return Figure("g", dimension, labels, lambda label: tuple(
        k for k in (key.format(label), of(label), "grain_mass_g") if k), read)


def _capacity_share(f: dict, label: str) -> tuple[float, float, float]:
    # collection_pct = sample / capacity: no pool, one grain is collection_pct / sample
    pct, n = f["collection_pct"], max(f["sample_particles"], 1.0)
    return n, 0.0, pct / 100.0 / n


SCOOP_REGIONS = ("scoop", "chamber", "spilled", "bed")
CUP_REGIONS = ("cup", "spilled", "bed")
STUDIES = {
    "scoop_chain": {
        "collection_efficiency": Figure("-", "", (), lambda label: (
            "collection_pct", "sample_particles"), _capacity_share),
        "collected_mass_g": _mass("sample_particles", None),
        "total_loss": _share("total_loss_pct", "sample_particles"),
        "delivered_fraction": _share("delivered_pct", "sample_particles"),
        "retained_fraction": _share("retained_pct", "sample_particles"),
        "loss_by_phase": _share("loss_{}_pct", "sample_particles", "phase",
                                ("ascend", "move_to_lander", "deposit")),
        # the sample ends in the scoop, the chamber or the spill; the rest of the grains in bed
        "mass_in_region_g": _mass("region_{}_particles", {
            **dict.fromkeys(SCOOP_REGIONS[:3], "sample_particles"), "bed": "total_particles"},
            "region", SCOOP_REGIONS),
    },
    "dual_rasp_collection": {
        "collection_efficiency": _share("collection_pct", "mobilised_particles"),
        "collected_mass_g": _mass("region_cup_particles", "mobilised_particles"),
        "retention": _share("retained_pct", "sample_particles"),
        "entered_fraction": _share("entered_pct", "mobilised_particles"),
        "mass_in_region_g": _mass("region_{}_particles", {
            "cup": "mobilised_particles", "spilled": "mobilised_particles",
            "bed": "total_particles"}, "region", CUP_REGIONS),
    },
}
"""Observables of each coupled study kind, by name (module docstring)."""

_REGION_CLASSES = {
    # region -> accounting class at the end of the run
    "scoop_chain": {"scoop": "in_scoop", "chamber": "delivered", "spilled": "lost",
                    "bed": "in_bed"},
    "dual_rasp_collection": {"cup": "collected", "spilled": "lost", "bed": "in_bed"},
}
_MODULES = {"scoop_chain": "twin.studies", "dual_rasp_collection": "twin.collection_studies"}
_RUNS: dict[str, dict] = {}
_FAILURES: dict[str, BlowUpError] = {}
ROOT = Path(__file__).resolve().parents[2]
CACHE_DIR = ROOT / "cache" / "gap"
"""Figures of finished runs, one JSON file per (scenario, seed, source) key."""


class RunFailed(RuntimeError):
    """A run of a coupled study blew up: the twin cannot be evaluated at these conditions."""

    def __init__(self, scenario: str, seed: int, message: str):
        self.scenario = scenario
        self.seed = seed
        self.message = message
        super().__init__(f"{scenario}, bed seed {seed}: {message}")

    def __reduce__(self):
        return (RunFailed, (self.scenario, self.seed, self.message))


def study_kind(raw: dict) -> str | None:
    """The coupled study a scenario mapping is (a key of :data:`STUDIES`), or None: a scoop
    chain collects into its ``scoop`` volume, a Dual-Rasp collection into the ``cup`` mesh."""
    twin = raw.get("twin") if isinstance(raw, dict) else None
    if raw.get("kind") != "twin" or not isinstance(twin, dict) or not isinstance(
            raw.get("dem"), dict):
        return None
    volume = twin.get("collection_volume")
    meshes = [b.get("mesh") for b in (twin.get("coupling") or {}).get("bodies") or []
              if isinstance(b, dict)]
    if volume == "scoop" and "scoop" in meshes:
        return "scoop_chain"
    if volume == "cup" and "cup" in meshes:
        return "dual_rasp_collection"
    return None


def grain_mass_g(raw: dict) -> float:
    """Mass of one bed grain (g): the bed's radius and its material's density."""
    bed = raw["dem"]["particles"]["bed"]
    density = float(raw["dem"]["materials"][bed["material"]]["density_kgm3"])
    return 1e3 * density * 4.0 / 3.0 * math.pi * float(bed["radius_m"]) ** 3


def _module(kind: str):
    import importlib

    return importlib.import_module(_MODULES[kind])


def run_figures(raw: dict, seed: int) -> dict[str, float]:
    """Flat figures of one run of the study `raw` with bed seed `seed`: the study module's
    ``regression_figures``, the grains per region at the end and the grain mass. Memoised, and
    cached in :data:`CACHE_DIR` under a key of the scenario, the seed and :func:`source_hash`
    (a changed solver, driver or model runs again)."""
    kind = study_kind(raw)
    file = cache_file(raw, seed)
    key = file.stem
    if key not in _RUNS and file.is_file():
        _RUNS[key] = json.loads(file.read_text())
    if key in _RUNS:
        return _RUNS[key]
    if key in _FAILURES:
        raise _FAILURES[key]
    module = _module(kind)
    try:
        if kind == "scoop_chain":
            results = module.run_scoop_chain(raw, seed)
            end = results["accounting"]["end"]
        else:
            results = module.run_case(raw, seed)
            end = results["accounting"]
    except BlowUpError as exc:
        _FAILURES[key] = exc
        raise
    figures = {k: float(v) for k, v in module.regression_figures(results).items()}
    figures.update({f"region_{region}_particles": float(end[cls])
                    for region, cls in _REGION_CLASSES[kind].items()})
    if kind == "dual_rasp_collection":
        figures["mobilised_particles"] = float(end["mobilised"])
    figures["total_particles"] = float(end["total"])
    figures["grain_mass_g"] = grain_mass_g(raw)
    _RUNS[key] = figures
    # via a temporary file and os.replace: a test worker reading the same key meanwhile finds
    # either no file or the whole one, never a half-written JSON
    atomic_write_text(file, json.dumps(figures))
    return figures


def cache_file(raw: dict, seed: int) -> Path:
    """The cache file of the run of `raw` with bed seed `seed` (:func:`run_figures`)."""
    text = json.dumps([raw, int(seed), source_hash()], sort_keys=True, default=str)
    return CACHE_DIR / f"{hashlib.sha256(text.encode()).hexdigest()}.json"


@functools.lru_cache(maxsize=1)
def source_hash() -> str:
    """sha256 of what a coupled run's figures depend on besides its scenario: the solver, the
    driver with this module (``dem/*.py``, ``twin/**/*.py``) and the models (``models/``), in
    name order."""
    digest = hashlib.sha256()
    files = [*ROOT.glob("dem/*.py"), *ROOT.glob("twin/**/*.py"), *ROOT.glob("models/**/*")]
    for path in sorted(f for f in files if f.is_file()):
        digest.update(str(path.relative_to(ROOT)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def baseline_figures(raw: dict, scenario_file: str) -> list[dict] | None:
    """Per-seed flat figures of the regress baseline where `raw` (the record's scenario with
    its conditions) equals the ci study of file name `scenario_file` unchanged; else None."""
    from twin import regress
    from twin.scenario import load_raw

    kind = study_kind(raw)
    for name, module in regress.registry().items():
        if module.__name__ != _MODULES[kind] or module.CI_STUDIES[name] != scenario_file:
            continue
        library = load_raw(module.SCENARIO_DIR / scenario_file)
        if _physics(library) != _physics(raw) or not regress.BASELINE_FILE.is_file():
            return None
        stored = regress.load_baseline(regress.BASELINE_FILE)["figures"]
        prefix = f"{name}."
        keys = [k[len(prefix):] for k in stored if k.startswith(prefix)]
        if not keys:
            return None
        n = min(len(stored[prefix + k]["seeds"]) for k in keys)
        out = [{k: float(stored[prefix + k]["seeds"][i]) for k in keys} for i in range(n)]
        for figures in out:
            figures["grain_mass_g"] = grain_mass_g(raw)
        return out
    return None


def _physics(raw: dict) -> str:
    """The parts of a scenario that change a run (dem and twin blocks; the bed seed is the
    run's seed)."""
    dem = copy.deepcopy(raw.get("dem"))
    dem["particles"]["bed"].pop("seed", None)
    return json.dumps([dem, raw.get("twin")], sort_keys=True, default=str)


def predict(raw: dict, scenario_file: str, observables) -> list[tuple[float, float]]:
    """Twin value and one-sigma twin scatter of each coupled observable (module docstring).

    Args:
        raw: the record's scenario with its conditions (and any effect) applied.
        scenario_file: the scenario's file name (to find its regress baseline).
        observables: ``twin.gap.records.Observable`` with probe = the study kind.

    Raises:
        RunFailed: a run of the study blew up (its seed and message).
    """
    kind = study_kind(raw)
    if kind is None:
        raise InputError("scenario", "not a coupled study (a scoop chain of twin/studies.py or "
                                     "a Dual-Rasp collection of twin/collection_studies.py)")
    figures = STUDIES[kind]
    runs = baseline_figures(raw, scenario_file)
    if runs is not None and not all(set(figures[o.name].needs(_label(o))) <= set(runs[0])
                                    for o in observables):
        runs = None
    if runs is None:
        runs = []
        for seed in range(SEEDS):
            try:
                runs.append(run_figures(raw, seed))
            except BlowUpError as exc:
                raise RunFailed(scenario_file, seed, str(exc)) from None
    out = []
    for obs in observables:
        fig = figures[obs.name]
        read = np.array([fig.read(r, _label(obs)) for r in runs])  # [n, (count, pool, scale)]
        values = read[:, 0] * read[:, 2]
        s = float(values.std(ddof=1)) if len(values) > 1 else 0.0
        out.append((float(values.mean()), max(s * math.sqrt(1.0 + 1.0 / len(values)),
                                              fig.floor(*read.mean(axis=0)))))
    return out


def _label(obs) -> str:
    return obs.phase or obs.region
