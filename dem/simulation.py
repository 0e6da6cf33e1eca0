"""The DEM simulation: builds the state from a ``dem:`` block, steps it, checkpoints and restores it.

Usage::

    sim = Simulation.from_dict(raw_dem_block, seed=0)   # InputError on bad input
    sim.step(1000)                                      # BlowUpError if the run turns unphysical
    sim.state.position_m, sim.state.status

Without extra force terms, ``step(n)`` runs all n steps in one compiled call (leaving it only to
rebuild the neighbour list), mesh walls included (one ``dem.mesh_contact.MeshSet`` of all of them);
with terms (``add_force_term``) each step returns to Python between the contact forces and the
second half kick so that the terms can add theirs. Both paths call the same kernels, and the forces
do not depend on when the neighbour list was rebuilt, so ``checkpoint``/``restore`` continue a run
bit for bit.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Protocol

import numba
import numpy as np

from dem import effects, materials, stepper
from dem.config import DemConfig, MeshWallConfig, PlaneWallConfig
from dem.errors import BlowUpError, InputError
from dem.forces import particle_forces
from dem.freeze import Freezer
from dem.integrate import first_blowup, kick_drift, kick_status
from dem.neighbours import NeighbourList
from dem.schema import load
from dem.state import ParticleState
from dem.status import OUT_OF_DOMAIN

PARALLEL_MIN_PARTICLES = 4096
"""Below this many particles the kernels run on one thread: waking threads for a few particles
costs more than it saves (8 ms instead of 17 µs per step for 2 particles on a busy machine)."""

_STATE_KEYS = ("position_m", "velocity_mps", "angular_velocity_radps", "force_N", "torque_Nm",
               "status", "region_id", "contact_count")


class ForceTerm(Protocol):
    """An extra per-particle force (``dem.effects``).  ``bind(sim)``, if defined, is called once
    by ``add_force_term``; ``add_forces`` adds to row i of the accumulators only.

    Pair terms use ``sim.neighbours`` (a *half* list, :mod:`dem.neighbours`): the partners of
    particle i are row i (j > i) and, through the reverse index, the rows ``reverse_slot[k] //
    capacity`` for k in ``reverse_start[i]:reverse_start[i + 1]`` (j < i).  Velocities are at
    the half step when ``add_forces`` runs.
    """

    def add_forces(self, state: ParticleState, force_N: np.ndarray,
                   torque_Nm: np.ndarray) -> None: ...


class Simulation:
    """Soft-sphere DEM of Hertz–Mindlin spheres with EPSD2 rolling resistance (§4.3.1.1).

    Attributes:
        config: the validated ``DemConfig``.
        tables: the ``dem.materials.ContactTables``.
        state: the ``dem.state.ParticleState`` (arrays updated in place).
        dt_s: time step, s.  critical_dt_s: Rayleigh step of eq. 4.21, s.
        dt_note: how dt_s was chosen (for results and logs).
        material_names: material name per id.  mesh_names: mesh walls by name.
        time_s, step_count: simulated time (step_count * dt_s) and steps done.
    """

    def __init__(self, config: DemConfig, seed: int = 0, path: str = "dem"):
        self.config = config
        self.seed = int(seed)
        self.tables = materials.build_tables(
            {k: (m.youngs_modulus_Pa, m.poisson_ratio, m.density_kgm3)
             for k, m in config.materials.items()},
            [(p.materials[0], p.materials[1], p.restitution, p.static_friction,
              p.rolling_friction) for p in config.pairs],
            config.restitution_mode, path)
        self.material_names = self.tables.names
        self._init_particles(config, path)
        self._init_walls(config, path)
        self._init_time_step(config, path)
        self._init_boxes(config)
        n = self.state.n
        self.active = self.state.status != OUT_OF_DOMAIN
        self.frozen = np.zeros(n, bool)
        self.freezer = Freezer(config.freeze, self.dt_s) if config.freeze.enabled else None
        self._path = path
        self._awake_meshes_checked = False  # at the first step (check_awake_meshes)
        self.overlap_ratio = np.zeros(n)
        self.max_radius_m = float(self.state.radius_m.max())
        self.neighbours = NeighbourList(n, config.skin_ratio * self.max_radius_m, self.max_radius_m,
                                        dt_s=self.dt_s)
        self._build_neighbours()
        self._pack_meshes()
        self.terms: list[ForceTerm] = []
        effects.attach(self, config.effects)
        self.step_count = 0
        self._evaluate_forces(0.0)
        self._check_initial_overlaps(path)

    @classmethod
    def from_dict(cls, raw: dict, seed: int = 0, path: str = "dem") -> "Simulation":
        """Validate the plain ``dem:`` mapping (InputError naming the key) and build."""
        return cls(load(DemConfig, raw, path), seed=seed, path=path)

    # ----------------------------------------------------------------------------- building

    def _init_particles(self, config: DemConfig, path: str) -> None:
        source = config.particles
        here = f"{path}.particles"
        given = [k for k in ("explicit", "bed", "file") if getattr(source, k) is not None]
        if len(given) != 1:
            raise InputError(here, f"give exactly one of explicit, bed, file (got "
                                   f"{', '.join(given) or 'none'})")
        velocity = angular = None
        if source.explicit is not None:
            if not source.explicit:
                raise InputError(f"{here}.explicit", "empty list; give at least one particle")
            items = source.explicit
            position = np.array([p.position_m for p in items], dtype=np.float64)
            radius = np.array([p.radius_m for p in items], dtype=np.float64)
            names = [p.material for p in items]
            velocity = np.array([p.velocity_mps for p in items], dtype=np.float64)
            angular = np.array([p.angular_velocity_radps for p in items], dtype=np.float64)
            name_paths = [f"{here}.explicit.{k}.material" for k in range(len(items))]
        else:
            if source.bed is not None:
                from dem import beds  # lazy: the bed generator itself runs a Simulation

                data = beds.make_bed(source.bed, config, path=f"{here}.bed")  # its own seed
                key = f"{here}.bed"
            else:
                data = _read_particle_file(source.file, f"{here}.file")
                key = f"{here}.file"
            position = np.asarray(data["position_m"], dtype=np.float64).reshape(-1, 3)
            radius = np.asarray(data["radius_m"], dtype=np.float64).reshape(-1)
            names = [str(m) for m in np.broadcast_to(data["material"], radius.shape)]
            velocity = data.get("velocity_mps")
            angular = data.get("angular_velocity_radps")
            name_paths = [f"{key}.material"] * len(radius)
            for field, value in (("position_m", position), ("radius_m", radius)):
                if not np.all(np.isfinite(value)):
                    bad = int(np.argwhere(~np.isfinite(value))[0][0])
                    raise InputError(f"{key}.{field}", f"particle {bad} is not finite: "
                                                       f"{value[bad]!r}")
            if np.any(radius <= 0):
                bad = int(np.argmax(radius <= 0))
                raise InputError(f"{key}.radius_m", f"particle {bad} has radius {radius[bad]!r}; "
                                                    "must be > 0")
        material_id = np.array([self.tables.index(nm, p) for nm, p in zip(names, name_paths)],
                               dtype=np.int32)
        self.state = ParticleState.create(position, radius, material_id,
                                          self.tables.density_kgm3, velocity, angular)

    def _init_walls(self, config: DemConfig, path: str) -> None:
        points, normals, plane_mats, self.meshes = [], [], [], {}
        for k, wall in enumerate(config.walls):
            here = f"{path}.walls.{k}"
            mat = self.tables.index(wall.material, f"{here}.material")
            if isinstance(wall, PlaneWallConfig):
                normal = np.asarray(wall.normal, dtype=np.float64)
                length = float(np.linalg.norm(normal))
                if not length > 0:
                    raise InputError(f"{here}.normal", f"{list(wall.normal)} has zero length")
                points.append(wall.point_m)
                normals.append(normal / length)
                plane_mats.append(mat)
            else:
                self._add_mesh_from_config(wall, mat, here)
        self.plane_point_m = np.array(points, dtype=np.float64).reshape(-1, 3)
        self.plane_normal = np.array(normals, dtype=np.float64).reshape(-1, 3)
        self.plane_material = np.array(plane_mats, dtype=np.int32)
        n, p = self.state.n, len(plane_mats)
        if p > 63:
            raise InputError(f"{path}.walls", f"{p} planes; at most 63 are supported")
        self.plane_shear = np.zeros((n, p, 3))
        self.plane_roll = np.zeros((n, p, 3))
        self.plane_mask = np.zeros(n, np.int64)
        particle_mats, counts = np.unique(self.state.material_id, return_counts=True)
        wall_mats = sorted(set(plane_mats) | {m.material_id for m in self.meshes.values()})
        # pairs that can touch: two particles (a lone particle of a material never meets its
        # own kind) and particle-wall
        needed = [(int(a), int(b)) for a, ca in zip(particle_mats, counts)
                  for b in particle_mats if a != b or ca > 1]
        needed += [(int(a), int(b)) for a in particle_mats for b in wall_mats]
        self.tables.require_pairs(needed, f"{path}.pairs")

    def _add_mesh_from_config(self, wall: MeshWallConfig, material_id: int, here: str) -> None:
        if (wall.file is None) == (wall.generator is None):
            raise InputError(here, "give exactly one of file, generator")
        if wall.file is not None:
            from dem.mesh_contact import MeshWall

            mesh = MeshWall.from_file(wall.name, wall.file, material_id,
                                      float(self.state.radius_m.max()), wall.scale_to_m)
            self._register_mesh(mesh, here)
            self._pack_meshes()
        else:
            from dem import geometry

            if wall.generator not in geometry.PARTS:
                raise InputError(f"{here}.generator", f"{wall.generator!r} is not a part of "
                                 f"dem.geometry; known: {', '.join(geometry.PARTS)}")
            trimesh_mesh = geometry.build(wall.generator, wall.params, f"{here}.params")
            self.add_mesh(wall.name, trimesh_mesh.vertices, trimesh_mesh.faces,
                          self.material_names[material_id], path=here)
        self.set_mesh_motion(wall.name, wall.position_m, wall.quaternion_wxyz,
                             wall.linear_velocity_mps, wall.angular_velocity_radps)

    def _register_mesh(self, mesh: Any, here: str) -> None:
        if mesh.name in self.meshes:
            raise InputError(f"{here}.name", f"mesh name {mesh.name!r} is used twice")
        self.meshes[mesh.name] = mesh

    def _pack_meshes(self) -> None:
        """(Re)pack all mesh walls into one MeshSet, keeping the motion of those already set."""
        from dem.mesh_contact import MeshSet

        old = getattr(self, "mesh_set", None)
        kept = {} if old is None else {
            name: [a[k].copy() for a in old.motion] for k, name in enumerate(old.names)}
        self.mesh_set = MeshSet(list(self.meshes.values()))
        self.mesh_set.ensure_particles(self.state.n, float(self.state.radius_m.max()))
        for name, (position, quaternion, _, linear, angular) in kept.items():
            self.mesh_set.set_motion(name, position, quaternion, linear, angular)

    def _init_time_step(self, config: DemConfig, path: str) -> None:
        self.critical_dt_s = materials.critical_time_step(self.tables, self.state.radius_m,
                                                          self.state.material_id)
        if config.dt_s == "auto":
            self.dt_s = config.dt_factor * self.critical_dt_s
            self.dt_note = (f"auto: {config.dt_factor:g} x Rayleigh step "
                            f"{self.critical_dt_s:.4g} s (eq. 4.21) = {self.dt_s:.4g} s")
        else:
            self.dt_s = float(config.dt_s)
            if self.dt_s > self.critical_dt_s:
                raise InputError(f"{path}.dt_s", f"{self.dt_s:.4g} s exceeds the Rayleigh critical "
                                                 f"step {self.critical_dt_s:.4g} s (eq. 4.21); use "
                                                 f"at most 0.4 x that, or auto")
            self.dt_note = (f"given: {self.dt_s:.4g} s = {self.dt_s / self.critical_dt_s:.3g} x "
                            f"Rayleigh step {self.critical_dt_s:.4g} s")

    def _init_boxes(self, config: DemConfig) -> None:
        if config.domain is None:
            self.domain_m = np.array([-np.inf, np.inf] * 3)
        else:
            self.domain_m = _box(config.domain)
        self.region_names = tuple(config.regions)
        self.region_m = np.array([_box(b) for b in config.regions.values()],
                                 dtype=np.float64).reshape(-1, 6)
        outside = ~_inside(self.state.position_m, self.domain_m)
        self.state.status[outside] = OUT_OF_DOMAIN

    def _check_initial_overlaps(self, path: str) -> None:
        limit = self.config.initial_overlap_ratio
        if np.any(self.overlap_ratio > limit):
            i = int(np.argmax(self.overlap_ratio))
            raise InputError(f"{path}.particles", f"particle {i} at {self.state.position_m[i]} m "
                             f"overlaps a wall or another particle by {self.overlap_ratio[i]:.3g} of "
                             f"the smaller radius at the start; allowed: {limit:g} "
                             f"(initial_overlap_ratio)")

    # ----------------------------------------------------------------------------- public API

    @property
    def n_particles(self) -> int:
        """Number of particles (never changes)."""
        return self.state.n

    @property
    def time_s(self) -> float:
        """Simulated time, s."""
        return self.step_count * self.dt_s

    @property
    def mesh_names(self) -> tuple[str, ...]:
        """Names of the mesh walls."""
        return tuple(self.meshes)

    def add_mesh(self, name: str, vertices_m, faces, material: str, path: str = "add_mesh") -> None:
        """Add a rigid triangle-mesh wall (vertices in its own frame) of a named material."""
        from dem.mesh_contact import MeshWall

        mat = self.tables.index(material, f"{path}.material")
        self.tables.require_pairs([(int(a), mat) for a in np.unique(self.state.material_id)],
                                  f"{path}.material")
        mesh = MeshWall(name, vertices_m, faces, mat, float(self.state.radius_m.max()))
        self._register_mesh(mesh, path)
        self._pack_meshes()

    def set_mesh_motion(self, name: str, position_m, quaternion_wxyz, linear_velocity_mps,
                        angular_velocity_radps) -> None:
        """Pose and twist of mesh `name`; it moves with that twist until the next call."""
        self._mesh(name)
        self.mesh_set.set_motion(name, position_m, quaternion_wxyz, linear_velocity_mps,
                                 angular_velocity_radps)

    def mesh_wrench(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(force_N[3], torque_Nm[3]) of the particles on mesh `name`, world frame, torque about
        the mesh frame origin, averaged over the steps of the last ``step`` call."""
        self._mesh(name)
        return self.mesh_set.mean_wrench(name)

    def _mesh(self, name: str) -> Any:
        if name not in self.meshes:
            raise InputError("mesh", f"unknown mesh {name!r}; defined: {', '.join(self.meshes)}")
        return self.meshes[name]

    def check_awake_meshes(self) -> None:
        """InputError unless each name of ``dem.freeze.awake_meshes`` is a mesh wall. The first
        ``step`` checks it, not the constructor: a twin adds its coupled meshes after building
        the simulation; a caller that adds meshes may check earlier, once all are added."""
        for k, name in enumerate(self.config.freeze.awake_meshes):
            if name not in self.meshes:
                meshes = ", ".join(self.meshes) or "none"
                raise InputError(f"{self._path}.freeze.awake_meshes.{k}",
                                 f"{name!r} is not a mesh of this scenario; meshes: {meshes}")
        self._awake_meshes_checked = True

    def add_force_term(self, term: ForceTerm) -> None:
        """Add an extra per-particle force evaluated every step after the contact forces."""
        if hasattr(term, "bind"):
            term.bind(self)
        self.terms.append(term)

    def step(self, n_steps: int = 1) -> None:
        """Advance `n_steps` steps of dt_s; BlowUpError with step, time and particle on NaN or an
        overlap above ``blowup_overlap_ratio``."""
        if self.freezer is not None and not self._awake_meshes_checked:
            self.check_awake_meshes()
        self.mesh_set.reset_wrench()
        threads = numba.get_num_threads()
        if self.n_particles < PARALLEL_MIN_PARTICLES:
            numba.set_num_threads(1)
        try:
            left = int(n_steps)
            while left > 0:
                steps = left
                if self.freezer is not None:  # update the frozen set when due (dem.freeze)
                    due = self.freezer.next_update(self.step_count)
                    if due == self.step_count:
                        self.freezer.update(self.state, self.active, self.frozen,
                                            self.config.gravity_mps2, self.mesh_set)
                        due += self.freezer.interval_steps
                    steps = min(left, due - self.step_count)
                if self.terms:
                    for _ in range(steps):
                        self._python_step()
                else:
                    self._compiled_steps(steps)
                left -= steps
        finally:
            numba.set_num_threads(threads)

    def _build_neighbours(self) -> None:
        """Rebuild the neighbour list of the active and the frozen particles."""
        s = self.state
        self.neighbours.build(s.position_m, s.radius_m, self.active | self.frozen,
                              s.velocity_mps)

    # ----------------------------------------------------------------------------- stepping

    def _args_state(self) -> tuple:
        s = self.state
        return (s.position_m, s.velocity_mps, s.angular_velocity_radps, s.force_N, s.torque_Nm,
                s.mass_kg, s.inertia_kgm2, self.active)

    def _evaluate_forces(self, dt_s: float) -> None:
        """Every force on the particles at the current state: pairs, planes, gravity, meshes and
        the extra terms (dt_s = 0: evaluate without advancing the contact histories)."""
        s, nl = self.state, self.neighbours
        particle_forces(s.position_m, s.velocity_mps, s.angular_velocity_radps, s.radius_m,
                        s.mass_kg, s.material_id, self.active, self.frozen,
                        np.asarray(self.config.gravity_mps2, dtype=np.float64), nl.neighbours,
                        nl.count, nl.shear, nl.roll, nl.reverse_start, nl.reverse_slot,
                        nl.pair_out, self.plane_point_m, self.plane_normal,
                        self.plane_material, self.plane_shear, self.plane_roll, self.plane_mask,
                        self.tables.pair_params, dt_s, s.force_N, s.torque_Nm, s.contact_count,
                        self.overlap_ratio)
        self.mesh_set.add_forces(s.position_m, s.velocity_mps, s.angular_velocity_radps,
                                 s.radius_m, s.mass_kg, s.material_id, self.active,
                                 self.tables.pair_params, dt_s, s.force_N, s.torque_Nm,
                                 s.contact_count, self.overlap_ratio, self.max_radius_m)
        for term in self.terms:
            term.add_forces(s, s.force_N, s.torque_Nm)

    def _python_step(self) -> None:
        s, dt = self.state, self.dt_s
        kick_drift(*self._args_state(), dt)
        self.mesh_set.advance(dt)
        if self.neighbours.needs_rebuild(s.position_m, self.active):
            self._build_neighbours()
        self._evaluate_forces(dt)
        self._kick_status()
        self.step_count += 1
        code, particle = first_blowup(s.position_m, s.velocity_mps, s.angular_velocity_radps,
                                      self.overlap_ratio, self.active,
                                      self.config.blowup_overlap_ratio)
        if code:
            self._raise_blowup(code + 1, particle)

    def _kick_status(self) -> None:
        s = self.state
        kick_status(*self._args_state(), s.contact_count, s.status, s.region_id, self.domain_m,
                    self.region_m, self.dt_s)

    def _compiled_steps(self, n_steps: int) -> None:
        s, nl = self.state, self.neighbours
        gravity = np.asarray(self.config.gravity_mps2, dtype=np.float64)
        resume = False
        while n_steps > 0:
            done, code, particle = stepper.run_steps(
                n_steps, resume, s.position_m, s.velocity_mps, s.angular_velocity_radps,
                s.radius_m, s.mass_kg, s.inertia_kgm2, s.material_id, self.active, self.frozen,
                s.status, s.region_id, s.contact_count, s.force_N, s.torque_Nm,
                self.overlap_ratio, gravity, nl.neighbours, nl.count, nl.shear, nl.roll,
                nl.reverse_start, nl.reverse_slot, nl.pair_out, nl.reference_m, nl.margin2_m2,
                self.plane_point_m, self.plane_normal,
                self.plane_material, self.plane_shear, self.plane_roll, self.plane_mask,
                self.tables.pair_params, *self._mesh_args(), self.domain_m, self.region_m,
                self.config.blowup_overlap_ratio, self.dt_s)
            self.step_count += done
            n_steps -= done
            if code == stepper.NEED_REBUILD:
                self._build_neighbours()
                resume = True
            elif code != stepper.DONE:
                self._raise_blowup(code, particle)
            else:
                return

    def _mesh_args(self) -> tuple:
        m = self.mesh_set
        return len(m.names), m.geometry, m.motion, m.history, m.wrench

    def _raise_blowup(self, code: int, particle: int) -> None:
        s = self.state
        if code == stepper.BLOWUP_NAN:
            reason = "non-finite velocity"
        else:
            reason = (f"overlap of {self.overlap_ratio[particle]:.3g} of the smaller radius exceeds "
                      f"blowup_overlap_ratio {self.config.blowup_overlap_ratio:g} (reduce dt_s)")
        raise BlowUpError(self.step_count, self.time_s, int(particle), reason)

    # ----------------------------------------------------------------------------- checkpoints

    def checkpoint(self) -> dict[str, np.ndarray]:
        """Copies of every array needed to continue bit for bit (``restore``)."""
        data = {k: getattr(self.state, k).copy() for k in _STATE_KEYS}
        data["step_count"] = np.array(self.step_count)
        data["frozen"] = self.frozen.copy()
        if self.freezer is not None and self.freezer.rose is not None:
            data["freeze.rose"] = self.freezer.rose.copy()
        rows, cols, shear, roll = self.neighbours.history_entries()
        data.update(pair_i=rows, pair_j=cols, pair_shear=shear, pair_roll=roll,
                    plane_shear=self.plane_shear.copy(), plane_roll=self.plane_roll.copy())
        data.update({f"mesh.{k}": v for k, v in self.mesh_set.checkpoint().items()})
        return data

    def restore(self, data: dict[str, np.ndarray]) -> None:
        """Return to the state of a ``checkpoint`` of this simulation."""
        for k in _STATE_KEYS:
            getattr(self.state, k)[:] = data[k]
        self.step_count = int(data["step_count"])
        self.frozen[:] = data.get("frozen", False)
        if self.freezer is not None:  # no "freeze.rose": saved before the first update
            rose = data.get("freeze.rose")
            self.freezer.rose = None if rose is None else rose.copy()
        self.active[:] = (self.state.status != OUT_OF_DOMAIN) & ~self.frozen
        self.plane_shear[:] = data["plane_shear"]
        self.plane_roll[:] = data["plane_roll"]
        touched = np.any(self.plane_shear != 0, axis=2) | np.any(self.plane_roll != 0, axis=2)
        bits = np.left_shift(1, np.arange(touched.shape[1], dtype=np.int64))
        self.plane_mask[:] = (touched * bits).sum(axis=1)
        self._build_neighbours()
        self.neighbours.set_history(data["pair_i"], data["pair_j"], data["pair_shear"],
                                    data["pair_roll"])
        self.mesh_set.restore({k[5:]: v for k, v in data.items() if k.startswith("mesh.")})


def _box(box) -> np.ndarray:
    lo, hi = box.min_m, box.max_m
    return np.array([lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]], dtype=np.float64)


def _inside(position_m: np.ndarray, box: np.ndarray) -> np.ndarray:
    return ((position_m[:, 0] >= box[0]) & (position_m[:, 0] <= box[1])
            & (position_m[:, 1] >= box[2]) & (position_m[:, 1] <= box[3])
            & (position_m[:, 2] >= box[4]) & (position_m[:, 2] <= box[5]))


def _read_particle_file(file: str, path: str) -> dict[str, np.ndarray]:
    if not Path(file).is_file():
        raise InputError(path, f"{file}: no such file")
    with np.load(file, allow_pickle=False) as npz:
        data = {k: npz[k] for k in npz.files}
    for key in ("position_m", "radius_m", "material"):
        if key not in data:
            raise InputError(path, f"{file} has no array {key!r} (has: {', '.join(data)})")
    return data
