"""Schema of the ``sweep:`` block: base scenario, one-at-a-time sets, factorial axes, figures of merit.

Example (the DEM-parameter sensitivity analysis of §4.3.1.3, tables 4.6-4.7)::

    kind: sweep
    name: dem_parameter_sensitivity
    sweep:
      base: dual_rasp_free_flow_1g.yaml          # relative to this file, or the mapping inline
      one_at_a_time:
        - {code: AS, label: "Particle Young's modulus (E_p)", field: dem.materials.particle.youngs_modulus_Pa,
           values: [1.0e+8, 1.0e+9, 1.0e+10], np: 8}
        ...
      metrics:
        - name: velocity magnitude
          kind: velocity                          # FOM_2a of eq. 4.24 (m/s); angle: FOM_2b, eq. 4.25
          statistics: {average: flow.speed_mps.mean, p25: flow.speed_mps.p25, ...}
"""

from __future__ import annotations

from typing import Any, Literal

from dem.schema import block, spec


@block
class Parameter:
    """One simulation set of a one-at-a-time sensitivity analysis (a row of tables 4.6/4.18)."""

    code: str = spec("set code; points are named code + 1, 2, 3 (table 4.7: 'AS' -> AS1, AS2, AS3)")
    label: str = spec("parameter name in the result tables", default="")
    field: str = spec("dotted key path of the varied field in the base scenario")
    values: list[Any] = spec("values tried; one equal to the base value is the baseline run")
    np: int | None = spec(
        "published papers on measuring it directly (table 4.11) for FOM_3 (eq. 4.26); "
        "null: FOM_3 = 0 (tables 4.23-4.26)",
        default=None,
    )

    def __post_init__(self):
        if len(self.values) < 2:
            raise ValueError(f"{self.code}: give at least two values to fit a trend line")


@block
class Factor:
    """One axis of a full-factorial sweep."""

    field: str = spec("dotted key path of the varied field")
    values: list[Any] = spec("values of the axis")


@block
class Metric:
    """An analysis metric read from every point's ``results.json``."""

    name: str = spec("metric name in the tables (e.g. 'velocity magnitude')")
    kind: Literal["velocity", "angle", "other"] = spec(
        "FOM_2 form: velocity (eq. 4.24, m/s), angle (eq. 4.25, deg), other (FOM_2 = 0)"
    )
    statistics: dict[str, str] = spec(
        "statistic label -> dotted key path in results.json (e.g. average: flow.speed_mps.mean)"
    )


@block
class Scoring:
    """Figure-of-merit weights of eq. 4.27."""

    weights: tuple[float, float, float] = spec(
        "W_1, W_2, W_3 of eq. 4.27 (the dissertation uses 1, 1, 1 also where FOM_3 is absent)",
        default=(1.0, 1.0, 1.0),
    )
    global_statistic: str = spec(
        "statistic whose score forms the global table (4.15, 4.26)", default="average"
    )


@block
class SweepConfig:
    """A sweep over fields of one base scenario, run point by point on Dask."""

    base: dict[str, Any] = spec("base scenario: a file relative to this one, or the mapping inline")
    one_at_a_time: list[Parameter] = spec("sensitivity sets varied one at a time", default=[])
    factorial: list[Factor] = spec("axes of a full-factorial sweep (every combination)", default=[])
    metrics: list[Metric] = spec("figures read from each point's results.json", default=[])
    scoring: Scoring = spec("figure-of-merit weights", default=None)
    seed: int = spec("seed of every point", default=0)
    retries: int = spec("retries of a failed point", default=1, ge=0)
    workers: int = spec("workers of the embedded local Dask cluster", default=2, ge=1)
    point_scale: float | None = spec(
        "--scale applied to every point (null: full size)", default=None, gt=0, le=1
    )

    def __post_init__(self):
        if not self.one_at_a_time and not self.factorial:
            raise ValueError("give one_at_a_time sets and/or factorial axes")
        codes = [p.code for p in self.one_at_a_time]
        if len(set(codes)) != len(codes):
            raise ValueError(f"one_at_a_time codes must be unique, got {codes}")
        if self.scoring is None:
            object.__setattr__(self, "scoring", Scoring())
