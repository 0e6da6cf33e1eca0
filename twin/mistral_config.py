"""Schema of a ``kind: mistral`` scenario (dissertation §2.1.2 inputs, table 2.3 / 2.5 layout)."""

from __future__ import annotations

from typing import Literal

import numpy as np

from dem.errors import InputError
from dem.schema import block, load, spec
from twin.mistral import MistralInputs, body_radius_m


@block
class Lander:
    """Physical and geometrical parameters of the lander (§2.1.2, figures 2.2–2.9)."""

    legs: Literal[3, 4] = spec("number of legs: 3 (hexagonal body) or 4 (octagonal body)")
    mass_kg: float = spec("lander mass m", unit="kg", gt=0)
    body_side_m: float = spec("length of the body's side D", unit="m", gt=0)
    leg_projection_m: float = spec(
        "length of the leg's projection in the XY plane L_g", unit="m", ge=0
    )
    footpad_diameter_m: float = spec(
        "footpad diameter d (enters the 4-leg footpad position, eq. 2.11)",
        unit="m",
        ge=0,
        default=0.0,
    )
    cg_m: tuple[float, float, float] = spec(
        "centre of gravity [C_Gx, C_Gy, C_Gz] in the LRF", unit="m"
    )
    footpad_mu: float = spec("footpad-to-ground friction coefficient μ", gt=0)


@block
class Environment:
    """Environmental parameters (§2.1.2): gravity and slopes."""

    gravity_mps2: float = spec("gravitational acceleration g", unit="m/s^2", gt=0)
    slope_deg: tuple[float, float] = spec(
        "global ground slope [δ_g about X, γ_g about Y]",
        unit="deg",
        gt=-90,
        lt=90,
        default=[0.0, 0.0],
    )
    local_slope_deg: tuple[float, float] = spec(
        "local ground slope at the spot [δ_s about X, γ_s about Y]",
        unit="deg",
        gt=-90,
        lt=90,
        default=[0.0, 0.0],
    )


@block
class Sampling:
    """Sampling parameters (§2.1.2, eq. 2.1–2.6)."""

    spot_m: tuple[float, float] = spec("sampling spot [P_x, P_y] in the LRF", unit="m")
    arm_base_m: tuple[float, float] = spec(
        "robotic-arm base [R_Ax, R_Ay] (RARF origin) in the LRF", unit="m", default=[0.0, 0.0]
    )
    beta_deg: float = spec(
        "inclination β of the sampling force to the ground", unit="deg", ge=-180, le=180
    )
    force_bounds_N: tuple[float, float] = spec(
        "search interval [F_s1, F_s2] of eq. 2.18–2.19", unit="N", ge=0, default=[0.0, 1.0e4]
    )


@block
class Margins:
    """Stability margins (eq. 2.13–2.14)."""

    xy: float = spec("margin M_xy on the friction force (1 = 100 %)", ge=0)
    z: float = spec("margin M_z on the minimum vertical reaction (1 = 100 %)", ge=0)
    kz_N: float = spec("minimum vertical reaction K_z per footpad", unit="N", ge=0, default=0.0)


@block
class Axis:
    """One swept parameter: `num` values from `start` to `stop` (inclusive)."""

    key: str = spec("dotted scenario key, e.g. environment.slope_deg.1 (see SWEEPABLE_KEYS)")
    start: float = spec("first value, in the key's unit")
    stop: float = spec("last value, in the key's unit")
    num: int = spec("number of values", ge=1, le=10000)
    label: str = spec("axis/legend label (default: the key)", default="")


@block
class Workspace:
    """Annular-sector arm workspace around the arm base (figure 2.16); replaces sampling.spot_m."""

    radius_m: tuple[float, float] = spec("inner and outer radius of the sector", unit="m", gt=0)
    angle_deg: tuple[float, float] = spec("angular ends of the sector from +X", unit="deg")
    num_radius: int = spec("radii sampled", ge=1, le=1000, default=5)
    num_angle: int = spec("angles sampled", ge=1, le=1000, default=9)


@block
class DataPoint:
    """A measured force to overlay on the envelope (table 2.2 / 2.4)."""

    name: str = spec("label of the point")
    x: float = spec("value on the envelope's x axis, in the x key's unit")
    force_N: float | None = spec("total sampling-force magnitude F_s", unit="N", ge=0, default=None)
    normal_force_N: float | None = spec(
        "normal component F_s,o; plotted as F_s,n = F_s,o / sin β (§2.1.3)",
        unit="N",
        ge=0,
        default=None,
    )
    on_line: dict[str, float] = spec(
        "compare with the line of these sweep.lines values (default: with the envelope)", default={}
    )


@block
class Sweep:
    """Design-envelope sweep: x axis, further axes, optional workspace and data points."""

    x: Axis = spec("parameter on the envelope's x axis (e.g. the global slope)")
    lines: list[Axis] = spec("parameters giving one max-F_s line per combination", default=[])
    worst_over: list[Axis] = spec("parameters minimised inside each line", default=[])
    workspace: Workspace | None = spec("spot positions minimised inside each line", default=None)
    abs_x: bool = spec("plot |x| (figure 2.21 shows the slope in absolute value)", default=False)
    points: list[DataPoint] = spec("measured points to overlay", default=[])


@block
class MistralScenario:
    """A ``kind: mistral`` scenario: one design point, optionally with an envelope sweep."""

    kind: Literal["mistral"] = spec("scenario kind")
    name: str = spec("scenario name")
    description: str = spec("what the scenario reproduces", default="")
    reference: str = spec("dissertation section and tables reproduced", default="")
    lander: Lander = spec("lander parameters")
    environment: Environment = spec("environment parameters")
    sampling: Sampling = spec("sampling parameters")
    margins: Margins = spec("stability margins")
    sweep: Sweep | None = spec("envelope sweep (optional; absent: the design point only)", default=None)


SWEEPABLE_KEYS = {
    "lander.mass_kg": "mass_kg",
    "lander.body_side_m": "body_side_m",
    "lander.leg_projection_m": "leg_projection_m",
    "lander.footpad_diameter_m": "footpad_diameter_m",
    "lander.cg_m.0": "cg_x_m",
    "lander.cg_m.1": "cg_y_m",
    "lander.cg_m.2": "cg_z_m",
    "lander.footpad_mu": "footpad_mu",
    "environment.gravity_mps2": "gravity_mps2",
    "environment.slope_deg.0": "delta_g_deg",
    "environment.slope_deg.1": "gamma_g_deg",
    "environment.local_slope_deg.0": "delta_s_deg",
    "environment.local_slope_deg.1": "gamma_s_deg",
    "sampling.spot_m.0": "spot_x_m",
    "sampling.spot_m.1": "spot_y_m",
    "sampling.arm_base_m.0": "arm_base_x_m",
    "sampling.arm_base_m.1": "arm_base_y_m",
    "sampling.beta_deg": "beta_deg",
    "margins.xy": "margin_xy",
    "margins.z": "margin_z",
    "margins.kz_N": "kz_N",
}
"""Dotted scenario key -> MistralInputs field, for sweep axes."""

_POSITIVE = {"mass_kg", "body_side_m", "footpad_mu", "gravity_mps2"}


def load_scenario(raw: dict) -> MistralScenario:
    """Validate a raw ``kind: mistral`` mapping (schema and cross-field checks); InputError."""
    scenario = load(MistralScenario, raw)
    if scenario.sampling.force_bounds_N[0] >= scenario.sampling.force_bounds_N[1]:
        raise InputError("sampling.force_bounds_N", "need F_s1 < F_s2")
    if scenario.sweep is not None:
        sweep = scenario.sweep
        axes = [("sweep.x", sweep.x)]
        axes += [(f"sweep.lines.{i}", a) for i, a in enumerate(sweep.lines)]
        axes += [(f"sweep.worst_over.{i}", a) for i, a in enumerate(sweep.worst_over)]
        for path, axis in axes:
            _check_axis(path, axis)
        if (
            sweep.workspace is not None
            and sweep.workspace.radius_m[0] > sweep.workspace.radius_m[1]
        ):
            raise InputError(
                "sweep.workspace.radius_m", "inner radius must not exceed the outer one"
            )
        for i, point in enumerate(sweep.points):
            if (point.force_N is None) == (point.normal_force_N is None):
                raise InputError(f"sweep.points.{i}", "give exactly one of force_N, normal_force_N")
            line_keys = [a.key for a in sweep.lines]
            for key in point.on_line:
                if key not in line_keys:
                    raise InputError(
                        f"sweep.points.{i}.on_line.{key}",
                        f"not a sweep.lines key; allowed: {', '.join(line_keys) or 'none'}",
                    )
    check_spots(scenario, *spot_grid(scenario))
    return scenario


def _check_axis(path: str, axis: Axis) -> None:
    if axis.key not in SWEEPABLE_KEYS:
        raise InputError(
            f"{path}.key", f"{axis.key!r} cannot be swept; allowed: {', '.join(SWEEPABLE_KEYS)}"
        )
    if SWEEPABLE_KEYS[axis.key] in _POSITIVE and min(axis.start, axis.stop) <= 0:
        raise InputError(f"{path}.start", f"{axis.key} must stay > 0 over the sweep")
    if axis.key.startswith("margins") and min(axis.start, axis.stop) < 0:
        raise InputError(f"{path}.start", f"{axis.key} must stay >= 0 over the sweep")


def spot_grid(scenario: MistralScenario) -> tuple[np.ndarray, np.ndarray]:
    """Spot positions to analyse: the workspace sector if given, else sampling.spot_m, (k,) each."""
    workspace = scenario.sweep.workspace if scenario.sweep else None
    base_x, base_y = scenario.sampling.arm_base_m
    if workspace is None:
        return np.array([scenario.sampling.spot_m[0]]), np.array([scenario.sampling.spot_m[1]])
    radius = np.linspace(*workspace.radius_m, workspace.num_radius)
    angle = np.deg2rad(np.linspace(*workspace.angle_deg, workspace.num_angle))
    radius, angle = (a.ravel() for a in np.meshgrid(radius, angle, indexing="ij"))
    return base_x + radius * np.cos(angle), base_y + radius * np.sin(angle)


def check_spots(scenario: MistralScenario, spot_x_m: np.ndarray, spot_y_m: np.ndarray) -> None:
    """Refuse spots inside the body (radius where the legs start) or on the arm base."""
    lander = scenario.lander
    radius = float(
        body_radius_m(
            lander.legs, lander.body_side_m, lander.leg_projection_m, lander.footpad_diameter_m
        )
    )
    path = "sweep.workspace" if scenario.sweep and scenario.sweep.workspace else "sampling.spot_m"
    inside = np.hypot(spot_x_m, spot_y_m) <= radius
    if inside.any():
        i = int(np.argmax(inside))
        raise InputError(
            path,
            f"sampling spot ({spot_x_m[i]:.3g}, {spot_y_m[i]:.3g}) m lies inside the lander body "
            f"(radius {radius:.3g} m); move it outside",
        )
    base_x, base_y = scenario.sampling.arm_base_m
    if (np.hypot(spot_x_m - base_x, spot_y_m - base_y) == 0).any():
        raise InputError(
            path, "sampling spot coincides with the arm base; the arm plane is undefined"
        )


def to_inputs(scenario: MistralScenario) -> MistralInputs:
    """Scalar MistralInputs of the scenario's design point."""
    lander, env, sampling, margins = (
        scenario.lander,
        scenario.environment,
        scenario.sampling,
        scenario.margins,
    )
    values = {
        "mass_kg": lander.mass_kg,
        "gravity_mps2": env.gravity_mps2,
        "body_side_m": lander.body_side_m,
        "leg_projection_m": lander.leg_projection_m,
        "footpad_diameter_m": lander.footpad_diameter_m,
        "cg_x_m": lander.cg_m[0],
        "cg_y_m": lander.cg_m[1],
        "cg_z_m": lander.cg_m[2],
        "footpad_mu": lander.footpad_mu,
        "delta_g_deg": env.slope_deg[0],
        "gamma_g_deg": env.slope_deg[1],
        "delta_s_deg": env.local_slope_deg[0],
        "gamma_s_deg": env.local_slope_deg[1],
        "spot_x_m": sampling.spot_m[0],
        "spot_y_m": sampling.spot_m[1],
        "arm_base_x_m": sampling.arm_base_m[0],
        "arm_base_y_m": sampling.arm_base_m[1],
        "beta_deg": sampling.beta_deg,
        "margin_xy": margins.xy,
        "margin_z": margins.z,
        "kz_N": margins.kz_N,
        "force_min_N": sampling.force_bounds_N[0],
        "force_max_N": sampling.force_bounds_N[1],
    }
    return MistralInputs(legs=lander.legs, **{k: np.asarray(v, float) for k, v in values.items()})
