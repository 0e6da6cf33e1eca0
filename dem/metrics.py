"""Granular-flow metrics of §4.3.1.2: speed and dispersion-angle statistics in a control volume.

The dissertation characterises the flow thrown by the Dual-Rasp like a ballistic projectile
(§4.3.1.2, figures 4.11–4.14): in a user-defined control volume it takes, over the particles there,

* the velocity magnitude ``|v|``;
* the *elevation* dispersion angle, measured from the horizontal forward axis (the X axis of
  figure 4.12) in the side view, i.e. in the vertical plane spanned by ``forward`` and ``up``:
  ``elevation = atan2(v·up, v·forward)``;
* the *azimuth* dispersion angle, measured from the longitudinal symmetry axis of the sampler
  (the green dashed line of figure 4.13) in the top view, i.e. in the horizontal plane:
  ``azimuth = atan2(v·lateral, v·forward)`` with ``lateral = up × forward``.

Both are projected angles (what the side and top views of figures 4.12/4.13 and 4.40/4.41 show),
in degrees in (-180, 180]. For each metric it reports the mean and the 25/50/75th percentiles and
the *filling bands*: the range of values holding a given share of the particles (figures
4.40–4.41 draw the 25, 50 and 75 % bands). Counts and mass per named region over time complete
the set. Everything is plain numpy over the state arrays (no solver needed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from dem.errors import InputError
from dem.schema import block, spec
from dem.status import IN_REGION
from dem.status import NAMES as STATUS_NAMES


@block
class BoxVolume:
    """Axis-aligned box control volume."""

    type: Literal["box"] = spec("control-volume kind", default="box")
    min_m: tuple[float, float, float] = spec("lower corner (x, y, z)", unit="m")
    max_m: tuple[float, float, float] = spec("upper corner (x, y, z)", unit="m")

    def __post_init__(self):
        if any(lo >= hi for lo, hi in zip(self.min_m, self.max_m)):
            raise ValueError(f"max_m {self.max_m} must exceed min_m {self.min_m} in every axis")


@block
class SlabVolume:
    """The region between two parallel planes: ``0 <= (x - point_m)·n <= thickness_m``."""

    type: Literal["slab"] = spec("control-volume kind", default="slab")
    point_m: tuple[float, float, float] = spec("a point on the first plane", unit="m")
    normal: tuple[float, float, float] = spec("normal of the planes, towards the second one")
    thickness_m: float = spec("distance between the two planes", unit="m", gt=0)

    def __post_init__(self):
        if np.linalg.norm(self.normal) == 0.0:
            raise ValueError("normal must be a non-zero vector")


ControlVolume = BoxVolume | SlabVolume


def inside(position_m: np.ndarray, volume: ControlVolume) -> np.ndarray:
    """Mask of the particles inside `volume`.

    Args:
        position_m: ``[n, 3]`` particle centres, m.
        volume: a :class:`BoxVolume` or :class:`SlabVolume`.

    Returns:
        ``[n]`` bool, True where the centre lies in the volume (boundaries included).
    """
    position_m = np.asarray(position_m, dtype=float)
    if isinstance(volume, BoxVolume):
        lo, hi = np.asarray(volume.min_m), np.asarray(volume.max_m)
        return np.all((position_m >= lo) & (position_m <= hi), axis=1)
    normal = np.asarray(volume.normal, dtype=float)
    distance_m = (position_m - np.asarray(volume.point_m)) @ (normal / np.linalg.norm(normal))
    return (distance_m >= 0.0) & (distance_m <= volume.thickness_m)


def flow_frame(forward=(1.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Orthonormal rows (forward, lateral, up) with ``forward`` made horizontal (⊥ up).

    Raises:
        InputError: if `forward` is parallel to `up` or either is zero.
    """
    up = np.asarray(up, dtype=float)
    forward = np.asarray(forward, dtype=float)
    if np.linalg.norm(up) == 0.0:
        raise InputError("up", "must be a non-zero vector")
    up = up / np.linalg.norm(up)
    forward = forward - (forward @ up) * up
    if np.linalg.norm(forward) < 1e-12:
        raise InputError("forward", "must have a component perpendicular to 'up'")
    forward = forward / np.linalg.norm(forward)
    return np.array([forward, np.cross(up, forward), up])


def dispersion_angles_deg(
    velocity_mps: np.ndarray, forward=(1.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)
) -> tuple[np.ndarray, np.ndarray]:
    """Elevation and azimuth dispersion angles of §4.3.1.2 (figures 4.12, 4.13).

    Args:
        velocity_mps: ``[n, 3]`` velocities, m/s.
        forward: the sampler's longitudinal axis (projected onto the horizontal plane).
        up: the vertical (opposite to gravity).

    Returns:
        ``(elevation_deg[n], azimuth_deg[n])``: ``atan2(v·up, v·forward)`` (side view) and
        ``atan2(v·lateral, v·forward)`` (top view), degrees in (-180, 180].
    """
    local = np.asarray(velocity_mps, dtype=float) @ flow_frame(forward, up).T
    elevation = np.degrees(np.arctan2(local[:, 2], local[:, 0]))
    azimuth = np.degrees(np.arctan2(local[:, 1], local[:, 0]))
    return elevation, azimuth


def filling_band(
    values: np.ndarray, share: float, kind: Literal["central", "shortest"] = "central"
) -> tuple[float, float]:
    """The range of `values` holding `share` of the particles (the "filling band", §4.3.1.2).

    Args:
        values: ``[n]`` samples of one metric (n >= 1).
        share: fraction of particles in the band, 0 < share <= 1.
        kind: ``central`` cuts equal tails, i.e. the percentiles ``50 ∓ 50·share``;
            ``shortest`` is the narrowest interval holding ``ceil(share·n)`` samples.

    Returns:
        ``(low, high)`` in the unit of `values`.
    """
    if not 0.0 < share <= 1.0:
        raise InputError("share", f"{share!r} is out of range; allowed: 0 < share <= 1")
    values = np.sort(np.asarray(values, dtype=float))
    if values.size == 0:
        raise InputError("values", "no particles: a filling band needs at least one value")
    if kind == "central":
        low, high = np.percentile(values, [50.0 * (1.0 - share), 50.0 * (1.0 + share)])
        return float(low), float(high)
    count = max(1, int(np.ceil(share * values.size - 1e-9)))
    widths = values[count - 1:] - values[: values.size - count + 1]
    start = int(np.argmin(widths))
    return float(values[start]), float(values[start + count - 1])


@dataclass(frozen=True)
class Summary:
    """Mean, quartiles and filling bands of one metric over the particles of a control volume."""

    count: int
    mean: float
    p25: float
    p50: float
    p75: float
    bands: dict[float, tuple[float, float]]


def summarize(
    values: np.ndarray,
    shares=(0.25, 0.50, 0.75),
    kind: Literal["central", "shortest"] = "central",
) -> Summary:
    """Summary (mean, 25/50/75th percentiles with linear interpolation, filling bands) of `values`.

    An empty `values` gives ``count = 0`` and NaN statistics (an empty control volume is a
    legitimate outcome, reported as such, not an error).
    """
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        nan = float("nan")
        return Summary(0, nan, nan, nan, nan, {s: (nan, nan) for s in shares})
    p25, p50, p75 = np.percentile(values, [25.0, 50.0, 75.0])
    bands = {s: filling_band(values, s, kind) for s in shares}
    return Summary(values.size, float(values.mean()), float(p25), float(p50), float(p75), bands)


def flow_metrics(
    position_m: np.ndarray,
    velocity_mps: np.ndarray,
    volume: ControlVolume | None = None,
    forward=(1.0, 0.0, 0.0),
    up=(0.0, 0.0, 1.0),
    shares=(0.25, 0.50, 0.75),
    kind: Literal["central", "shortest"] = "central",
) -> dict[str, Summary]:
    """The three analysis metrics of §4.3.1.2 over the particles inside `volume` (all if None).

    Args:
        position_m: ``[n, 3]`` positions, m.
        velocity_mps: ``[n, 3]`` velocities, m/s.
        volume: control volume; None takes every particle.
        forward, up: the flow frame of :func:`dispersion_angles_deg`.
        shares, kind: filling bands of :func:`filling_band`.

    Returns:
        ``{"speed_mps": ..., "elevation_deg": ..., "azimuth_deg": ...}`` of :class:`Summary`.
    """
    velocity_mps = np.asarray(velocity_mps, dtype=float)
    if volume is not None:
        velocity_mps = velocity_mps[inside(position_m, volume)]
    elevation, azimuth = dispersion_angles_deg(velocity_mps, forward, up)
    return {
        "speed_mps": summarize(np.linalg.norm(velocity_mps, axis=1), shares, kind),
        "elevation_deg": summarize(elevation, shares, kind),
        "azimuth_deg": summarize(azimuth, shares, kind),
    }


def histogram(values: np.ndarray, bin_edges: np.ndarray) -> np.ndarray:
    """Share of the particles in each bin (the distribution plots of figures 4.11–4.13).

    Returns:
        ``[len(bin_edges) - 1]`` fractions of ``len(values)`` (values outside the edges count in
        the denominator, so the shares sum to the fraction inside the edges).
    """
    values = np.asarray(values, dtype=float)
    counts, _ = np.histogram(values, bins=bin_edges)
    return counts / max(values.size, 1)


def volume_history(
    position_m: np.ndarray, mass_kg: np.ndarray, volumes: dict[str, ControlVolume]
) -> dict[str, dict[str, np.ndarray]]:
    """Particle count and mass inside each named control volume at each output time.

    Args:
        position_m: ``[T, n, 3]`` positions over time, m.
        mass_kg: ``[n]`` particle masses, kg.
        volumes: name -> control volume.

    Returns:
        name -> ``{"count": int[T], "mass_kg": float[T]}``.
    """
    position_m = np.asarray(position_m, dtype=float)
    mass_kg = np.asarray(mass_kg, dtype=float)
    out = {}
    for name, volume in volumes.items():
        masks = np.stack([inside(frame, volume) for frame in position_m])
        out[name] = {"count": masks.sum(axis=1), "mass_kg": masks @ mass_kg}
    return out


def region_history(
    status: np.ndarray, region_id: np.ndarray, mass_kg: np.ndarray, region_names: list[str],
    in_region_code: int = IN_REGION,
) -> dict[str, dict[str, np.ndarray]]:
    """Particle count and mass per named region (status IN_REGION, by region id) over time.

    Args:
        status: ``[T, n]`` int8 status codes (dem/status.py).
        region_id: ``[T, n]`` or ``[n]`` region index of each particle (meaningful where
            ``status == in_region_code``).
        mass_kg: ``[n]`` masses, kg.
        region_names: index -> name.
        in_region_code: the IN_REGION status code (dem/status.py).

    Returns:
        name -> ``{"count": int[T], "mass_kg": float[T]}``.
    """
    status = np.atleast_2d(status)
    region_id = np.broadcast_to(region_id, status.shape)
    mass_kg = np.asarray(mass_kg, dtype=float)
    out = {}
    for index, name in enumerate(region_names):
        masks = (status == in_region_code) & (region_id == index)
        out[name] = {"count": masks.sum(axis=1), "mass_kg": masks @ mass_kg}
    return out


def status_history(
    status: np.ndarray, mass_kg: np.ndarray, codes: dict[str, int] | None = None
) -> dict[str, dict[str, np.ndarray]]:
    """Particle count and mass per status code over time; the counts add up to n at every row.

    Args:
        status: ``[T, n]`` status codes.
        mass_kg: ``[n]`` masses, kg.
        codes: name -> status code; default: the codes of dem/status.py by their names.
    """
    if codes is None:
        codes = {name: code for code, name in enumerate(STATUS_NAMES)}
    status = np.atleast_2d(status)
    mass_kg = np.asarray(mass_kg, dtype=float)
    return {
        name: {"count": (status == code).sum(axis=1), "mass_kg": (status == code) @ mass_kg}
        for name, code in codes.items()
    }
