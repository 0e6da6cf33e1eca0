"""Schema of a scenario's ``dem:`` block (materials, pairs, particles, walls, time step, output)."""

from __future__ import annotations

from typing import Any, Literal

from dem.beds import BedConfig
from dem.effects import EffectsConfig
from dem.freeze import FreezeConfig
from dem.schema import block, spec

Vec3 = tuple[float, float, float]


@block
class MaterialConfig:
    """Elastic and inertial properties of one material (table 4.2)."""

    youngs_modulus_Pa: float = spec("Young's modulus E", unit="Pa", gt=0)
    poisson_ratio: float = spec("Poisson's ratio ν", gt=-1, lt=0.5)
    density_kgm3: float = spec("density ρ (walls: unused but required)", unit="kg/m^3", gt=0)


@block
class PairConfig:
    """Contact parameters of one unordered material pair (table 4.2, eq. 4.9, 4.11, 4.16)."""

    materials: tuple[str, str] = spec("the two material names (order irrelevant)")
    restitution: float = spec("coefficient of restitution e", gt=0, le=1)
    static_friction: float = spec("coefficient of static friction μs", ge=0)
    rolling_friction: float = spec("coefficient of rolling friction μr", ge=0)


@block
class ExplicitParticle:
    """One sphere with its initial state."""

    material: str = spec("material name")
    radius_m: float = spec("radius", unit="m", gt=0)
    position_m: Vec3 = spec("centre", unit="m")
    velocity_mps: Vec3 = spec("velocity", unit="m/s", default=(0.0, 0.0, 0.0))
    angular_velocity_radps: Vec3 = spec("angular velocity", unit="rad/s", default=(0.0, 0.0, 0.0))


@block
class ParticlesConfig:
    """Exactly one source of particles: an explicit list, a generated bed, or a file."""

    explicit: list[ExplicitParticle] | None = spec("spheres listed one by one", default=None)
    bed: BedConfig | None = spec("a seeded, settled bed (dem.beds)", default=None)
    file: str | None = spec("npz with position_m[N,3], radius_m[N], material[N] (names) and "
                            "optionally velocity_mps, angular_velocity_radps", default=None)


@block
class PlaneWallConfig:
    """An infinite plane; particles live on the side its normal points to."""

    type: Literal["plane"] = spec("wall type")
    point_m: Vec3 = spec("a point on the plane", unit="m")
    normal: Vec3 = spec("normal towards the particles (normalised on load)")
    material: str = spec("material name")
    name: str = spec("optional name", default="")


@block
class MeshWallConfig:
    """A rigid triangle mesh (STL/OBJ file or a ``dem.geometry`` generator) with a pose."""

    type: Literal["mesh"] = spec("wall type")
    name: str = spec("mesh name (for set_mesh_motion / mesh_wrench)")
    material: str = spec("material name")
    file: str | None = spec("STL/OBJ file read with trimesh", default=None)
    scale_to_m: float = spec("file units to metres (1e-3 for mm)", default=1.0, gt=0)
    generator: str | None = spec("name of a dem.geometry function", default=None)
    params: dict[str, Any] = spec("keyword arguments of the generator", default={})
    position_m: Vec3 = spec("mesh frame origin", unit="m", default=(0.0, 0.0, 0.0))
    quaternion_wxyz: tuple[float, float, float, float] = spec(
        "mesh frame orientation", default=(1.0, 0.0, 0.0, 0.0))
    linear_velocity_mps: Vec3 = spec("velocity of the frame origin", unit="m/s",
                                     default=(0.0, 0.0, 0.0))
    angular_velocity_radps: Vec3 = spec("angular velocity", unit="rad/s", default=(0.0, 0.0, 0.0))


@block
class BoxConfig:
    """An axis-aligned box."""

    min_m: Vec3 = spec("lower corner", unit="m")
    max_m: Vec3 = spec("upper corner", unit="m")


@block
class OutputConfig:
    """The scenario's ``output:`` block."""

    interval_s: float | None = spec("time between saved frames (null: start and end only)",
                                    unit="s", default=None, gt=0)


@block
class DemConfig:
    """The ``dem:`` block of a scenario."""

    gravity_mps2: Vec3 = spec("gravitational acceleration", unit="m/s^2", default=(0.0, 0.0, -9.81))
    dt_s: float | Literal["auto"] = spec(
        "time step, or auto = dt_factor times the Rayleigh step (eq. 4.21)", unit="s",
        default="auto", gt=0)
    dt_factor: float = spec("fraction of the Rayleigh step used by dt_s: auto", default=0.2,
                            ge=0.2, le=0.4)
    duration_s: float = spec("simulated time of a run", unit="s", default=0.0, ge=0)
    restitution_mode: Literal["exact", "tsuji"] = spec(
        "exact: damping calibrated so the impact realises e; tsuji: eq. 4.9 as LIGGGHTS",
        default="exact")
    materials: dict[str, MaterialConfig] = spec("materials by name")
    pairs: list[PairConfig] = spec("contact parameters per material pair", default=[])
    particles: ParticlesConfig = spec("the particles")
    walls: list[PlaneWallConfig | MeshWallConfig] = spec("plane and mesh walls", default=[])
    domain: BoxConfig | None = spec("particles leaving it become out_of_domain (null: no limit)",
                                    default=None)
    regions: dict[str, BoxConfig] = spec("named boxes for the in_region status", default={})
    blowup_overlap_ratio: float = spec(
        "stop when an overlap exceeds this fraction of the smaller radius (0.25 is above the "
        "Hertz overlap of a 1 mm, 0.1 GPa grain hitting a wall at 10 m/s, 0.18)",
        default=0.25, gt=0, le=1)
    initial_overlap_ratio: float = spec(
        "largest overlap at the start, as a fraction of the smaller radius", default=0.02, ge=0,
        le=1)
    skin_ratio: float = spec("Verlet skin as a fraction of the largest radius", default=0.3,
                             gt=0, le=2)
    effects: EffectsConfig = spec("extra force terms, all off by default (dem.effects)",
                                  default=EffectsConfig())
    freeze: FreezeConfig = spec("resting grains as fixed obstacles, off by default (dem.freeze)",
                                default=FreezeConfig())
