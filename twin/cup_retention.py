"""What a collection cup retains (§4.3.2): its cavity, and the rule of a grain that cannot leave.

The cup is the mesh of ``dem.geometry.collection_cup`` (right semi-elliptical cylinder of table
4.34). A grain is *in the cup* when its centre lies in the cavity (:meth:`CupCavity.contains`,
cup frame), and *retained* when it is in the cup with a kinetic energy in the cup's frame,
translation and spin, below what lifts it to the lowest point of the inlet rim against the
run's gravity (:meth:`CupCavity.cannot_leave`). One rule at every gravity, used by ``twin run``'s
collected mass (:func:`retained_mass_kg`) and by the Dual-Rasp studies' tracker.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from dem.geometry import collection_cup

_CUP_DEFAULTS = inspect.signature(collection_cup).parameters
"""The cup builder's defaults: the table 4.34 cup (one source of truth for the geometry)."""


@dataclass(frozen=True)
class CupCavity:
    """Cavity of a ``collection_cup`` of the given outer sizes (m; defaults: table 4.34).

    Cup frame (``dem.geometry.collection_cup``): x across the width, y from the flat wall to the
    apex of the semi-ellipse, z up from the outer bottom to the inlet at z = height.
    """

    length_m: float = _CUP_DEFAULTS["length_m"].default
    width_m: float = _CUP_DEFAULTS["width_m"].default
    height_m: float = _CUP_DEFAULTS["height_m"].default
    wall_thickness_m: float = _CUP_DEFAULTS["wall_thickness_m"].default

    @classmethod
    def of_part(cls, params: dict) -> CupCavity:
        """The cavity of the cup built with keyword arguments `params` (the retention
        features and mesh size do not change the cavity's bounds)."""
        return cls(**{f.name: float(params[f.name]) for f in fields(cls) if f.name in params})

    def semi_axes_m(self) -> tuple[float, float, float]:
        """(wall thickness t, semi-axis a across, semi-axis b along) of the semi-elliptical
        cavity (m): its flat wall lies at y = t, its floor at z = t."""
        t = self.wall_thickness_m
        return t, self.width_m / 2 - t, self.length_m - 2 * t

    def contains(self, local_m: np.ndarray) -> np.ndarray:
        """Mask of points (cup frame, ``[n, 3]`` m) inside the cavity."""
        t, a_in, b_in = self.semi_axes_m()
        x, y, z = local_m[:, 0], local_m[:, 1], local_m[:, 2]
        return ((z >= t) & (z <= self.height_m) & (y >= t)
                & ((x / a_in) ** 2 + ((y - t) / b_in) ** 2 <= 1.0))

    @cached_property
    def inlet_rim_m(self) -> np.ndarray:
        """Points (cup frame, ``[721, 3]`` m) on the edge of the inlet opening (the cavity's top
        face, z = height), every 0.25° of the inner semi-elliptical arc, whose ends are the
        corners of its straight edge along the flat wall (a straight edge is lowest at one of
        its ends): the lowest rim point is found to R (1 − cos 0.125°) with R at most the
        longer inner semi-axis, 0.14 µm for the table 4.34 cup."""
        t, a_in, b_in = self.semi_axes_m()
        angle = np.linspace(0.0, math.pi, 721)
        return np.stack([a_in * np.cos(angle), t + b_in * np.sin(angle),
                         np.full(angle.size, self.height_m)], axis=1)

    def cannot_leave(self, local_m: np.ndarray, velocity_mps: np.ndarray,
                     angular_velocity_radps: np.ndarray, radius_m: np.ndarray,
                     up_local: np.ndarray, gravity_mps2: float) -> np.ndarray:
        """Mask of grains in the cup that cannot leave it: mechanical energy per mass below
        that of a grain at rest at the lowest point of the inlet rim.

        ½ |v|² + ⅕ r² |ω|² < |g| (h_rim − h), with v, ω the grain's velocity and spin relative
        to the cup, h its centre's height and h_rim the lowest rim point's
        (:attr:`inlet_rim_m`), both along `up_local` (against gravity). Leaving takes the
        centre over the rim, and contacts with the cup and settled grains only dissipate
        (friction turns spin into translation: a spinning grain lands and rolls off), so such a
        grain stays unless a faster one strikes it or the cup accelerates: a lower bound of what
        the cup keeps. A grain at or above the lowest rim point is never retained; at zero
        gravity nothing is.

        Args:
            local_m: grain centres in the cup frame ``[n, 3]`` (m).
            velocity_mps, angular_velocity_radps: relative to the cup ``[n, 3]`` (any frame).
            radius_m: ``[n]``.
            up_local: unit vector against gravity in the cup frame ``[3]``.
            gravity_mps2: |g|.
        """
        rise_m = float((self.inlet_rim_m @ up_local).min()) - local_m @ up_local
        energy = 0.5 * np.einsum("ij,ij->i", velocity_mps, velocity_mps) + 0.2 * radius_m**2 * (
            np.einsum("ij,ij->i", angular_velocity_radps, angular_velocity_radps))
        return (rise_m > 0.0) & (energy < gravity_mps2 * rise_m)


def cavity_of(run, mesh_name: str) -> CupCavity | None:
    """The cavity of coupled mesh `mesh_name` of a ``TwinRun`` where it is a
    ``collection_cup``, else None."""
    body = next((b for b in run.config.coupling.bodies if b.mesh == mesh_name), None)
    if body is None or body.part != "collection_cup":
        return None
    return CupCavity.of_part(body.params)


def cup_contents(run, mesh_name: str,
                 cavity: CupCavity) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masks ``[n]`` of the grains of a ``TwinRun`` inside `cavity`, the cavity of its coupled
    cup mesh `mesh_name`, now, and of those that cannot leave it (velocities and spin relative
    to the cup, against the run's gravity); and each grain's velocity relative to the cup, on
    the cup's axes ``[n, 3]`` (m/s, :class:`CupCavity`'s frame: z up to the inlet; 0 outside
    the cavity)."""
    state = run.sim.state
    gravity = np.asarray(run.sim.config.gravity_mps2, float)
    gravity_mps2 = float(np.linalg.norm(gravity))
    up = -gravity / max(gravity_mps2, 1e-300)
    frame = run.coupler.mesh_frame(run.coupler.mesh_names.index(mesh_name))
    local = frame.to_local(state.position_m)
    inside = cavity.contains(local)
    i = np.flatnonzero(inside)
    velocity = frame.relative_velocity_mps(state.position_m[i], state.velocity_mps[i])
    retained = np.zeros(state.n, bool)
    retained[i] = cavity.cannot_leave(
        local[i], velocity, state.angular_velocity_radps[i] - frame.angular_velocity_radps,
        state.radius_m[i], up @ frame.rotation, gravity_mps2)
    velocity_local_mps = np.zeros((state.n, 3))
    velocity_local_mps[i] = velocity @ frame.rotation
    return inside, retained, velocity_local_mps


def retained_mass_kg(run, mesh_name: str) -> float | None:
    """Mass (kg) of the grains of a ``TwinRun`` that its cup, coupled mesh `mesh_name`, retains
    now (:func:`cup_contents`); None where that mesh is not a ``collection_cup``."""
    cavity = cavity_of(run, mesh_name)
    if cavity is None:
        return None
    _, retained, _ = cup_contents(run, mesh_name, cavity)
    return float(run.sim.state.mass_kg[retained].sum())
