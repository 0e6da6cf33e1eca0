"""Scenario files: the top-level schema (kind, name, description, reference) and per-kind blocks.

A scenario is one YAML mapping::

    kind: dem                      # mistral | dem | twin | sweep
    name: drop_ysz_150mm           # identifier, used for the run directory
    description: ...
    reference: "§4.3.1.5, table 4.29"
    dem: {...}                     # the blocks the kind allows (see KIND_BLOCKS)
    output: {...}

Each block's schema lives next to the code that uses it; :data:`KIND_BLOCKS` collects them
per kind, and :data:`KIND_LOADERS` names the kinds validated whole by their own module.

``--scale F`` (:func:`scale_scenario`) shrinks a scenario for quick looks: see its docstring.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
from pathlib import Path
from typing import Any, Callable, Literal

from dem.config import DemConfig, OutputConfig
from dem.errors import InputError
from dem.schema import apply_override, block, dump, load, load_yaml_file, spec
from twin.analysis import AnalysisConfig
from twin.experiment import Experiment
from twin.mistral_config import load_scenario as load_mistral_scenario
from twin.sweep_config import SweepConfig
from twin.twin_config import TWIN_BLOCKS

KINDS = ("mistral", "dem", "twin", "sweep")

#: Kinds assembled here from blocks: top-level key -> (@block schema, or a union of @blocks told
#: apart by ``type``; whether the block is required). An absent optional block is its defaults
#: (None if it has required keys or is a union).
KIND_BLOCKS: dict[str, dict[str, tuple[Any, bool]]] = {
    "dem": {"dem": (DemConfig, True), "output": (OutputConfig, False),
            "experiment": (Experiment, False), "analysis": (AnalysisConfig, False)},
    "sweep": {"sweep": (SweepConfig, True)},
    "twin": TWIN_BLOCKS,
}

#: Kinds whose own module validates the whole mapping (cross-field checks over every block).
KIND_LOADERS: dict[str, Callable[[dict], Any]] = {
    "mistral": load_mistral_scenario,
}

#: Where ``twin list`` and scenario names look.
LIBRARY_DIR = Path(__file__).resolve().parents[1] / "scenarios"


@block
class Header:
    """The keys every scenario has."""

    kind: Literal["mistral", "dem", "twin", "sweep"] = spec("what runs the scenario")
    name: str = spec("identifier: letters, digits, '_' and '-'; names the run directory")
    description: str = spec("one or two sentences on what the scenario shows", default="")
    reference: str = spec("dissertation section / table / figure it reproduces", default="")

    def __post_init__(self):
        if not self.name or not all(c.isalnum() or c in "_-." for c in self.name):
            raise InputError("name", f"{self.name!r}: use letters, digits, '_', '-' and '.' only")


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A validated scenario: its header, its loaded config and the raw mapping it came from.

    `config` maps block keys to loaded blocks for block-assembled kinds (``dem``, ``sweep``) and
    is the owning module's loaded object for whole-scenario kinds (``mistral``, ``twin``).
    """

    header: Header
    config: Any
    raw: dict

    @property
    def kind(self) -> str:
        return self.header.kind

    @property
    def name(self) -> str:
        return self.header.name

    @property
    def blocks(self) -> dict[str, Any]:
        """Loaded blocks by key (for whole-scenario kinds: the config's fields)."""
        if isinstance(self.config, dict):
            return self.config
        if dataclasses.is_dataclass(self.config):
            return {f.name: getattr(self.config, f.name) for f in dataclasses.fields(self.config)}
        return {}

    def resolved(self) -> dict:
        """The scenario with every default filled in (what actually runs), as plain data."""
        out = dump(self.header)
        out.update({key: dump(value) for key, value in self.blocks.items()})
        return out


def validate(raw: dict, deep: bool = False) -> Scenario:
    """Check every key of the scenario mapping `raw`; raise InputError naming the first bad one.

    With `deep`, a ``dem`` or ``twin`` scenario is also built once (:func:`probe_dem`,
    :func:`probe_twin`) so that cross-field checks (materials and pairs used, mesh files, the
    time step against eq. 4.21, initial overlaps, joint and body names, the integer MuJoCo/DEM
    step ratio) are made without running it, and every point of a sweep is validated.
    """
    if not isinstance(raw, dict):
        raise InputError("", "a scenario is a mapping of keys at the top level")
    header_names = [f.name for f in dataclasses.fields(Header)]
    header = load(Header, {k: v for k, v in raw.items() if k in header_names})
    if header.kind in KIND_LOADERS:
        return Scenario(header, KIND_LOADERS[header.kind](raw), raw)
    classes = KIND_BLOCKS[header.kind]
    allowed = header_names + list(classes)
    for key in raw:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f"did you mean '{close[0]}'?" if close else f"valid keys: {', '.join(allowed)}"
            raise InputError(str(key), f"unknown key for kind '{header.kind}'; {hint}")
    blocks = {}
    for key, (cls, required) in classes.items():
        if key in raw:
            blocks[key] = load(cls, raw[key], key)
        elif required:
            raise InputError(key, f"missing required block for kind '{header.kind}'")
        else:
            blocks[key] = _defaults(cls, key)
    if deep and header.kind == "dem":
        probe_dem(raw["dem"])
    if deep and header.kind == "twin":
        probe_twin(blocks["twin"], raw.get("dem"))
    if deep and header.kind == "sweep":
        from twin.sweep import plan  # each point, validated (sweep imports this module)

        plan(blocks["sweep"])
    return Scenario(header, blocks, raw)


def _defaults(cls: Any, key: str) -> Any:
    """An absent optional block: its defaults, or None if it has required fields or is a union."""
    if not dataclasses.is_dataclass(cls):
        return None
    try:
        return load(cls, {}, key)
    except InputError:
        return None


def _probe_block(raw_dem: dict) -> dict:
    """A copy of a ``dem:`` block whose generated bed is one particle of the bed's material and
    radius resting at the centre of the bed's floor (no pouring; the material, pair, mesh and
    time-step checks see the same inputs)."""
    probe = copy.deepcopy(raw_dem)
    particles = probe.get("particles")
    bed = particles.get("bed") if isinstance(particles, dict) else None
    if isinstance(bed, dict):
        from dem.beds import BedConfig

        config = load(BedConfig, bed, "dem.particles.bed")
        x, y, z = config.origin_m
        probe["particles"] = {"explicit": [{"material": config.material,
                                            "radius_m": config.radius_m,
                                            "position_m": [x, y, z + 1.01 * config.radius_m]}]}
    return probe


def probe_twin(twin: Any, raw_dem: dict | None) -> None:
    """Assemble the twin of a ``kind: twin`` scenario (model, motions, DEM, coupling) without
    stepping it, the DEM bed replaced as in :func:`_probe_block` (InputError)."""
    from twin.twin_run import TwinRun

    TwinRun(twin, None if raw_dem is None else _probe_block(raw_dem))


def probe_dem(raw_dem: dict) -> None:
    """Build the DEM simulation of a ``dem:`` block (bed as in :func:`_probe_block`) to run its
    cross-field checks (InputError)."""
    from dem.simulation import Simulation

    Simulation.from_dict(_probe_block(raw_dem)).check_awake_meshes()


def library(directory: Path = LIBRARY_DIR) -> list[Path]:
    """The scenario files of the library, sorted by name."""
    return sorted(directory.glob("*.yaml")) if directory.is_dir() else []


def resolve_path(name_or_path: str | Path, directory: Path = LIBRARY_DIR) -> Path:
    """A scenario file given as a path or as a library name (``drop_ysz_150mm``)."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    candidate = directory / f"{path.name}.yaml" if path.suffix == "" else directory / path.name
    if len(path.parts) == 1 and candidate.is_file():
        return candidate
    names = [p.stem for p in library(directory)]
    close = difflib.get_close_matches(path.stem, names, n=3)
    hint = f"did you mean {', '.join(close)}? " if close else ""
    available = ", ".join(names) if names else "none"
    raise InputError("", f"{name_or_path}: no such scenario file or name; {hint}"
                         f"available: {available}")


def load_raw(
    source: str | Path,
    overrides: list[str] | tuple[str, ...] = (),
    scale: float | None = None,
) -> dict:
    """Read a scenario file, inline a sweep's base file, apply ``--set`` overrides and ``--scale``.

    Overrides use dotted key paths (``dem.dt_s=2e-6``) and act on the raw mapping before it is
    validated, so a bad override is reported like a bad key in the file.
    """
    path = resolve_path(source)
    raw = load_yaml_file(path)
    inline_sweep_base(raw, path.parent)
    for assignment in overrides:
        apply_override(raw, assignment)
    if scale is not None:
        raw = scale_scenario(raw, scale)
    return raw


def inline_sweep_base(raw: dict, directory: Path) -> None:
    """Replace ``sweep.base: file.yaml`` (relative to the sweep file) by the file's mapping."""
    sweep = raw.get("sweep")
    if raw.get("kind") != "sweep" or not isinstance(sweep, dict):
        return
    base = sweep.get("base")
    if isinstance(base, str):
        base_path = Path(base) if Path(base).is_absolute() else directory / base
        if not base_path.is_file():
            raise InputError("sweep.base", f"{base}: no such scenario file (looked in {directory})")
        sweep["base"] = load_yaml_file(base_path)
        inline_sweep_base(sweep["base"], base_path.parent)


#: ``--scale`` may not shrink a bed's footprint below this many particle diameters.
MIN_FOOTPRINT_DIAMETERS = 4.0


def min_scale(raw: dict) -> float:
    """The smallest ``--scale`` that leaves every bed of `raw` a footprint side of at least
    :data:`MIN_FOOTPRINT_DIAMETERS` particle diameters (1.0 ... tiny; 0 if it has no bed)."""
    from dem.beds import BedConfig

    smallest = 0.0
    for bed in _beds(raw):
        config = load(BedConfig, bed, "dem.particles.bed")
        side = min(config.length_m, config.width_m) * math.sqrt(config.scale)
        needed = MIN_FOOTPRINT_DIAMETERS * 2.0 * config.radius_m / side
        smallest = max(smallest, needed**2)
    return smallest


def scale_scenario(raw: dict, factor: float) -> dict:
    """A copy of `raw` shrunk by `factor` in particle count, for quick looks (``--scale F``).

    Rule: every generated bed (``particles.bed`` of the ``dem`` block, also inside a twin
    scenario or a sweep's base) gets its ``scale`` multiplied by `F`; by the definition of
    :class:`dem.beds.BedConfig` that multiplies the particle count by `F` and the footprint
    lengths by ``sqrt(F)`` while the bed height, the particle size, the materials, the motions
    and the duration stay as they are, so the tools dig into the same depth of the same grain.
    Explicit particle lists and particle files (single-impact tests, given configurations) are
    not changed.

    Raises:
        InputError: if `factor` is not in (0, 1], or leaves a bed footprint narrower than
            :data:`MIN_FOOTPRINT_DIAMETERS` particle diameters (the message gives the least F).
    """
    if not (isinstance(factor, (int, float)) and 0 < factor <= 1 and math.isfinite(factor)):
        raise InputError("--scale", f"{factor!r} is out of range; allowed: 0 < F <= 1")
    least = min_scale(raw)
    if factor < least * (1 - 1e-6):  # tolerate the least F printed to 6 digits
        raise InputError("--scale", f"{factor:g} leaves a bed footprint narrower than "
                                    f"{MIN_FOOTPRINT_DIAMETERS:g} particle diameters; "
                                    f"use at least {least:.3g}")
    scaled = copy.deepcopy(raw)
    for bed in _beds(scaled):
        current = bed.get("scale", 1.0)
        if isinstance(current, (int, float)) and not isinstance(current, bool):
            bed["scale"] = current * factor
    return scaled


def _beds(raw: Any) -> list[dict]:
    """Every ``particles.bed`` mapping inside `raw` (a dem block, a twin's, a sweep's base)."""
    found = []
    if isinstance(raw, dict):
        particles = raw.get("particles")
        if isinstance(particles, dict) and isinstance(particles.get("bed"), dict):
            found.append(particles["bed"])
        for key, value in raw.items():
            if key != "particles":
                found.extend(_beds(value))
    elif isinstance(raw, list):
        for value in raw:
            found.extend(_beds(value))
    return found
