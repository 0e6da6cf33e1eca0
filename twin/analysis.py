"""The ``analysis:`` block of a ``kind: dem`` scenario: §4.3.1.2 flow metrics into results.json.

``analysis: {flow: {volume: {type: box, min_m: [...], max_m: [...]}, start_s: 0.5}}`` pools the
particles inside the control volume over every saved frame from `start_s` on and writes, for
the velocity magnitude and the elevation and azimuth dispersion angles
(:func:`dem.metrics.flow_metrics`), the count, mean, 25/50/75th percentiles and filling bands to
``results.json`` under ``flow`` (``flow.speed_mps.mean`` …), the figures the sensitivity sweeps
of §4.3.1.3-4.3.1.4 score.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dem.metrics import ControlVolume, flow_metrics, inside
from dem.schema import block, spec

Vec3 = tuple[float, float, float]


@block
class FlowAnalysis:
    """Flow metrics of §4.3.1.2 in a control volume."""

    volume: ControlVolume = spec("control volume (dem.metrics box or slab)")
    forward: Vec3 = spec("horizontal forward axis of the flow frame", default=(1.0, 0.0, 0.0))
    up: Vec3 = spec("vertical axis of the flow frame", default=(0.0, 0.0, 1.0))
    start_s: float = spec("pool the frames from this simulated time on", unit="s", default=0.0,
                          ge=0)
    shares: list[float] = spec("shares of the filling bands", default=[0.25, 0.5, 0.75])


@block
class AnalysisConfig:
    """The ``analysis:`` block (absent: no analysis)."""

    flow: FlowAnalysis | None = spec("flow metrics in a control volume", default=None)


def analyse(config: AnalysisConfig | None, run_dir: Path) -> dict:
    """Figures of the analysis for ``results.json`` from the run's ``particles.npz``."""
    if config is None or config.flow is None:
        return {}
    flow = config.flow
    with np.load(Path(run_dir) / "particles.npz") as data:
        keep = data["t_s"] >= flow.start_s
        position = data["position_m"][keep].reshape(-1, 3)
        velocity = data["velocity_mps"][keep].reshape(-1, 3)
    chosen = inside(position, flow.volume)
    metrics = flow_metrics(position[chosen], velocity[chosen], None, flow.forward, flow.up,
                           tuple(flow.shares))
    return {"flow": {name: {"count": s.count, "mean": s.mean, "p25": s.p25, "p50": s.p50,
                            "p75": s.p75, "bands": {str(k): list(v) for k, v in s.bands.items()}}
                     for name, s in metrics.items()},
            "flow_frames": int(keep.sum())}
