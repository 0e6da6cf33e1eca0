"""Schema of the ``sweep:`` block: base scenario, one-at-a-time sets, factorial axes, metrics.

Example (the DEM-parameter sensitivity analysis of §4.3.1.3, tables 4.6-4.7)::

    kind: sweep
    name: dem_parameter_sensitivity
    sweep:
      base: dual_rasp_free_flow_1g.yaml          # relative to this file, or the mapping inline
      one_at_a_time:
        - {code: AS, label: "Particle Young's modulus (E_p)",
           field: dem.materials.particle.youngs_modulus_Pa, values: [1.0e+8, 1.0e+9, 1.0e+10],
           np: 8}
        ...
      metrics:
        - name: velocity magnitude
          kind: velocity                # FOM_2a of eq. 4.24 (m/s); angle: FOM_2b, eq. 4.25
          statistics: {average: flow.speed_mps.mean, p25: flow.speed_mps.p25, ...}
"""

from __future__ import annotations

import ast
import math
import operator
from typing import Any, Literal

from dem.errors import InputError
from dem.schema import block, spec


@block
class Parameter:
    """One simulation set of a one-at-a-time sensitivity analysis (a row of tables 4.6/4.18).

    Either `field` is set to each value, or every key of `set` is set to its expression of the
    value ``x`` (for parameters that move several fields: the gap between the cutters sets both
    cutters' positions, ``"(6.5 + x / 2) / 1000"`` with x in mm). Expressions use numbers,
    ``x``, ``pi``, + - * / **, and sin, cos, tan, sqrt, radians, degrees.
    """

    code: str = spec("set code; points are named code + 1, 2, 3 (table 4.7: 'AS' -> AS1, AS2, AS3)")
    label: str = spec("parameter name in the result tables", default="")
    field: str | None = spec("dotted key path set to each value", default=None)
    set: dict[str, str] = spec("dotted key path -> expression of the value x", default={})
    values: list[Any] = spec("values tried (the trend line is fitted over them)")
    baseline: float | None = spec(
        "the value that is the base scenario itself (null: a value equal to the base's `field`)",
        default=None)
    np: int | None = spec(
        "published papers on measuring it directly (table 4.11) for FOM_3 (eq. 4.26); "
        "null: FOM_3 = 0 (tables 4.23-4.26)",
        default=None,
    )

    def __post_init__(self):
        if len(self.values) < 2:
            raise ValueError(f"{self.code}: give at least two values to fit a trend line")
        if (self.field is None) == (not self.set):
            raise ValueError(f"{self.code}: give exactly one of field, set")
        for key, expression in self.set.items():
            evaluate(expression, 1.0, f"set.{key}")  # refuses a bad expression at load


_FUNCTIONS = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "sqrt": math.sqrt,
              "radians": math.radians, "degrees": math.degrees}
_OPERATORS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
              ast.Div: operator.truediv, ast.Pow: operator.pow, ast.USub: operator.neg,
              ast.UAdd: operator.pos}


def evaluate(expression: str, x: Any, path: str = "set") -> Any:
    """Value of an arithmetic `expression` of ``x`` (``"x"`` alone returns `x` unchanged)."""
    if expression.strip() == "x":
        return x

    def value(node: ast.AST) -> float:
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return node.value
        if isinstance(node, ast.Name) and node.id in ("x", "pi"):
            return x if node.id == "x" else math.pi
        if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](value(node.left), value(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](value(node.operand))
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id in _FUNCTIONS and len(node.args) == 1 and not node.keywords):
            return _FUNCTIONS[node.func.id](value(node.args[0]))
        raise InputError(path, f"{expression!r}: only numbers, x, pi, + - * / ** and "
                               f"{', '.join(_FUNCTIONS)} are allowed")

    try:
        tree = ast.parse(expression, mode="eval")
    except SyntaxError:
        raise InputError(path, f"{expression!r} is not an arithmetic expression") from None
    try:
        return float(value(tree.body))
    except (TypeError, ZeroDivisionError, OverflowError, ValueError) as exc:
        raise InputError(path, f"{expression!r} with x = {x!r}: {exc}") from None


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
    runner: Literal["scenario", "scoop_chain"] = spec(
        "how a point runs: scenario (as `twin run`, figures from its results.json) or "
        "scoop_chain (a scoop sample chain as twin.studies.run_scoop_chain, the bed seeded by "
        "`seed`; figures: the loss, delivered, retained and collection shares that `twin "
        "regress` guards, e.g. total_loss_pct, loss_deposit_pct)", default="scenario")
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
