"""One directory per run: the scenario, overrides, versions, log and atomically written results."""

from __future__ import annotations

import datetime as _dt
import json
import logging
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from dem.atomic import atomic_write

#: Packages whose versions every run records (distribution names).
RECORDED_PACKAGES = ("mujoco", "numba", "numpy", "scipy", "rerun-sdk", "dask", "trimesh", "pyyaml")

#: Root of the source checkout (for ``git rev-parse``).
REPO_ROOT = Path(__file__).resolve().parents[1]

LOG_NAME = "run.log"
SCENARIO_NAME = "scenario.yaml"
RUN_INFO_NAME = "run.json"
RESULTS_NAME = "results.json"


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write `data` to `path` through :func:`dem.atomic.atomic_write`.

    A reader never sees a half-written file: either the old content or the new one.
    """
    return atomic_write(path, lambda handle: handle.write(data))


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Atomically write UTF-8 `text` to `path`."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, obj: Any) -> Path:
    """Atomically write `obj` as indented JSON (numpy scalars and arrays become plain numbers)."""
    return atomic_write_text(path, json.dumps(obj, indent=2, default=_json_default) + "\n")


def atomic_write_yaml(path: str | Path, obj: Any) -> Path:
    """Atomically write `obj` as block-style YAML, keys in their given order."""
    return atomic_write_text(path, yaml.safe_dump(to_plain(obj), sort_keys=False))


def atomic_write_npz(path: str | Path, arrays: dict[str, np.ndarray]) -> Path:
    """Atomically write the named arrays as an uncompressed ``.npz``."""
    return atomic_write(path, lambda handle: np.savez(handle, **arrays))


def to_plain(obj: Any) -> Any:
    """Turn numpy scalars/arrays and tuples into plain Python lists and numbers (for YAML/JSON)."""
    if isinstance(obj, dict):
        return {str(k): to_plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _json_default(obj: Any) -> Any:
    if isinstance(obj, (np.ndarray, np.generic)):
        return to_plain(obj)
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def utc_stamp() -> str:
    """UTC time as ``YYYYmmddTHHMMSSZ`` (sortable, no characters a shell would mind)."""
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")


def package_versions() -> dict[str, str]:
    """Versions of Python and of :data:`RECORDED_PACKAGES` (``"not installed"`` if missing)."""
    versions = {"python": platform.python_version()}
    for name in RECORDED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def git_revision(repo: Path = REPO_ROOT) -> dict[str, Any]:
    """``git rev-parse HEAD`` of `repo` and whether tracked files differ from it."""
    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(
                ["git", "-C", str(repo), *args], capture_output=True, text=True, timeout=10
            )
        except (OSError, subprocess.TimeoutExpired):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    head = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": head or "unknown", "dirty": bool(status) if status is not None else None}


class RunDir:
    """A run's directory and the files every run writes into it.

    Layout: ``scenario.yaml`` (the scenario after ``--set`` and ``--scale``: run it again with
    ``twin run DIR/scenario.yaml``), ``run.json`` (command line, seed, scale, overrides, package
    versions, git revision), ``run.log``, ``results.json`` and whatever the runner adds (time series
    ``*.npz``, ``*.png`` plots, ``recording.rrd``, ``checkpoint/``).
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)

    @classmethod
    def create(cls, name: str, out: str | Path | None = None, root: str | Path = "runs") -> RunDir:
        """Make the directory: `out` if given (may exist, must then be empty of results),
        else ``root/<name>-<UTC timestamp>``."""
        path = Path(out) if out is not None else Path(root) / f"{name}-{utc_stamp()}"
        if path.exists() and not path.is_dir():
            raise FileExistsError(f"{path}: exists and is not a directory; choose another --out")
        if (path / RESULTS_NAME).exists():
            raise FileExistsError(
                f"{path}: already holds a finished run ({RESULTS_NAME}); choose another --out"
            )
        path.mkdir(parents=True, exist_ok=True)
        return cls(path)

    def file(self, name: str) -> Path:
        """Path of `name` inside the run directory."""
        return self.path / name

    def write_setup(self, scenario: dict, info: dict[str, Any]) -> None:
        """Write ``scenario.yaml`` and ``run.json`` (`info` plus versions and git revision)."""
        atomic_write_yaml(self.file(SCENARIO_NAME), scenario)
        record = dict(info)
        record["versions"] = package_versions()
        record["git"] = git_revision()
        atomic_write_json(self.file(RUN_INFO_NAME), record)

    def read_setup(self) -> tuple[dict, dict]:
        """The ``scenario.yaml`` mapping and ``run.json`` record of an existing run directory."""
        for name in (SCENARIO_NAME, RUN_INFO_NAME):
            if not self.file(name).is_file():
                raise FileNotFoundError(
                    f"{self.file(name)}: missing; is {self.path} a run directory?")
        scenario = yaml.safe_load(self.file(SCENARIO_NAME).read_text())
        info = json.loads(self.file(RUN_INFO_NAME).read_text())
        return scenario, info

    def write_json(self, name: str, obj: Any) -> Path:
        """Atomically write ``name`` (JSON) in the run directory."""
        return atomic_write_json(self.file(name), obj)

    def write_npz(self, name: str, arrays: dict[str, np.ndarray]) -> Path:
        """Atomically write ``name`` (NPZ of named arrays) in the run directory."""
        return atomic_write_npz(self.file(name), arrays)

    def update_results(self, extra: dict[str, Any]) -> dict:
        """Merge `extra` into ``results.json`` (created if absent) and rewrite it atomically."""
        path = self.file(RESULTS_NAME)
        results = json.loads(path.read_text()) if path.is_file() else {}
        results.update(extra)
        atomic_write_json(path, results)
        return results

    def start_log(self, level: int = logging.INFO) -> logging.Logger:
        """Send the ``twin`` and ``dem`` loggers to ``run.log`` (appending, so a resume adds on)."""
        handler = logging.FileHandler(self.file(LOG_NAME), encoding="utf-8")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        handler.set_name(f"rundir:{self.path}")
        for name in ("twin", "dem"):
            logger = logging.getLogger(name)
            logger.setLevel(level)
            logger.addHandler(handler)
        logger = logging.getLogger("twin.run")
        logger.info("run directory %s; command: %s", self.path, " ".join(sys.argv))
        return logger

    def stop_log(self) -> None:
        """Detach and close the ``run.log`` handler added by :meth:`start_log`."""
        for name in ("twin", "dem"):
            logger = logging.getLogger(name)
            for handler in list(logger.handlers):
                if handler.get_name() == f"rundir:{self.path}":
                    logger.removeHandler(handler)
                    handler.close()
