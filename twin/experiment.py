"""The ``experiment:`` block of a ``kind: dem`` scenario: the virtual measurements of §4.3.1.5.

* ``type: drop_test`` (eq. 4.30, ``e = v'/v``): the scenario's DEM run is an ordinary one (a
  sphere falling onto a plane wall); afterwards the vertical speed before and after the first
  bounce is read from its ``particles.npz`` with :func:`dem.experiments.rebound_restitution`,
  the way the high-speed camera of figure 4.26 sees it, and compared with the input e.
* ``type: inclined_plane`` (eq. 4.28, ``μs = tan θ``): the sphere, materials and particle-plate
  pair of the ``dem:`` block are handed to :func:`dem.experiments.inclined_plane_test`, which
  tilts gravity and bisects the angle of incipient sliding; the ``dem:`` run itself is one trial
  at the block's own gravity (a plate at rest).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from dem.errors import InputError
from dem.schema import block, spec


@block
class DropTest:
    """Read the realised COR of the first bounce of particle 0 on a plane (eq. 4.30)."""

    type: Literal["drop_test"] = spec("experiment kind")
    plane_z_m: float = spec("height of the horizontal plate", unit="m", default=0.0)


@block
class InclinedPlane:
    """Bisect the plate angle of incipient sliding of particle 0 (eq. 4.28)."""

    type: Literal["inclined_plane"] = spec("experiment kind")
    max_angle_deg: float = spec("steepest plate tried", unit="deg", default=45.0, gt=0, lt=90)
    tolerance_deg: float = spec("width of the final angle bracket", unit="deg", default=0.02,
                                gt=0)
    settle_s: float = spec("contact transient before watching", unit="s", default=0.005, gt=0)
    hold_s: float = spec("time watched for sliding", unit="s", default=0.02, gt=0)
    slide_threshold_m: float = spec("travel that counts as sliding", unit="m", default=1e-8,
                                    gt=0)


Experiment = DropTest | InclinedPlane
"""The ``experiment:`` block: one of the measurements, told apart by ``type``."""


def _particle_pair(dem) -> tuple[str, float, object]:
    """(particle material, radius, particle-plate pair) of the block's particle 0 and wall 0."""
    if not dem.particles.explicit or not dem.walls:
        raise InputError("experiment", "needs an explicit particle and a plane wall")
    particle = dem.particles.explicit[0]
    wall = dem.walls[0].material
    for pair in dem.pairs:
        if sorted(pair.materials) == sorted((particle.material, wall)):
            return particle.material, particle.radius_m, pair
    raise InputError("dem.pairs", f"no pair for {particle.material} and {wall}")


def measure(test: DropTest | InclinedPlane, dem, run_dir: Path) -> dict:
    """Figures of the experiment for ``results.json``."""
    from dem import experiments

    material, radius_m, pair = _particle_pair(dem)
    if isinstance(test, DropTest):
        with np.load(Path(run_dir) / "particles.npz") as data:
            z = data["position_m"][:, 0, 2]
            vz = data["velocity_mps"][:, 0, 2]
        try:
            e, v_in, v_out = experiments.rebound_restitution(z, vz, radius_m, test.plane_z_m)
        except ValueError as exc:
            raise InputError("experiment", f"drop test: {exc}; lengthen dem.duration_s "
                             "or shorten output.interval_s") from None
        return {"experiment": "drop_test", "restitution_input": pair.restitution,
                "restitution_realised": e, "speed_in_mps": v_in, "speed_out_mps": v_out,
                "restitution_error_rel": e / pair.restitution - 1.0}
    materials = {k: {"youngs_modulus_Pa": m.youngs_modulus_Pa, "poisson_ratio": m.poisson_ratio,
                     "density_kgm3": m.density_kgm3} for k, m in dem.materials.items()}
    if dem.walls[0].material != "al6061":
        raise InputError("dem.walls.0.material", "the inclined plate of dem.experiments is al6061")
    result = experiments.inclined_plane_test(
        pair.static_friction, material, max_angle_deg=test.max_angle_deg,
        tolerance_deg=test.tolerance_deg, radius_m=radius_m, settle_s=test.settle_s,
        hold_s=test.hold_s, slide_threshold_m=test.slide_threshold_m, materials=materials,
        restitution=pair.restitution)
    return {"experiment": "inclined_plane", "static_friction_input": pair.static_friction,
            "static_friction_measured": result.static_friction,
            "static_friction_resolution": result.resolution,
            "angle_deg": [result.angle_lo_deg, result.angle_hi_deg], "trials": result.trials}
