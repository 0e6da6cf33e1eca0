"""Resumable runs: atomic checkpoints of named arrays plus JSON metadata, a clean stop on SIGINT.

A runner's stepping loop uses it like this::

    with Checkpointer(run_dir / "checkpoint", interval_s=0.01) as ck:
        saved = ck.load()                      # None on a fresh run
        if saved is not None:
            sim.restore(saved.arrays); rng = restore_rng(saved.meta["rng"]) ...
        while sim.time_s < end:
            sim.step(n)
            ck.poll(sim.time_s, sim.step_count, lambda: (sim.checkpoint(), {"rng": rng_state(rng)}))

`poll` saves when `interval_s` of simulated time (or `wall_interval_s` of wall time) has passed
since the last save; after a SIGINT it saves and raises :class:`Interrupted`, which the CLI turns
into a message telling how to resume. A SIGKILL loses at most one interval: the last checkpoint
on disk is always complete because it is written to a temporary file and renamed.
"""

from __future__ import annotations

import json
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from twin.rundir import atomic_write_json, atomic_write_npz

CHECKPOINT_FILE = "checkpoint.npz"
META_FILE = "checkpoint.json"
_META_KEY = "__meta__"


class Interrupted(Exception):
    """The run stopped on request (SIGINT) after writing a checkpoint at `time_s`."""

    def __init__(self, directory: Path, time_s: float, step: int):
        self.directory = directory
        self.time_s = time_s
        self.step = step
        super().__init__(
            f"interrupted at t = {time_s:.6g} s (step {step}); checkpoint in {directory}")


@dataclass(frozen=True)
class Saved:
    """A checkpoint read back: the named arrays and the metadata (always has step, time_s)."""

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]


def rng_state(rng: np.random.Generator) -> dict:
    """JSON-compatible state of `rng` (its bit generator's state dictionary)."""
    return rng.bit_generator.state


def restore_rng(state: dict) -> np.random.Generator:
    """A Generator continuing exactly from `state` (as returned by :func:`rng_state`)."""
    bit_generator = getattr(np.random, state["bit_generator"])()
    bit_generator.state = state
    return np.random.Generator(bit_generator)


class Checkpointer:
    """Writes ``checkpoint.npz`` (arrays + metadata in one atomic file) into `directory`.

    Args:
        directory: Folder for the checkpoint (created on first save).
        interval_s: Simulated time between checkpoints, s (None: only on SIGINT or wall time).
        wall_interval_s: Wall-clock time between checkpoints, s (None: not by wall time).
    """

    def __init__(
        self,
        directory: str | Path,
        interval_s: float | None = None,
        wall_interval_s: float | None = None,
    ):
        self.directory = Path(directory)
        self.interval_s = interval_s
        self.wall_interval_s = wall_interval_s
        self.saves = 0
        self._last_time_s: float | None = None
        self._last_wall = time.monotonic()
        self._stop = threading.Event()
        self._previous_handler = None

    @property
    def path(self) -> Path:
        """The checkpoint file."""
        return self.directory / CHECKPOINT_FILE

    def load(self) -> Saved | None:
        """The last checkpoint written in `directory`, or None if there is none."""
        if not self.path.is_file():
            return None
        with np.load(self.path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files if k != _META_KEY}
            meta = json.loads(str(data[_META_KEY]))
        self._last_time_s = float(meta["time_s"])
        return Saved(arrays, meta)

    def due(self, time_s: float) -> bool:
        """Whether an interval (simulated or wall time) has passed since the last save."""
        if self._last_time_s is None:
            self._last_time_s = float(time_s)
        if self.interval_s is not None and time_s - self._last_time_s >= self.interval_s:
            return True
        return (
            self.wall_interval_s is not None
            and time.monotonic() - self._last_wall >= self.wall_interval_s
        )

    def save(self, time_s: float, step: int, arrays: dict[str, np.ndarray],
             meta: dict | None = None) -> None:
        """Write the checkpoint atomically (and a readable ``checkpoint.json`` beside it)."""
        record = dict(meta or {})
        record.update(time_s=float(time_s), step=int(step), saved_unix_s=time.time())
        payload = {k: np.asarray(v) for k, v in arrays.items()}
        if _META_KEY in payload:
            raise ValueError(f"array name {_META_KEY!r} is reserved")
        payload[_META_KEY] = np.array(json.dumps(record))
        atomic_write_npz(self.path, payload)
        atomic_write_json(self.directory / META_FILE, record)
        self._last_time_s = float(time_s)
        self._last_wall = time.monotonic()
        self.saves += 1

    def poll(
        self,
        time_s: float,
        step: int,
        state: Callable[[], tuple[dict[str, np.ndarray], dict]],
    ) -> None:
        """Save if due; after a stop request save and raise :class:`Interrupted`.

        `state` is called only when a checkpoint is written and returns ``(arrays, meta)``.
        """
        stopping = self._stop.is_set()
        if stopping or self.due(time_s):
            arrays, meta = state()
            self.save(time_s, step, arrays, meta)
        if stopping:
            raise Interrupted(self.directory, float(time_s), int(step))

    def request_stop(self) -> None:
        """Ask the loop to checkpoint and stop at its next :meth:`poll` (what SIGINT does)."""
        self._stop.set()

    @property
    def stop_requested(self) -> bool:
        """Whether a stop was requested."""
        return self._stop.is_set()

    def __enter__(self) -> Checkpointer:
        if threading.current_thread() is threading.main_thread():
            self._previous_handler = signal.signal(signal.SIGINT, self._on_sigint)
        return self

    def __exit__(self, *exc) -> None:
        if self._previous_handler is not None:
            signal.signal(signal.SIGINT, self._previous_handler)
            self._previous_handler = None

    def _on_sigint(self, signum, frame) -> None:
        if self._stop.is_set():  # a second Ctrl-C stops at once
            raise KeyboardInterrupt
        self.request_stop()
