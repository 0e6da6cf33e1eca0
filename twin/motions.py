"""Prescribed joint motions as pure functions of time, composed from YAML phases (table 4.38, 4.30).

Each phase drives one joint (named directly or through its actuator) with a trapezoidal velocity
profile: a linear ramp up over ``ramp_s``, a cruise at the commanded speed, a ramp down over
``ramp_s``. Velocity is continuous; the move covers exactly the commanded distance or angle and
lasts ``distance / speed + ramp_s`` (a move too short to reach cruise speed becomes a triangle of
the same acceleration). A spin phase ramps a joint up to a constant speed (the Dual-Rasp cutters
at 2000 / 6000 / 10000 RPM, table 4.30, optionally a counter-rotating partner joint) and back down.

Phases without an explicit ``start_s`` start when the previous phase in the list ends
(``"after_previous"``) or together with it (``"with_previous"``). Between phases a joint holds
its position. Phases on the same joint must not overlap. Joint limits (``jnt_range`` of the
MuJoCo model) are checked at every phase end (profiles are monotonic, so the extremes lie there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Union

import mujoco
import numpy as np

from dem.errors import InputError
from dem.schema import block, spec

Start = Union[float, Literal["after_previous", "with_previous"]]
_START_DOC = "start time (s), or 'after_previous' / 'with_previous' relative to the previous phase"


@block
class Translate:
    """Move a slide joint by ``distance_m`` at ``speed_mps`` (e.g. plunge 10 mm at 2 mm/s)."""

    type: Literal["translate"] = spec("phase type")
    name: str = spec("phase name (disturbances and loss per phase refer to it)")
    joint: str = spec("slide joint (or the actuator driving it)")
    distance_m: float = spec("signed displacement along the joint axis", unit="m")
    speed_mps: float = spec("cruise speed", unit="m/s", gt=0)
    ramp_s: float = spec("duration of each velocity ramp", unit="s", default=0.5, ge=0)
    start_s: Start = spec(_START_DOC, unit="s", default="after_previous")


@block
class Rotate:
    """Turn a hinge joint by ``angle_deg`` at ``rate_degps`` (scoop arc, deposit, guide, door)."""

    type: Literal["rotate"] = spec("phase type")
    name: str = spec("phase name (disturbances and loss per phase refer to it)")
    joint: str = spec("hinge joint (or the actuator driving it)")
    angle_deg: float = spec("signed rotation about the joint axis", unit="deg")
    rate_degps: float = spec("cruise angular rate", unit="deg/s", gt=0)
    ramp_s: float = spec("duration of each velocity ramp", unit="s", default=0.5, ge=0)
    start_s: Start = spec(_START_DOC, unit="s", default="after_previous")


@block
class Spin:
    """Spin a hinge joint at ``speed_rpm`` for ``duration_s`` (ramps included)."""

    type: Literal["spin"] = spec("phase type")
    name: str = spec("phase name")
    joint: str = spec("hinge joint (or the actuator driving it)")
    speed_rpm: float = spec("signed cruise speed", unit="rpm")
    duration_s: float = spec("total duration, spin-up and spin-down included", unit="s", gt=0)
    ramp_s: float = spec("spin-up and spin-down duration", unit="s", default=0.2, ge=0)
    counter_joint: str | None = spec(
        "second hinge turning at -speed_rpm (counter-rotating cutter), or null", default=None
    )
    start_s: Start = spec(_START_DOC, unit="s", default="after_previous")


Phase = Union[Translate, Rotate, Spin]


@dataclass(frozen=True)
class PhaseWindow:
    """When a named phase runs: [start_s, end_s]."""

    name: str
    start_s: float
    end_s: float


class MotionPlan:
    """Joint trajectories of a list of phases, evaluated as pure functions of time.

    Args:
        model: the MuJoCo model (joint names, types, limits, initial positions ``qpos0``).
        phases: loaded phase blocks in order.
        path: key path of the phase list, for error messages.
        initial_qpos: starting joint positions (defaults to ``model.qpos0``), float64[nq].
    """

    def __init__(self, model: mujoco.MjModel, phases: list, path: str = "twin.motions",
                 initial_qpos: np.ndarray | None = None):
        qpos0 = model.qpos0 if initial_qpos is None else np.asarray(initial_qpos, float)
        rows = []
        self.windows: list[PhaseWindow] = []
        previous = (0.0, 0.0)
        joints: list[int] = []
        for i, phase in enumerate(phases):
            here = f"{path}.{i}"
            start = _start_time(phase.start_s, previous)
            names = [phase.joint] + ([phase.counter_joint] if _counter(phase) else [])
            for k, name in enumerate(names):
                jid = _joint_id(model, name, f"{here}.{'joint' if k == 0 else 'counter_joint'}")
                _check_type(model, jid, phase, here)
                if jid not in joints:
                    joints.append(jid)
                sign = -1.0 if k == 1 else 1.0
                rows.append((joints.index(jid), start, *_profile(phase), sign, i))
            end = start + _profile(phase)[0]
            self.windows.append(PhaseWindow(phase.name, start, end))
            previous = (start, end)
        self.joint_ids = np.array(joints, dtype=np.int64)
        self.qpos_adr = model.jnt_qposadr[self.joint_ids]
        self.dof_adr = model.jnt_dofadr[self.joint_ids]
        self.joint_names = [model.joint(j).name for j in joints]
        self.initial_q = qpos0[self.qpos_adr].copy()
        table = np.array([r[:-1] for r in rows], dtype=float).reshape(-1, 7)
        self._column = table[:, 0].astype(np.int64)
        (self._start, self._duration, self._ramp, self._peak, self._accel,
         self._sign) = table[:, 1:].T
        self._phase_index = [r[-1] for r in rows]
        self.end_s = max((w.end_s for w in self.windows), default=0.0)
        self._check_overlap(phases, path)
        self._check_limits(model, phases, path)

    def window(self, name: str) -> PhaseWindow:
        """The time window of the phase called `name`."""
        for w in self.windows:
            if w.name == name:
                return w
        raise KeyError(name)

    def evaluate(self, time_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint positions, velocities and accelerations at `time_s`.

        Args:
            time_s: a scalar or float64[K] (s).

        Returns:
            (q, qd, qdd), each float64[K, J] (or [J] for a scalar time), in the joints' units
            (m, m/s, m/s² for slides; rad, rad/s, rad/s² for hinges); J = len(self.joint_names).
        """
        t = np.atleast_1d(np.asarray(time_s, dtype=float))[:, None]
        tau = np.clip(t - self._start, 0.0, self._duration)
        s, v, a = _trapezoid(tau, self._duration, self._ramp, self._peak, self._accel)
        n = len(self.joint_ids)
        q = np.tile(self.initial_q, (t.shape[0], 1))
        qd = np.zeros_like(q)
        qdd = np.zeros_like(q)
        active = (t > self._start) & (t < self._start + self._duration)
        for column in range(n):
            cols = self._column == column
            sign = self._sign[cols]
            q[:, column] += (s[:, cols] * sign).sum(axis=1)
            qd[:, column] += (v[:, cols] * sign * active[:, cols]).sum(axis=1)
            qdd[:, column] += (a[:, cols] * sign * active[:, cols]).sum(axis=1)
        if np.ndim(time_s) == 0:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def _check_overlap(self, phases: list, path: str) -> None:
        end = self._start + self._duration
        for i in range(len(self._start)):
            for k in range(i):
                same = self._column[i] == self._column[k]
                if same and self._start[i] < end[k] - 1e-12 and self._start[k] < end[i] - 1e-12:
                    a, b = phases[self._phase_index[k]], phases[self._phase_index[i]]
                    raise InputError(
                        f"{path}.{self._phase_index[i]}",
                        f"phase '{b.name}' overlaps phase '{a.name}' on joint "
                        f"'{self.joint_names[self._column[i]]}'; start it after {end[k]:.6g} s",
                    )

    def _check_limits(self, model: mujoco.MjModel, phases: list, path: str) -> None:
        ends = self._start + self._duration
        q, _, _ = self.evaluate(ends)
        for row, column in enumerate(self._column):
            jid = self.joint_ids[column]
            low, high = model.jnt_range[jid]
            value = q[row, column]
            if model.jnt_limited[jid] and not low - 1e-9 <= value <= high + 1e-9:
                index = self._phase_index[row]
                unit = "m" if model.jnt_type[jid] == mujoco.mjtJoint.mjJNT_SLIDE else "rad"
                raise InputError(
                    f"{path}.{index}",
                    f"phase '{phases[index].name}' drives joint '{self.joint_names[column]}' to "
                    f"{value:.6g} {unit} at t = {ends[row]:.6g} s, outside its range "
                    f"[{low:.6g}, {high:.6g}] {unit}; reduce the distance/angle or move the start",
                )


def _counter(phase) -> bool:
    return isinstance(phase, Spin) and phase.counter_joint is not None


def _start_time(start: Start, previous: tuple[float, float]) -> float:
    if start == "after_previous":
        return previous[1]
    if start == "with_previous":
        return previous[0]
    return float(start)


def _joint_id(model: mujoco.MjModel, name: str, path: str) -> int:
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
        aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if aid >= 0 and model.actuator_trntype[aid] == mujoco.mjtTrn.mjTRN_JOINT:
            jid = int(model.actuator_trnid[aid, 0])
    if jid < 0:
        names = [model.joint(j).name for j in range(model.njnt)]
        raise InputError(path, f"no joint or joint actuator named {name!r}; joints: {names}")
    return jid


def _check_type(model: mujoco.MjModel, jid: int, phase, path: str) -> None:
    kind = model.jnt_type[jid]
    slide, hinge = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE
    wanted = slide if isinstance(phase, Translate) else hinge
    if kind != wanted:
        need = "slide" if wanted == mujoco.mjtJoint.mjJNT_SLIDE else "hinge"
        raise InputError(f"{path}.joint", f"a {phase.type} phase needs a {need} joint; "
                         f"'{model.joint(jid).name}' is a {mujoco.mjtJoint(kind).name}")


def _profile(phase) -> tuple[float, float, float, float]:
    """(duration_s, ramp_s, signed peak speed, acceleration magnitude) of a phase."""
    if isinstance(phase, Spin):
        speed = phase.speed_rpm * 2.0 * math.pi / 60.0
        ramp = min(phase.ramp_s, phase.duration_s / 2.0)
        # A spin is a trapezoid with a given duration: distance = speed * (duration - ramp).
        accel = abs(speed) / ramp if ramp > 0 else 0.0
        return phase.duration_s, ramp, speed, accel
    if isinstance(phase, Translate):
        distance, speed = phase.distance_m, phase.speed_mps
    else:
        distance, speed = math.radians(phase.angle_deg), math.radians(phase.rate_degps)
    return trapezoid_timing(distance, speed, phase.ramp_s)


def trapezoid_timing(distance: float, speed: float, ramp_s: float
                     ) -> tuple[float, float, float, float]:
    """Timing of a trapezoidal move of `distance` at cruise `speed` with ramps of `ramp_s`.

    Returns:
        (duration_s, actual ramp_s, signed peak speed, acceleration magnitude). With cruise the
        duration is |distance| / speed + ramp_s; a shorter move keeps the acceleration
        speed / ramp_s and becomes a triangle.
    """
    length = abs(distance)
    sign = 1.0 if distance >= 0 else -1.0
    if ramp_s == 0 or length == 0:
        return length / speed, 0.0, sign * speed, 0.0
    accel = speed / ramp_s
    if length >= speed * ramp_s:
        return length / speed + ramp_s, ramp_s, sign * speed, accel
    peak = math.sqrt(length * accel)
    ramp = peak / accel
    return 2.0 * ramp, ramp, sign * peak, accel


def _trapezoid(tau, duration, ramp, peak, accel):
    """Position, velocity and acceleration of trapezoids at local times `tau` (broadcast [K, P])."""
    sign = np.sign(peak)
    a = sign * accel
    up = tau < ramp
    down = tau > duration - ramp
    back = duration - tau
    s_cruise = 0.5 * a * ramp**2 + peak * (tau - ramp)
    total = peak * (duration - ramp)
    s = np.where(up, 0.5 * a * tau**2, np.where(down, total - 0.5 * a * back**2, s_cruise))
    v = np.where(up, a * tau, np.where(down, a * back, peak))
    acc = np.where(up, a, np.where(down, -a, 0.0))
    no_ramp = ramp == 0
    s = np.where(no_ramp, peak * tau, s)
    v = np.where(no_ramp, peak, v)
    return s, v, np.where(no_ramp, 0.0, acc)
