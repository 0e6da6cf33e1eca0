"""Particle state as a struct of arrays (SI units), shared by the kernels and the orchestrator."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from dem.status import IN_FLIGHT


@dataclass
class ParticleState:
    """Arrays of n spheres; the kernels update them in place.

    Attributes:
        position_m: [n, 3] centres, m.
        velocity_mps: [n, 3] velocities, m/s.
        angular_velocity_radps: [n, 3] angular velocities, rad/s.
        radius_m: [n] radii, m.
        mass_kg: [n] masses ρ 4/3 π R³, kg.
        inertia_kgm2: [n] moments of inertia 2/5 m R² (solid sphere), kg m².
        material_id: [n] int32 row in the material table.
        status: [n] int8 code of ``dem.status``.
        region_id: [n] int32 index of the region the particle is in, -1 if none.
        contact_count: [n] int32 contacts (particles and planes) in the last force evaluation.
        force_N: [n, 3] total force of the last evaluation, N.
        torque_Nm: [n, 3] total torque about the centre of the last evaluation, N m.
    """

    position_m: np.ndarray
    velocity_mps: np.ndarray
    angular_velocity_radps: np.ndarray
    radius_m: np.ndarray
    mass_kg: np.ndarray
    inertia_kgm2: np.ndarray
    material_id: np.ndarray
    status: np.ndarray
    region_id: np.ndarray
    contact_count: np.ndarray
    force_N: np.ndarray
    torque_Nm: np.ndarray

    @property
    def n(self) -> int:
        """Number of particles."""
        return len(self.radius_m)

    @classmethod
    def create(cls, position_m, radius_m, material_id, density_kgm3, velocity_mps=None,
               angular_velocity_radps=None) -> "ParticleState":
        """State of spheres at rest unless velocities are given.

        Args:
            position_m: [n, 3] m.  radius_m: [n] m.  material_id: [n] int.
            density_kgm3: [M] density per material, kg/m³.
            velocity_mps, angular_velocity_radps: [n, 3] or None (zeros).
        """
        position = np.array(position_m, dtype=np.float64).reshape(-1, 3)
        n = len(position)
        radius = np.array(radius_m, dtype=np.float64).reshape(n)
        material = np.array(material_id, dtype=np.int32).reshape(n)
        mass = np.asarray(density_kgm3, dtype=np.float64)[material] * 4.0 / 3.0 * math.pi * radius**3

        def vec(value):
            return np.zeros((n, 3)) if value is None else np.array(value, np.float64).reshape(n, 3)

        return cls(position, vec(velocity_mps), vec(angular_velocity_radps), radius, mass,
                   0.4 * mass * radius**2, material, np.full(n, IN_FLIGHT, np.int8),
                   np.full(n, -1, np.int32), np.zeros(n, np.int32), np.zeros((n, 3)),
                   np.zeros((n, 3)))

    def arrays(self) -> dict[str, np.ndarray]:
        """All arrays by field name (views)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}
