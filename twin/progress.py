"""Progress bar for simulation loops: simulated time, particle count, particle-steps per second."""

from __future__ import annotations

import sys
import time

from tqdm import tqdm


class Progress:
    """A tqdm bar over simulated time that runners update from their stepping loop.

    The runner calls ``progress(time_s, step_count, n_particles)`` (or :meth:`update`) whenever it
    likes, e.g. once per output frame; the bar shows simulated time against `duration_s`, the
    particle count, the phase and the rate in particle-steps per second since the previous update.

    Args:
        duration_s: Simulated time at the end of the run, s.
        description: Label in front of the bar (the scenario name).
        enabled: False gives a silent object with the same methods (tests, ``--json``).
        start_time_s: Simulated time already done (a resumed run), s.
    """

    REFRESH_S = 0.5

    def __init__(
        self,
        duration_s: float,
        description: str = "",
        enabled: bool = True,
        start_time_s: float = 0.0,
    ):
        self.duration_s = float(duration_s)
        self.enabled = enabled
        self.phase = ""
        self.rate_particle_steps_per_s = 0.0
        self._last = (time.perf_counter(), None)
        self._bar = None
        if enabled:
            self._bar = tqdm(
                total=self.duration_s,
                initial=min(start_time_s, self.duration_s),
                desc=description,
                unit="s(sim)",
                file=sys.stderr,
                dynamic_ncols=True,
                bar_format="{desc} {percentage:3.0f}%|{bar}| {n:.4g}/{total:.4g} s{postfix}",
            )

    def __call__(self, time_s: float, step_count: int, n_particles: int) -> None:
        self.update(time_s, step_count, n_particles)

    def update(self, time_s: float, step_count: int, n_particles: int) -> None:
        """Report the loop's state: simulated time (s), steps done so far, particle count.

        The rate is measured over at least `REFRESH_S` of wall time, and the bar is redrawn at
        that pace (a loop may report every few steps without slowing down).
        """
        now = time.perf_counter()
        then, last_step = self._last
        finished = time_s >= self.duration_s
        if last_step is None:
            self._last = (now, step_count)
            return
        if now - then < self.REFRESH_S and not finished:
            return
        if step_count > last_step:
            self.rate_particle_steps_per_s = n_particles * (step_count - last_step) / (now - then)
        self._last = (now, step_count)
        if self._bar is None:
            return
        self._bar.n = min(float(time_s), self.duration_s)
        postfix = f"{n_particles} particles, {self.rate_particle_steps_per_s:.3g} particle-steps/s"
        if self.phase:
            postfix += f", {self.phase}"
        self._bar.set_postfix_str(postfix, refresh=False)
        self._bar.refresh()

    def set_phase(self, phase: str) -> None:
        """Show the sample-chain phase (e.g. ``"plunge"``) next to the rate."""
        self.phase = phase

    def close(self) -> None:
        """Finish the bar (leave the last line on the terminal)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
