"""Arm vibration disturbances per motion phase, scaled with gravity via the arm stiffness (§4.4.1).

Each phase carries an acceleration disturbance a(t) = A sin(ωt + φ) (eq. 4.31) with the peak
amplitude and frequency measured on IBARM at 1 g (table 4.41), integrated to the position
disturbance p(t) = -A / (2πf)² sin(ωt + φ) (eq. 4.32). It is superimposed on the basic motion of
the tool with a trapezoidal envelope (ramps of ``envelope_ramp_s``) so the amplitude changes
smoothly (figure 4.67). Time in the sine counts from the start of the phase.

Gravity scaling (§4.4.1): the arm stiffness scales as k ∝ (g / g_1g)^n (n =
``stiffness_scaling_exponent``, 1 in the dissertation), the natural frequency and the disturbance
frequency as √k, and the disturbance frequency is proportional to the arm's natural frequency
(IBARM: 3.5 Hz at 1 g), so f = f_table · (f_n / 3.5 Hz) · √(k / k_1g). The measured acceleration
amplitude A is kept. Hence the position peak grows as 1 / k: for the deposit phase (0.015 g at
3.5 Hz) the equations give 0.30 mm at 1 g, 3.0 mm at 0.1 g and 30 mm at 0.01 g, at 100 %,
31.6 % and 10 % of the 1 g frequency; ascend gives 0.18 mm at 1 g ("about 0.2 mm" in the text).

Discrepancy with the dissertation text (§4.4.2, case study 2): it quotes "about 1.5 mm" for the
deposit peak at 0.1 g while also saying the amplitude "increased of one order of magnitude"
(0.3 mm → 3 mm). Eq. 4.32 with the stated scaling gives 3.0 mm; this module follows the
equations. (Table 4.38 also lists 0.918 m/s² for 10 % of Earth's gravity, 9.81 · 0.1 = 0.981.)

The g of the stiffness law is the scenario's gravity unless ``stiffness_gravity_mps2`` names
another: §4.4.2's case study 3 runs at Enceladus' 0.113 m/s² (table 4.38) with "1% full RA's
stiffness", and its figures are those of 1 % (frequency "about 10%", deposit peak "about 30 mm",
ascend "about 20 mm"), not of 0.113 / 9.81 = 1.15 % (10.7 %, 26 mm, 16 mm).

Axes: the dissertation's Y is vertical, X horizontal; here they are the world z and x axes.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Literal

import numpy as np

from dem.errors import InputError
from dem.schema import block, load, spec

EARTH_GRAVITY_MPS2 = 9.81
"""Gravity of the 1 g measurements of table 4.41 (table 4.38 value), m/s²."""

IBARM_NATURAL_FREQUENCY_HZ = 3.5
"""Natural frequency of IBARM at 1 g (§4.4.1), the arm table 4.41 was measured on."""


@block
class PhaseDisturbance:
    """Acceleration disturbance of one phase, as measured at 1 g (table 4.41)."""

    acceleration_amplitude_g: float = spec("peak acceleration at 1 g, in Earth g", unit="g", ge=0)
    frequency_hz: float = spec("peak frequency at 1 g on IBARM", unit="Hz", gt=0)
    axes: list[Literal["x", "y", "z"]] = spec("world axes it acts along (z is vertical)")
    phase_rad: float = spec("phase φ of eq. 4.31 at the start of the phase", unit="rad",
                            default=0.0)


TABLE_4_41 = {
    "scooping": {"acceleration_amplitude_g": 0.0035, "frequency_hz": 11.0, "axes": ["z"]},
    "ascend": {"acceleration_amplitude_g": 0.009, "frequency_hz": 3.5, "axes": ["z"]},
    "move_to_lander": {"acceleration_amplitude_g": 0.002, "frequency_hz": 10.0, "axes": ["z"]},
    "deposit": {"acceleration_amplitude_g": 0.015, "frequency_hz": 3.5, "axes": ["x", "z"]},
}
"""Table 4.41 keyed by the scoop phase names of the scenarios (Y component = world z)."""


def _table_4_41() -> dict:
    return {k: PhaseDisturbance(**{**v, "axes": list(v["axes"])}) for k, v in TABLE_4_41.items()}


@block
class DisturbanceConfig:
    """Switchable gravity-scaled arm disturbance effect (§4.4.1); fitted by sim-to-real work."""

    enabled: bool = spec("superimpose the disturbances on the tool motion", default=False)
    stiffness_scaling_exponent: float = spec(
        "n in k ∝ (g / 9.81 m/s²)^n (arm stiffness vs gravity; 1 in §4.4.1)", default=1.0, ge=0
    )
    stiffness_gravity_mps2: float | None = spec(
        "g of the stiffness law (§4.4.2's case studies: 1 % stiffness at Enceladus' 0.113 m/s² "
        "is g = 0.0981); null: the scenario's gravity", unit="m/s^2", default=None, gt=0,
    )
    natural_frequency_hz: float = spec(
        "the arm's natural frequency at 1 g (IBARM: 3.5 Hz); disturbance frequencies scale with it",
        unit="Hz", default=IBARM_NATURAL_FREQUENCY_HZ, gt=0,
    )
    envelope_ramp_s: float = spec("ramp of the trapezoidal envelope at each phase end", unit="s",
                                  default=0.5, ge=0)
    site: str = spec("tool site the disturbance displaces", default="attachment_site")
    joints: list[str] = spec(
        "arm joints that realise the displacement through the site Jacobian (empty: the "
        "prescribed joints)", default=[],
    )
    phases: dict[str, PhaseDisturbance] = spec(
        "disturbance per motion phase name (default: table 4.41)", default={}
    )

    def phase_table(self) -> dict[str, PhaseDisturbance]:
        """The per-phase disturbances: ``phases`` if given, else table 4.41."""
        return dict(self.phases) if self.phases else _table_4_41()


class DisturbanceModel:
    """Position disturbance of the tool, a pure function of time.

    Args:
        config: the loaded disturbance block.
        windows: the motion phases' time windows (``twin.motions.PhaseWindow``).
        gravity_mps2: magnitude of the scenario's gravity (m/s²).
        path: key path of the block, for error messages.
    """

    def __init__(self, config: DisturbanceConfig, windows: list, gravity_mps2: float,
                 path: str = "twin.effects.disturbances"):
        if gravity_mps2 <= 0:
            raise InputError(path, f"gravity must be > 0 to scale the arm, got {gravity_mps2}")
        self.config = config
        exponent = config.stiffness_scaling_exponent
        stiffness_g = (gravity_mps2 if config.stiffness_gravity_mps2 is None
                       else config.stiffness_gravity_mps2)
        self.stiffness_ratio = (stiffness_g / EARTH_GRAVITY_MPS2) ** exponent
        self.frequency_scale = (config.natural_frequency_hz / IBARM_NATURAL_FREQUENCY_HZ
                                * math.sqrt(self.stiffness_ratio))
        self.natural_frequency_hz = config.natural_frequency_hz * math.sqrt(self.stiffness_ratio)
        by_name = {w.name: w for w in windows}
        rows = []
        for name, d in config.phase_table().items():
            if name not in by_name:
                raise InputError(f"{path}.phases.{name}", f"no motion phase named {name!r}; "
                                 f"phases: {sorted(by_name)}")
            w = by_name[name]
            f = d.frequency_hz * self.frequency_scale
            axes = np.zeros(3)
            axes[["xyz".index(a) for a in d.axes]] = 1.0
            ramp = min(config.envelope_ramp_s, 0.5 * (w.end_s - w.start_s))
            amplitude = d.acceleration_amplitude_g * EARTH_GRAVITY_MPS2
            rows.append((w.start_s, w.end_s, ramp, amplitude, 2 * math.pi * f, d.phase_rad, *axes))
        table = np.array(rows, dtype=float).reshape(-1, 9)
        self._start, self._end, self._ramp, self._accel, self._omega, self._phi = table[:, :6].T
        self._axes = table[:, 6:]
        self.names = list(config.phase_table())

    def frequency_hz(self, name: str) -> float:
        """Scaled disturbance frequency of phase `name` (Hz)."""
        return float(self._omega[self.names.index(name)] / (2 * math.pi))

    def peak_position_m(self, name: str) -> float:
        """Closed-form position peak A / (2πf)² of phase `name` (eq. 4.32), m."""
        i = self.names.index(name)
        return float(self._accel[i] / self._omega[i] ** 2)

    def line_acceleration_mps2(self, name: str) -> float:
        """Amplitude of phase `name`'s line alone, A·|axes| (eq. 4.31), m/s²: A on one axis, √2 A
        for the deposit's in-phase x and z."""
        i = self.names.index(name)
        return float(self._accel[i] * np.linalg.norm(self._axes[i]))

    def _lines(self, time_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every line under its trapezoidal envelope e(t), along its own axes: p = e p₀ (eq. 4.32),
        v = ė p₀ + e ṗ₀, a = 2 ė ṗ₀ + e p̈₀ (ë = 0 between the corners of a linear ramp).

        Args:
            time_s: float64[K] (s).

        Returns:
            (p, v, a), float64[K, L] each for the L lines, m, m/s, m/s².
        """
        tau = time_s[:, None] - self._start
        length = self._end - self._start
        inside = (tau > 0) & (tau < length)
        ramp = np.where(self._ramp > 0, self._ramp, 1.0)
        rising = (tau < self._ramp) & (self._ramp > 0)
        falling = (tau > length - self._ramp) & (self._ramp > 0)
        env = np.where(rising, tau / ramp, np.where(falling, (length - tau) / ramp, 1.0))
        denv = np.where(rising, 1.0 / ramp, np.where(falling, -1.0 / ramp, 0.0))
        env, denv = env * inside, denv * inside
        arg = self._omega * tau + self._phi
        s, c = np.sin(arg), np.cos(arg)
        pos = -self._accel / self._omega**2 * s
        vel = -self._accel / self._omega * c
        acc = self._accel * s
        return env * pos, denv * pos + env * vel, 2 * denv * vel + env * acc

    def evaluate(self, time_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World-frame position, velocity and acceleration offsets of the tool.

        Args:
            time_s: a scalar or float64[K] (s).

        Returns:
            (p, v, a), float64[K, 3] each (or [3] for a scalar), m, m/s, m/s².
        """
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        p, v, a = (x @ self._axes for x in self._lines(t))
        if np.ndim(time_s) == 0:
            return p[0], v[0], a[0]
        return p, v, a

    def line_peaks(self, sample_s: float = 1e-4) -> dict[str, LinePeaks]:
        """What the trapezoidal envelope adds to each phase's line (eq. 4.31-4.32, §4.4.1).

        The envelope's slope ė = ±1/τ adds 2 ė ṗ₀ to the line's acceleration, at most 2 A/(ωτ),
        and each corner of a linear ramp of duration τ steps the velocity by |p₀|/τ there. The
        peak |a| is sampled every `sample_s` over the phase and at both sides of each corner;
        the velocity steps are the one-sided limits at the corners (start, start + τ, end - τ,
        end), 1 ns either side.

        Args:
            sample_s: sampling interval of the peak acceleration (s), > 0.

        Returns:
            phase name -> :class:`LinePeaks`, the phases in table order.
        """
        if not sample_s > 0:
            raise InputError("sample_s", f"must be > 0 s, got {sample_s}")
        side_s = 1e-9
        peaks = {}
        for i, name in enumerate(self.names):
            length = self._end[i] - self._start[i]
            corners = self._start[i] + np.array([0.0, self._ramp[i], length - self._ramp[i],
                                                 length])
            _, before, a_before = (x[:, i] for x in self._lines(corners - side_s))
            _, after, a_after = (x[:, i] for x in self._lines(corners + side_s))
            t = self._start[i] + sample_s * np.arange(math.ceil(length / sample_s) + 1)
            a = self._lines(t)[2][:, i]
            norm = float(np.linalg.norm(self._axes[i]))
            peak = max(np.abs(a).max(), np.abs(a_before).max(), np.abs(a_after).max())
            peaks[name] = LinePeaks(line_acceleration_mps2=self.line_acceleration_mps2(name),
                                    peak_acceleration_mps2=norm * float(peak),
                                    velocity_step_mps=norm * float(np.abs(after - before).max()))
        return peaks


@dataclass(frozen=True)
class LinePeaks:
    """One phase's prescribed disturbance under its envelope (:meth:`DisturbanceModel.line_peaks`).

    Attributes:
        line_acceleration_mps2: the line alone, A·|axes| (eq. 4.31), m/s².
        peak_acceleration_mps2: peak |a| of the line under the envelope, m/s².
        velocity_step_mps: largest velocity step |Δv| at a corner of the envelope, m/s.
    """

    line_acceleration_mps2: float
    peak_acceleration_mps2: float
    velocity_step_mps: float


def main(argv: list[str] | None = None) -> int:
    """``python -m twin.disturbances SCENARIO [--set KEY=VALUE ...]``: print each phase's
    :class:`LinePeaks` for a twin scenario (MuJoCo only, no DEM), accelerations also in units of
    the scenario's |g|; returns the exit status (2 on bad input)."""
    import argparse

    from twin.scenario import load_raw
    from twin.twin_config import TwinConfig
    from twin.twin_run import TwinRun

    parser = argparse.ArgumentParser(prog="python -m twin.disturbances", description=main.__doc__)
    parser.add_argument("scenario", help="scenario file (a library name or a path)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="dotted override, as for twin run")
    args = parser.parse_args(argv)
    try:
        raw = load_raw(args.scenario, args.overrides)
        if not isinstance(raw.get("twin"), dict):
            raise InputError("twin", f"{args.scenario} has no twin: block")
        twin = dict(raw["twin"])
        if twin.get("gravity_mps2") is None and isinstance(raw.get("dem"), dict):
            from dem.config import DemConfig

            twin["gravity_mps2"] = list(load(DemConfig, raw["dem"], "dem").gravity_mps2)
        run = TwinRun(load(TwinConfig, twin, "twin"), None)
        if run.disturbance is None:
            raise InputError("twin.effects.disturbances.enabled", "is false: no disturbance")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    g = float(np.linalg.norm(run.model.opt.gravity))
    print(f"{'phase':16s} {'line g':>8s} {'peak g':>8s} {'line m/s2':>10s} {'peak m/s2':>10s} "
          f"{'step mm/s':>10s}   (g = {g:.4g} m/s2)")
    for name, peak in run.disturbance.line_peaks().items():
        line, top = peak.line_acceleration_mps2, peak.peak_acceleration_mps2
        print(f"{name:16s} {line / g:8.3f} {top / g:8.3f} {line:10.4f} {top:10.4f} "
              f"{peak.velocity_step_mps * 1e3:10.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
