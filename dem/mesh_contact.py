"""Moving rigid triangle-mesh walls: sphere-mesh contacts without double counting, with wrench.

Hook for the Simulation (called once per force evaluation, after the particle positions and the
wall pose refer to the same instant)::

    wall = MeshWall(name, vertices_m, faces, material_id, reach_m=max_particle_radius_m)
    wall.set_motion(position_m, quaternion_wxyz, linear_velocity_mps, angular_velocity_radps)
    wall.reset_wrench()                       # at the start of Simulation.step(n)
    for each sub-step:
        wall.advance_pose(dt_s)               # constant twist between two set_motion calls
        ...                                   # particles moved to t + dt
        wall.add_forces(state, pair_params, dt_s, force_N, torque_Nm)   # adds, returns wrench
    wall.mean_wrench()                        # -> (force_N[3], torque_Nm[3]) averaged per step

Detection works in the mesh's own frame: faces are binned once in a uniform grid of the body
frame (``dem.mesh_geometry.bin_faces``) and each particle near the mesh is carried into that frame
(x_b = Rᵀ(x - x₀)), which is exact for rigid motion and costs nothing when the mesh spins: no
rebinning, ever. Far particles are culled with the mesh's bounding sphere before that.

Double counting: every face within reach reports its closest point q_f. A candidate is kept
unless q_f also lies on another candidate face g that comes first in the order (distance, face
index). If q_f lies on g and g's own closest point is strictly closer, q_f is not a local minimum
of the distance to the surface (moving along g from q_f approaches the sphere), so it is not a
separate contact; if it is equally close, g reports the same point and one of the two suffices.
This keeps face contacts, drops the edge/vertex duplicates of shared edges and vertices and the
edge contacts of a neighbour whose face already carries the contact (coplanar or convex ridge,
at any mesh resolution), and keeps genuinely distinct contacts (a sphere in a concave corner).

Tangential history: ``N_SLOTS`` slots per particle and mesh, each holding the contact normal and
the tangential spring displacement, both in the mesh frame (they turn with the tool). A contact
is matched to the free slot whose stored normal is closest to its own (cosine above
``MATCH_COSINE``), so the history survives a contact sliding from one face to its neighbour and
around a rounded edge (the normal turns a little each step), while the distinct contacts of a
corner (normals far apart) keep separate springs. Slots not matched in a step are cleared.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import trimesh
from numba import njit, prange

from dem import mesh_geometry as mg
from dem.contact import contact_force
from dem.errors import InputError

N_SLOTS = 4
"""History slots per particle and mesh: the distinct simultaneous contacts one sphere can have."""

MATCH_COSINE = 0.5
"""A contact inherits a slot's history if their normals are within 60 degrees."""

CHUNK = 256
"""Particles per parallel work item; fixed, so the wrench sum is the same on any thread count."""

ON_FACE_TOLERANCE = 1e-9
"""Distance below which a point lies on a face, relative to the mesh's bounding radius."""


@njit(cache=True)
def _on_face(x, y, z, vertices, faces, normals, f, tol):
    """True if point (x, y, z) lies on face f within distance `tol`."""
    a = vertices[faces[f, 0]]
    plane = (x - a[0]) * normals[f, 0] + (y - a[1]) * normals[f, 1] + (z - a[2]) * normals[f, 2]
    if abs(plane) > tol:
        return False
    qx, qy, qz, _ = mg.closest_point_on_triangle(
        x, y, z, a, vertices[faces[f, 1]], vertices[faces[f, 2]]
    )
    return (qx - x) ** 2 + (qy - y) ** 2 + (qz - z) ** 2 <= tol * tol


@njit(cache=True)
def particle_contacts(
    pb, radius, vertices, faces, normals, grid_origin, cell_m, dims, cell_start, cell_faces, tol,
    cand_face, cand_q, cand_d2, cand_feature, keep,
):
    """Distinct contacts of one sphere (centre `pb` in the mesh frame) with the mesh.

    Args:
        pb: float64[3] sphere centre in the mesh frame (m).
        radius: sphere radius (m), at most the reach the faces were binned with.
        vertices, faces, normals: mesh frame vertices [V,3] (m), faces [F,3], unit normals [F,3].
        grid_origin, cell_m, dims, cell_start, cell_faces: the bins of ``bin_faces``.
        tol: on-face distance tolerance (m).
        cand_face, cand_q, cand_d2, cand_feature, keep: scratch of length >= the largest bin
            (int64[K], float64[K,3], float64[K], int64[K], bool[K]); filled on return.

    Returns:
        The number n of candidates (faces within `radius`); entries 0..n-1 of the scratch hold
        them and ``keep[k]`` tells whether candidate k is a distinct contact (module docstring).
    """
    i = int(math.floor((pb[0] - grid_origin[0]) / cell_m))
    j = int(math.floor((pb[1] - grid_origin[1]) / cell_m))
    k = int(math.floor((pb[2] - grid_origin[2]) / cell_m))
    if i < 0 or j < 0 or k < 0 or i >= dims[0] or j >= dims[1] or k >= dims[2]:
        return 0
    cell = (i * dims[1] + j) * dims[2] + k
    r2 = radius * radius
    n = 0
    for idx in range(cell_start[cell], cell_start[cell + 1]):
        f = cell_faces[idx]
        qx, qy, qz, feature = mg.closest_point_on_triangle(
            pb[0], pb[1], pb[2], vertices[faces[f, 0]], vertices[faces[f, 1]],
            vertices[faces[f, 2]],
        )
        d2 = (pb[0] - qx) ** 2 + (pb[1] - qy) ** 2 + (pb[2] - qz) ** 2
        if d2 < r2:
            cand_face[n] = f
            cand_q[n, 0], cand_q[n, 1], cand_q[n, 2] = qx, qy, qz
            cand_d2[n] = d2
            cand_feature[n] = feature
            n += 1
    for t in range(n):
        keep[t] = True
        for s in range(n):
            first = cand_d2[s] < cand_d2[t] or (
                cand_d2[s] == cand_d2[t] and cand_face[s] < cand_face[t]
            )
            if first and _on_face(
                cand_q[t, 0], cand_q[t, 1], cand_q[t, 2], vertices, faces, normals,
                cand_face[s], tol,
            ):
                keep[t] = False
                break
    return n


@njit(cache=True, parallel=True)
def _mesh_forces(
    position, velocity, omega, radius, mass, material_id,
    rot, origin, v_origin, omega_wall, center_w, bound_radius, wall_material, pair_params, dt,
    vertices, faces, normals, grid_origin, cell_m, dims, cell_start, cell_faces, tol, max_bin,
    hist_count, hist_normal, hist_shear, hist_roll, force_out, torque_out, partial,
):
    """Add the mesh's contact forces to the particles; per-chunk reaction wrench in `partial`.

    Loops over particles (write only row i). Vectors named ``*_b`` are in the mesh frame.
    partial[c] = (force_N[3], torque_Nm[3]) of the particles of chunk c on the mesh, torque about
    the mesh origin, both world frame.
    """
    n = position.shape[0]
    n_chunks = (n + CHUNK - 1) // CHUNK
    for c in prange(n_chunks):
        cand_face = np.empty(max_bin, dtype=np.int64)
        cand_q = np.empty((max_bin, 3))
        cand_d2 = np.empty(max_bin)
        cand_feature = np.empty(max_bin, dtype=np.int64)
        keep = np.empty(max_bin, dtype=np.bool_)
        claimed = np.empty(N_SLOTS, dtype=np.bool_)
        new_normal = np.empty((N_SLOTS, 3))
        new_shear = np.empty((N_SLOTS, 3))
        new_roll = np.empty((N_SLOTS, 3))
        pb = np.empty(3)
        normal = np.empty(3)
        v_rel = np.empty(3)
        w_rel = np.empty(3)
        shear = np.empty(3)
        roll = np.empty(3)
        wf = np.zeros(6)
        for i in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            r = radius[i]
            dx = position[i, 0] - center_w[0]
            dy = position[i, 1] - center_w[1]
            dz = position[i, 2] - center_w[2]
            if dx * dx + dy * dy + dz * dz > (bound_radius + r) ** 2:
                if hist_count[i] > 0:
                    hist_count[i] = 0
                    hist_normal[i, :, :] = 0.0
                    hist_shear[i, :, :] = 0.0
                    hist_roll[i, :, :] = 0.0
                continue
            px = position[i, 0] - origin[0]
            py = position[i, 1] - origin[1]
            pz = position[i, 2] - origin[2]
            for a in range(3):
                pb[a] = rot[0, a] * px + rot[1, a] * py + rot[2, a] * pz
            n_cand = particle_contacts(
                pb, r, vertices, faces, normals, grid_origin, cell_m, dims, cell_start,
                cell_faces, tol, cand_face, cand_q, cand_d2, cand_feature, keep,
            )
            if n_cand == 0 and hist_count[i] == 0:
                continue
            params = pair_params[material_id[i], wall_material]
            claimed[:] = False
            n_new = 0
            fxi = fyi = fzi = txi = tyi = tzi = 0.0
            for k in range(n_cand):
                if not keep[k]:
                    continue
                d = math.sqrt(cand_d2[k])
                if d > 0.0:
                    nbx = (pb[0] - cand_q[k, 0]) / d
                    nby = (pb[1] - cand_q[k, 1]) / d
                    nbz = (pb[2] - cand_q[k, 2]) / d
                else:
                    f = cand_face[k]
                    nbx, nby, nbz = normals[f, 0], normals[f, 1], normals[f, 2]
                # History slot: the unclaimed stored normal closest to this contact's normal.
                slot = -1
                best = MATCH_COSINE
                for s in range(N_SLOTS):
                    if claimed[s]:
                        continue
                    cos = (hist_normal[i, s, 0] * nbx + hist_normal[i, s, 1] * nby
                           + hist_normal[i, s, 2] * nbz)
                    if cos > best:
                        best = cos
                        slot = s
                # World frame normal and history (stored in the mesh frame, zero if new).
                for a in range(3):
                    normal[a] = rot[a, 0] * nbx + rot[a, 1] * nby + rot[a, 2] * nbz
                    shear[a] = 0.0
                    roll[a] = 0.0
                    if slot >= 0:
                        for b in range(3):
                            shear[a] += rot[a, b] * hist_shear[i, slot, b]
                            roll[a] += rot[a, b] * hist_roll[i, slot, b]
                # Particle material point at c = x_i - R_i n against the wall's rigid motion
                # v_wall(c) = v_origin + Ω × (c - origin) (dem.contact conventions).
                nx, ny, nz = normal[0], normal[1], normal[2]
                rx = position[i, 0] - r * nx - origin[0]
                ry = position[i, 1] - r * ny - origin[1]
                rz = position[i, 2] - r * nz - origin[2]
                v_rel[0] = (velocity[i, 0] - r * (omega[i, 1] * nz - omega[i, 2] * ny)
                            - v_origin[0] - (omega_wall[1] * rz - omega_wall[2] * ry))
                v_rel[1] = (velocity[i, 1] - r * (omega[i, 2] * nx - omega[i, 0] * nz)
                            - v_origin[1] - (omega_wall[2] * rx - omega_wall[0] * rz))
                v_rel[2] = (velocity[i, 2] - r * (omega[i, 0] * ny - omega[i, 1] * nx)
                            - v_origin[2] - (omega_wall[0] * ry - omega_wall[1] * rx))
                for a in range(3):
                    w_rel[a] = omega[i, a] - omega_wall[a]
                fx, fy, fz, mx, my, mz = contact_force(
                    r - d, normal, v_rel, w_rel, r, mass[i], r, params, shear, roll, dt
                )
                # Torque about the centre: -R_i n × F plus the rolling torque.
                tx = -r * (ny * fz - nz * fy) + mx
                ty = -r * (nz * fx - nx * fz) + my
                tz = -r * (nx * fy - ny * fx) + mz
                fxi += fx
                fyi += fy
                fzi += fz
                txi += tx
                tyi += ty
                tzi += tz
                if slot < 0:
                    for s in range(N_SLOTS):
                        if not claimed[s] and hist_normal[i, s, 0] == 0.0 and (
                            hist_normal[i, s, 1] == 0.0 and hist_normal[i, s, 2] == 0.0
                        ):
                            slot = s
                            break
                if slot >= 0:  # more than N_SLOTS distinct contacts: the extra has no memory
                    claimed[slot] = True
                    new_normal[slot, 0], new_normal[slot, 1], new_normal[slot, 2] = nbx, nby, nbz
                    for a in range(3):
                        new_shear[slot, a] = (rot[0, a] * shear[0] + rot[1, a] * shear[1]
                                              + rot[2, a] * shear[2])
                        new_roll[slot, a] = (rot[0, a] * roll[0] + rot[1, a] * roll[1]
                                             + rot[2, a] * roll[2])
                    n_new += 1
            for s in range(N_SLOTS):
                for a in range(3):
                    hist_normal[i, s, a] = new_normal[s, a] if claimed[s] else 0.0
                    hist_shear[i, s, a] = new_shear[s, a] if claimed[s] else 0.0
                    hist_roll[i, s, a] = new_roll[s, a] if claimed[s] else 0.0
            hist_count[i] = n_new
            force_out[i, 0] += fxi
            force_out[i, 1] += fyi
            force_out[i, 2] += fzi
            torque_out[i, 0] += txi
            torque_out[i, 1] += tyi
            torque_out[i, 2] += tzi
            # Reaction on the mesh; angular momentum about the mesh origin is conserved:
            # τ_mesh = -((x_i - origin) × F_i + τ_i), whatever contact point the law used.
            wf[0] -= fxi
            wf[1] -= fyi
            wf[2] -= fzi
            wf[3] -= py * fzi - pz * fyi + txi
            wf[4] -= pz * fxi - px * fzi + tyi
            wf[5] -= px * fyi - py * fxi + tzi
        partial[c, :] = wf


class MeshWall:
    """A rigid triangle mesh moving with a prescribed pose and twist, colliding with particles.

    Args:
        name: wall name (used in error messages and by ``Simulation.mesh_wrench``).
        vertices_m: float64[V,3] vertices in the mesh's own frame (m).
        faces: int[F,3] vertex indices; shared vertices should be merged (trimesh does).
        material_id: row of the pair table for the mesh material.
        reach_m: largest particle radius that will touch the mesh (m); faces are binned for it.
        cell_m: bin edge (m); default 2 * reach_m.
    """

    def __init__(self, name: str, vertices_m: np.ndarray, faces: np.ndarray, material_id: int,
                 reach_m: float, cell_m: float | None = None):
        path = f"mesh {name!r}"
        vertices = np.ascontiguousarray(vertices_m, dtype=np.float64)
        faces = np.ascontiguousarray(faces, dtype=np.int64)
        if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) < 3:
            raise InputError(f"{path}.vertices_m", f"shape {vertices.shape}; expected [V>=3, 3]")
        if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
            raise InputError(f"{path}.faces", f"shape {faces.shape}; expected [F>=1, 3]")
        if not np.all(np.isfinite(vertices)):
            raise InputError(f"{path}.vertices_m", "contains NaN or infinity")
        if faces.min() < 0 or faces.max() >= len(vertices):
            raise InputError(f"{path}.faces", f"vertex index outside [0, {len(vertices) - 1}]")
        if not reach_m > 0:
            raise InputError(f"{path}.reach_m", f"{reach_m!r}; must be > 0 (largest radius)")
        self.name = name
        self.vertices_m = vertices
        self.faces = faces
        self.material_id = int(material_id)
        normals = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]],
                           vertices[faces[:, 2]] - vertices[faces[:, 0]])
        length = np.linalg.norm(normals, axis=1)
        self.face_normals = normals / np.where(length > 0, length, 1.0)[:, None]
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        self.center_b = 0.5 * (lo + hi)
        self.bound_radius_m = float(np.linalg.norm(vertices - self.center_b, axis=1).max())
        self._tol = ON_FACE_TOLERANCE * max(self.bound_radius_m, 1e-12)
        self._bin(float(reach_m), cell_m)
        self.set_motion(np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3))
        self._history_size = -1
        self.reset_wrench()

    @classmethod
    def from_trimesh(cls, name: str, mesh: trimesh.Trimesh, material_id: int, reach_m: float,
                     cell_m: float | None = None) -> "MeshWall":
        """Wall from a trimesh mesh in its own frame (e.g. from ``dem.geometry``)."""
        mesh = mesh.copy()
        mesh.merge_vertices()
        return cls(name, mesh.vertices, mesh.faces, material_id, reach_m, cell_m)

    @classmethod
    def from_file(cls, name: str, path: str | Path, material_id: int, reach_m: float,
                  scale_to_m: float = 1.0, cell_m: float | None = None) -> "MeshWall":
        """Wall from an STL/OBJ file; `scale_to_m` converts file units to metres (mm: 1e-3)."""
        try:
            mesh = trimesh.load(str(path), force="mesh")
        except (OSError, ValueError) as error:
            raise InputError(f"mesh {name!r}.file", f"cannot read {str(path)!r}: {error}") from None
        mesh.apply_scale(scale_to_m)
        return cls.from_trimesh(name, mesh, material_id, reach_m, cell_m)

    def _bin(self, reach_m: float, cell_m: float | None) -> None:
        self.reach_m = reach_m
        self._cell_request_m = cell_m
        origin, cell, dims, start, listed = mg.bin_faces(
            self.vertices_m, self.faces, reach_m, cell_m if cell_m else 2.0 * reach_m
        )
        self._grid = (origin, cell, dims, start, listed)
        self._max_bin = max(int(np.diff(start).max()), 1)

    def set_motion(self, position_m, quaternion_wxyz, linear_velocity_mps,
                   angular_velocity_radps) -> None:
        """Pose of the mesh frame (origin, unit quaternion w,x,y,z) and its twist (world frame).

        `linear_velocity_mps` is the velocity of the frame origin; a mesh point p moves with
        v_origin + ω × (p - origin).
        """
        q = np.asarray(quaternion_wxyz, dtype=np.float64)
        values = (position_m, q, linear_velocity_mps, angular_velocity_radps)
        names = ("position_m", "quaternion_wxyz", "linear_velocity_mps", "angular_velocity_radps")
        for value, key, size in zip(values, names, (3, 4, 3, 3)):
            value = np.asarray(value, dtype=np.float64)
            if value.shape != (size,) or not np.all(np.isfinite(value)):
                raise InputError(f"mesh {self.name!r}.{key}", f"{value!r}; expected {size} "
                                 "finite numbers")
        if not np.linalg.norm(q) > 0:
            raise InputError(f"mesh {self.name!r}.quaternion_wxyz", "zero quaternion")
        self.position_m = np.array(position_m, dtype=np.float64)
        self.quaternion_wxyz = q / np.linalg.norm(q)
        self.linear_velocity_mps = np.array(linear_velocity_mps, dtype=np.float64)
        self.angular_velocity_radps = np.array(angular_velocity_radps, dtype=np.float64)
        self.rotation = mg.rotation_matrix(self.quaternion_wxyz)

    def advance_pose(self, dt_s: float) -> None:
        """Move the frame for `dt_s` at its current (constant) linear and angular velocity."""
        self.position_m = self.position_m + self.linear_velocity_mps * dt_s
        self.quaternion_wxyz = mg.integrate_quaternion(
            self.quaternion_wxyz, self.angular_velocity_radps, dt_s
        )
        self.rotation = mg.rotation_matrix(self.quaternion_wxyz)

    def world_vertices(self) -> np.ndarray:
        """Vertices float64[V,3] at the current pose, world frame (m); for output and plots."""
        return self.vertices_m @ self.rotation.T + self.position_m

    def _ensure_history(self, n_particles: int) -> None:
        if self._history_size != n_particles:
            self.history_count = np.zeros(n_particles, dtype=np.int64)
            self.history_normal = np.zeros((n_particles, N_SLOTS, 3))
            self.history_shear_m = np.zeros((n_particles, N_SLOTS, 3))
            self.history_roll_Nm = np.zeros((n_particles, N_SLOTS, 3))
            self._history_size = n_particles

    def add_forces(self, position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg,
                   material_id, pair_params, dt_s, force_N, torque_Nm, max_radius_m=None):
        """Add this mesh's contact forces and torques to the particle accumulators.

        Args:
            position_m, velocity_mps, angular_velocity_radps: float64[n,3] particle state.
            radius_m, mass_kg: float64[n]; material_id: int[n].
            pair_params: the ``dem.materials`` pair table [M, M, N_PAIR_PARAMS].
            dt_s: time step (s), for the tangential spring increment.
            force_N, torque_Nm: float64[n,3] accumulators, added to (torque about the centre).
            max_radius_m: largest radius if the caller knows it (saves an O(n) max per call).

        Returns:
            (force_N[3], torque_Nm[3]): the particles' wrench on the mesh in this evaluation,
            world frame, torque about the mesh frame origin. Also summed for ``mean_wrench``.
        """
        n = len(radius_m)
        r_max = float(np.max(radius_m)) if max_radius_m is None else float(max_radius_m)
        if r_max > self.reach_m:
            self._bin(r_max, self._cell_request_m)
        self._ensure_history(n)
        n_chunks = (n + CHUNK - 1) // CHUNK
        partial = np.zeros((n_chunks, 6))
        center_w = self.rotation @ self.center_b + self.position_m
        origin, cell, dims, start, listed = self._grid
        _mesh_forces(
            position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg, material_id,
            self.rotation, self.position_m, self.linear_velocity_mps,
            self.angular_velocity_radps, center_w, self.bound_radius_m, self.material_id,
            pair_params, dt_s, self.vertices_m, self.faces, self.face_normals, origin, cell, dims,
            start, listed, self._tol, self._max_bin, self.history_count, self.history_normal,
            self.history_shear_m, self.history_roll_Nm, force_N, torque_Nm, partial,
        )
        wrench = np.zeros(6)
        for c in range(n_chunks):  # fixed order: same sum on any number of threads
            wrench += partial[c]
        self._wrench_sum += wrench
        self._wrench_count += 1
        return wrench[:3].copy(), wrench[3:].copy()

    def reset_wrench(self) -> None:
        """Forget the wrench summed so far (call at the start of each ``Simulation.step``)."""
        self._wrench_sum = np.zeros(6)
        self._wrench_count = 0

    def mean_wrench(self) -> tuple[np.ndarray, np.ndarray]:
        """Wrench on the mesh averaged over the force evaluations since ``reset_wrench``."""
        mean = self._wrench_sum / max(self._wrench_count, 1)
        return mean[:3].copy(), mean[3:].copy()

    def contacts(self, position_m, radius_m):
        """Distinct contacts of each sphere, for inspection and tests (not used when stepping).

        Returns:
            list over particles of lists of (face, feature, closest_point_world_m[3], overlap_m).
        """
        origin, cell, dims, start, listed = self._grid
        k = self._max_bin
        scratch = (np.empty(k, np.int64), np.empty((k, 3)), np.empty(k), np.empty(k, np.int64),
                   np.empty(k, np.bool_))
        out = []
        for p, r in zip(np.atleast_2d(position_m), np.atleast_1d(radius_m)):
            pb = self.rotation.T @ (np.asarray(p, dtype=np.float64) - self.position_m)
            n = particle_contacts(pb, float(r), self.vertices_m, self.faces, self.face_normals,
                                  origin, cell, dims, start, listed, self._tol, *scratch)
            face, q, d2, feature, keep = scratch
            out.append([(int(face[j]), int(feature[j]), self.rotation @ q[j] + self.position_m,
                         float(r) - math.sqrt(d2[j])) for j in range(n) if keep[j]])
        return out

    def checkpoint(self) -> dict[str, np.ndarray]:
        """Arrays for an exact resume: pose, twist and tangential history."""
        self._ensure_history(max(self._history_size, 0))
        return {
            "pose": np.concatenate([self.position_m, self.quaternion_wxyz]),
            "twist": np.concatenate([self.linear_velocity_mps, self.angular_velocity_radps]),
            "history_count": self.history_count.copy(),
            "history_normal": self.history_normal.copy(),
            "history_shear_m": self.history_shear_m.copy(),
            "history_roll_Nm": self.history_roll_Nm.copy(),
        }

    def restore(self, data: dict[str, np.ndarray]) -> None:
        """Inverse of ``checkpoint``."""
        pose, twist = data["pose"], data["twist"]
        self.set_motion(pose[:3], pose[3:], twist[:3], twist[3:])
        self.quaternion_wxyz = np.array(pose[3:], dtype=np.float64)  # bit-exact, no renormalising
        self.rotation = mg.rotation_matrix(self.quaternion_wxyz)
        self.history_count = np.array(data["history_count"])
        self.history_normal = np.array(data["history_normal"])
        self.history_shear_m = np.array(data["history_shear_m"])
        self.history_roll_Nm = np.array(data["history_roll_Nm"])
        self._history_size = len(self.history_count)
