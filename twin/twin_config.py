"""Schema of ``kind: twin`` scenarios: the model, motion phases, effects, coupling and volumes."""

from __future__ import annotations

from typing import Any

from dem.config import DemConfig
from dem.schema import block, spec
from twin.coupling import CoupledBody, CouplingConfig
from twin.disturbances import DisturbanceConfig
from twin.lander_check import LanderCheckConfig
from twin.motions import Phase

Vec3 = tuple[float, float, float]


@block
class ModelConfig:
    """Which MuJoCo model runs: a ``twin.model_builders`` function or an MJCF file."""

    builder: str | None = spec("name of a twin.model_builders function", default=None)
    params: dict[str, Any] = spec("keyword arguments of the builder", default={})
    file: str | None = spec("MJCF file (instead of a builder)", default=None)
    keyframe: str | None = spec(
        "keyframe giving the initial pose (null, or the default 'home' when absent: qpos0)",
        default="home")


@block
class CoupledMesh(CoupledBody):
    """A particle-touching body: its MuJoCo body and the dem.geometry mesh the DEM collides with."""

    part: str | None = spec("dem.geometry part building the mesh (null: the dem block defines "
                            "the mesh)", default=None)
    params: dict[str, Any] = spec("keyword arguments of the part", default={})
    material: str = spec("DEM material of the mesh", default="al6061")


@block
class CarriedVolume:
    """A box fixed in a coupled mesh's frame (cup interior, scoop bowl) whose mass is counted."""

    mesh: str = spec("coupled mesh whose frame carries the box")
    min_m: Vec3 = spec("lower corner in the mesh frame", unit="m")
    max_m: Vec3 = spec("upper corner in the mesh frame", unit="m")


@block
class EffectsConfig:
    """Switchable effects of the twin (each with its own parameters)."""

    disturbances: DisturbanceConfig = spec("gravity-scaled arm vibrations (§4.4.1)",
                                           default=DisturbanceConfig())


@block
class TwinCouplingConfig(CouplingConfig):
    """Coupling settings; each coupled body also names the mesh it carries."""

    bodies: list[CoupledMesh] = spec("particle-touching bodies and their meshes", default=[])


@block
class TwinConfig:
    """The ``twin:`` block of a ``kind: twin`` scenario."""

    model: ModelConfig = spec("the MuJoCo model")
    motions: list[Phase] = spec("prescribed motion phases in order (twin.motions)", default=[])
    hold_joints: list[str] = spec("joints servoed to hold their initial pose", default=[])
    effects: EffectsConfig = spec("switchable effects", default=EffectsConfig())
    coupling: TwinCouplingConfig = spec("MuJoCo-DEM coupling", default=TwinCouplingConfig())
    gravity_mps2: Vec3 | None = spec(
        "gravity of MuJoCo (null: the dem block's, else the model's); must equal the dem block's",
        unit="m/s^2", default=None)
    duration_s: float | None = spec("simulated time (null: end of the last motion phase)",
                                    unit="s", default=None, ge=0)
    volumes: dict[str, CarriedVolume] = spec("counted volumes carried by meshes", default={})
    collection_volume: str | None = spec("the volume whose final mass is the collected sample",
                                         default=None)
    particle_frames: int = spec("particle snapshots saved evenly in particles.npz (0: none)",
                                default=50, ge=0)
    lander_check: LanderCheckConfig = spec("MISTRAL checks of the lander's footpad reactions "
                                           "(twin.lander_check)", default=LanderCheckConfig())


TWIN_BLOCKS = {
    "twin": (TwinConfig, True),
    "dem": (DemConfig, False),
}
"""Blocks of ``kind: twin`` scenarios for ``twin.scenario`` (key -> (class, required))."""
