"""Moving rigid triangle-mesh walls: sphere-mesh contacts without double counting, with wrench.

A :class:`MeshWall` is a mesh in its own frame with its faces binned. A :class:`MeshSet` packs
walls into flat arrays and holds their motion, contact history and reaction wrench; each
``MeshWall`` owns a one-mesh set so that it can be driven on its own from Python, as
``dem.simulation`` does (per step: ``advance_pose(dt)`` after the drift, ``add_forces(...)``
after the particle forces, before the second half kick; ``reset_wrench``/``mean_wrench`` around
``Simulation.step(n)`` give the contract's ``mesh_wrench(name)``: world frame, torque about the
mesh frame origin, averaged over the steps). Both kernels are ``@njit`` on tuples of arrays, so
a compiled step loop (``dem.stepper.run_steps``) can call them for all meshes at once::

    kick_drift(...)                                       # particles to t + dt
    advance_poses(mesh_set.motion, dt_s)                  # meshes to t + dt (constant twist)
    particle_forces(...)                                  # sets force, contact_count, overlap
    mesh_forces(position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg,
                material_id, active, pair_params, dt_s, mesh_set.geometry, mesh_set.motion,
                mesh_set.history, mesh_set.wrench, force_N, torque_Nm, contact_count,
                overlap_ratio)                            # adds the mesh contacts
    kick_status(...)

(``mesh_set.ensure_particles(n, max_radius_m)`` once before; ``mesh_set.wrench[1] /
mesh_set.wrench[2]`` is the mean wrench.) Between ``set_motion`` calls a mesh moves with constant
linear and angular velocity.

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
A face-interior candidate is only compared with equally distant faces: on a mesh without
self-intersections no closer face passes through the inside of another face.

Tangential history: ``N_SLOTS`` slots per particle and mesh, each holding the contact normal and
the tangential and rolling springs of ``dem.contact``, all in the mesh frame (they turn with the
tool). A contact is matched to the unclaimed slot whose stored normal is closest to its own
(cosine above ``MATCH_COSINE``), so the history survives a contact sliding from one face to its
neighbour and around an edge (the normal turns a little each step), while the distinct contacts
of a corner (normals far apart) keep separate springs. Slots not matched in a step are cleared.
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


@njit(cache=True, inline="always")
def _on_face(x, y, z, vertices, faces, normals, spheres, f, tol):
    """True if point (x, y, z) lies on face f within distance `tol`."""
    sx = x - spheres[f, 0]
    sy = y - spheres[f, 1]
    sz = z - spheres[f, 2]
    if sx * sx + sy * sy + sz * sz > (spheres[f, 3] + tol) ** 2:
        return False
    a = faces[f, 0]
    plane = ((x - vertices[a, 0]) * normals[f, 0] + (y - vertices[a, 1]) * normals[f, 1]
             + (z - vertices[a, 2]) * normals[f, 2])
    if abs(plane) > tol:
        return False
    qx, qy, qz, _ = mg.closest_point_on_face(x, y, z, vertices, faces, f)
    return (qx - x) ** 2 + (qy - y) ** 2 + (qz - z) ** 2 <= tol * tol


@njit(cache=True)
def cell_index(x, y, z, m, grid_origin, cell_m, dims, cell_base):
    """Global bin of point (x, y, z) of the frame of mesh m in a packed set, -1 if outside."""
    i = int(math.floor((x - grid_origin[m, 0]) / cell_m[m]))
    j = int(math.floor((y - grid_origin[m, 1]) / cell_m[m]))
    k = int(math.floor((z - grid_origin[m, 2]) / cell_m[m]))
    if i < 0 or j < 0 or k < 0 or i >= dims[m, 0] or j >= dims[m, 1] or k >= dims[m, 2]:
        return -1
    return cell_base[m] + (i * dims[m, 1] + j) * dims[m, 2] + k


@njit(cache=True)
def particle_contacts(x, y, z, radius, cell, tol, vertices, faces, normals, spheres, cell_start,
                      cell_faces, scratch):
    """Distinct contacts of one sphere with a mesh of a packed set (``MeshSet.geometry``).

    Args:
        x, y, z: sphere centre in the mesh frame (m).
        radius: sphere radius (m), at most the reach the faces were binned with.
        cell: the centre's bin (``cell_index``, >= 0).
        tol: on-face distance tolerance of the mesh (m).
        vertices, ..., cell_faces: arrays of ``MeshSet.geometry``.
        scratch: (face int64[B], point float64[B,3], distance² float64[B], feature int64[B],
            keep bool[B]) with B >= the largest bin; filled on return.

    Returns:
        The number n of candidates (faces within `radius`); entries 0..n-1 of the scratch hold
        them and ``keep[k]`` tells whether candidate k is a distinct contact (module docstring).
    """
    cand_face, cand_q, cand_d2, cand_feature, keep = scratch
    r2 = radius * radius
    n = 0
    for idx in range(cell_start[cell], cell_start[cell + 1]):
        f = cell_faces[idx]
        sx = x - spheres[f, 0]
        sy = y - spheres[f, 1]
        sz = z - spheres[f, 2]
        if sx * sx + sy * sy + sz * sz >= (radius + spheres[f, 3]) ** 2:
            continue
        qx, qy, qz, feature = mg.closest_point_on_face(x, y, z, vertices, faces, f)
        d2 = (x - qx) ** 2 + (y - qy) ** 2 + (z - qz) ** 2
        if d2 < r2:
            cand_face[n] = f
            cand_q[n, 0] = qx
            cand_q[n, 1] = qy
            cand_q[n, 2] = qz
            cand_d2[n] = d2
            cand_feature[n] = feature
            n += 1
    for t in range(n):
        keep[t] = True
        # A face-interior point can only lie on a face that is as close (coplanar neighbour,
        # round-off at the shared edge): on a mesh without self-intersections, a closer face
        # through it would cut face t.
        d2_min = 0.0
        if cand_feature[t] == mg.FACE:
            d2_min = cand_d2[t] - 2.0 * tol * math.sqrt(cand_d2[t])
        for s in range(n):
            first = cand_d2[s] < cand_d2[t] or (
                cand_d2[s] == cand_d2[t] and cand_face[s] < cand_face[t])
            if first and cand_d2[s] >= d2_min and _on_face(
                    cand_q[t, 0], cand_q[t, 1], cand_q[t, 2], vertices, faces, normals, spheres,
                    cand_face[s], tol):
                keep[t] = False
                break
    return n


@njit(cache=True)
def advance_poses(motion, dt_s):
    """Move every mesh frame for `dt_s` at its constant linear and angular velocity (in place)."""
    position, quaternion, rotation, linear_velocity, angular_velocity = motion
    for k in range(position.shape[0]):
        for a in range(3):
            position[k, a] += linear_velocity[k, a] * dt_s
        quaternion[k, :] = mg.integrate_quaternion(quaternion[k], angular_velocity[k], dt_s)
        rotation[k, :, :] = mg.rotation_matrix(quaternion[k])


@njit(cache=True, parallel=True)
def mesh_forces(position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg, material_id,
                active, pair_params, dt_s, geometry, motion, history, wrench, force_N, torque_Nm,
                contact_count, overlap_ratio):
    """Add the contacts of every active particle with every mesh (loop over i, write row i).

    Args:
        position_m, velocity_mps, angular_velocity_radps: [n, 3] state (velocities at the half
            step of velocity Verlet), m, m/s, rad/s.
        radius_m, mass_kg: [n]. material_id: [n] int. active: [n] bool (others are skipped).
        pair_params: [M, M, N_PAIR_PARAMS] table of ``dem.materials``.
        dt_s: time step, s.
        geometry, motion, history, wrench: the tuples of a :class:`MeshSet` (updated in place:
            history, and ``wrench`` = (partial[chunks, K, 6], sum[K, 6], evaluations[1]) which
            gains this evaluation's wrench of the particles on each mesh: force, N, and torque
            about the mesh frame origin, N m, world frame).
        force_N, torque_Nm: [n, 3] accumulators, added to (torque about the particle centre).
        contact_count: [n] int32, incremented by the mesh contacts.
        overlap_ratio: [n], raised to the largest mesh overlap / radius.
    """
    grid_origin, cell_m, dims, cell_base, cell_start = geometry[4:9]
    center_b, bound_radius, max_bin = geometry[10], geometry[11], geometry[14]
    position, rotation = motion[0], motion[2]
    slots_in_use = history[0]
    partial, wrench_sum, evaluations = wrench
    n = position_m.shape[0]
    n_mesh = position.shape[0]
    center_w = np.empty((n_mesh, 3))
    for m in range(n_mesh):
        for a in range(3):
            center_w[m, a] = position[m, a] + (rotation[m, a, 0] * center_b[m, 0]
                                               + rotation[m, a, 1] * center_b[m, 1]
                                               + rotation[m, a, 2] * center_b[m, 2])
    n_chunks = (n + CHUNK - 1) // CHUNK
    # Work space of every chunk, allocated once per call (an allocation per chunk costs more
    # than culling its particles).
    cand_face = np.empty((n_chunks, max_bin), dtype=np.int64)
    cand_q = np.empty((n_chunks, max_bin, 3))
    cand_d2 = np.empty((n_chunks, max_bin))
    cand_feature = np.empty((n_chunks, max_bin), dtype=np.int64)
    keep = np.empty((n_chunks, max_bin), dtype=np.bool_)
    claimed = np.empty((n_chunks, N_SLOTS), dtype=np.bool_)
    new_slot = np.empty((n_chunks, 3, N_SLOTS, 3))
    spring = np.empty((n_chunks, 2, 3))
    for c in prange(n_chunks):
        scratch = (cand_face[c], cand_q[c], cand_d2[c], cand_feature[c], keep[c])
        slots = (claimed[c], new_slot[c, 0], new_slot[c, 1], new_slot[c, 2])
        springs = (spring[c, 0], spring[c, 1])
        for m in range(n_mesh):
            for a in range(6):
                partial[c, m, a] = 0.0
        for i in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            if not active[i]:
                continue
            for m in range(n_mesh):
                # Cull by the bounding sphere, then by the bin of the centre in the mesh frame
                # (x_b = Rᵀ (x - origin)): written out here, as a call per particle costs more
                # in reference counting than the test itself.
                dx = position_m[i, 0] - center_w[m, 0]
                dy = position_m[i, 1] - center_w[m, 1]
                dz = position_m[i, 2] - center_w[m, 2]
                cell = -1
                bx = by = bz = 0.0
                reach = bound_radius[m] + radius_m[i]
                if dx * dx + dy * dy + dz * dz <= reach * reach:
                    px = position_m[i, 0] - position[m, 0]
                    py = position_m[i, 1] - position[m, 1]
                    pz = position_m[i, 2] - position[m, 2]
                    bx = rotation[m, 0, 0] * px + rotation[m, 1, 0] * py + rotation[m, 2, 0] * pz
                    by = rotation[m, 0, 1] * px + rotation[m, 1, 1] * py + rotation[m, 2, 1] * pz
                    bz = rotation[m, 0, 2] * px + rotation[m, 1, 2] * py + rotation[m, 2, 2] * pz
                    gi = int(math.floor((bx - grid_origin[m, 0]) / cell_m[m]))
                    gj = int(math.floor((by - grid_origin[m, 1]) / cell_m[m]))
                    gk = int(math.floor((bz - grid_origin[m, 2]) / cell_m[m]))
                    if (0 <= gi < dims[m, 0] and 0 <= gj < dims[m, 1] and 0 <= gk < dims[m, 2]):
                        cell = cell_base[m] + (gi * dims[m, 1] + gj) * dims[m, 2] + gk
                        if cell_start[cell] == cell_start[cell + 1]:
                            cell = -1
                if cell < 0:
                    if slots_in_use[m, i] > 0:
                        _clear_history(history, m, i)
                    continue
                _particle_mesh(i, m, c, cell, bx, by, bz, position_m, velocity_mps,
                               angular_velocity_radps, radius_m, mass_kg, material_id,
                               pair_params, dt_s, geometry, motion, history, partial, force_N,
                               torque_Nm, contact_count, overlap_ratio, scratch, slots, springs)
    for c in range(n_chunks):  # fixed order: the same sum on any number of threads
        for m in range(n_mesh):
            for a in range(6):
                wrench_sum[m, a] += partial[c, m, a]
    evaluations[0] += 1


@njit(cache=True)
def _particle_mesh(i, m, c, cell, bx, by, bz, position_m, velocity_mps, angular_velocity_radps,
                   radius_m, mass_kg,
                   material_id, pair_params, dt_s, geometry, motion, history, partial, force_N,
                   torque_Nm, contact_count, overlap_ratio, scratch, slots, springs):
    """Contacts of particle i (centre bx, by, bz in the frame of mesh m, in bin `cell`) with
    mesh m: forces on i, reaction into partial[c, m]."""
    vertices, faces, normals, spheres = geometry[:4]
    cell_start, cell_faces = geometry[8:10]
    wall_material, tol = geometry[12:14]
    position, _, rotation, v_origin, omega_wall = motion
    hist_count, hist_normal, hist_shear, hist_roll = history
    cand_face, cand_q, cand_d2, _, keep = scratch
    claimed, new_normal, new_shear, new_roll = slots
    shear, roll = springs
    r = radius_m[i]
    px = position_m[i, 0] - position[m, 0]
    py = position_m[i, 1] - position[m, 1]
    pz = position_m[i, 2] - position[m, 2]
    n_cand = particle_contacts(bx, by, bz, r, cell, tol[m], vertices, faces, normals, spheres,
                               cell_start, cell_faces, scratch)
    if n_cand == 0:
        if hist_count[m, i] > 0:
            _clear_history(history, m, i)
        return
    mat_i = material_id[i]
    mat_w = wall_material[m]
    wx = angular_velocity_radps[i, 0]
    wy = angular_velocity_radps[i, 1]
    wz = angular_velocity_radps[i, 2]
    ox, oy, oz = omega_wall[m, 0], omega_wall[m, 1], omega_wall[m, 2]
    for s in range(N_SLOTS):
        claimed[s] = False
    fxi = fyi = fzi = txi = tyi = tzi = 0.0
    n_kept = 0
    worst = overlap_ratio[i]
    for k in range(n_cand):
        if not keep[k]:
            continue
        d = math.sqrt(cand_d2[k])
        if d > 0.0:
            nbx = (bx - cand_q[k, 0]) / d
            nby = (by - cand_q[k, 1]) / d
            nbz = (bz - cand_q[k, 2]) / d
        else:
            f = cand_face[k]
            nbx, nby, nbz = normals[f, 0], normals[f, 1], normals[f, 2]
        slot = _match_slot(hist_normal, m, i, claimed, nbx, nby, nbz)
        # World frame normal and springs (stored in the mesh frame; zero for a new contact).
        nx = rotation[m, 0, 0] * nbx + rotation[m, 0, 1] * nby + rotation[m, 0, 2] * nbz
        ny = rotation[m, 1, 0] * nbx + rotation[m, 1, 1] * nby + rotation[m, 1, 2] * nbz
        nz = rotation[m, 2, 0] * nbx + rotation[m, 2, 1] * nby + rotation[m, 2, 2] * nbz
        for a in range(3):
            shear[a] = 0.0
            roll[a] = 0.0
            if slot >= 0:
                for b in range(3):
                    shear[a] += rotation[m, a, b] * hist_shear[m, i, slot, b]
                    roll[a] += rotation[m, a, b] * hist_roll[m, i, slot, b]
        # Particle material point at c = x_i - R_i n against the wall's rigid motion
        # v_wall(c) = v_origin + Ω × (c - origin) (conventions of dem.contact).
        rx = px - r * nx
        ry = py - r * ny
        rz = pz - r * nz
        vrx = (velocity_mps[i, 0] - r * (wy * nz - wz * ny) - v_origin[m, 0]
               - (oy * rz - oz * ry))
        vry = (velocity_mps[i, 1] - r * (wz * nx - wx * nz) - v_origin[m, 1]
               - (oz * rx - ox * rz))
        vrz = (velocity_mps[i, 2] - r * (wx * ny - wy * nx) - v_origin[m, 2]
               - (ox * ry - oy * rx))
        overlap = r - d
        fx, fy, fz, mx, my, mz = contact_force(
            overlap, (nx, ny, nz), (vrx, vry, vrz), (wx - ox, wy - oy, wz - oz), r, mass_kg[i],
            r, pair_params[mat_i, mat_w], shear, roll, dt_s)
        fxi += fx
        fyi += fy
        fzi += fz
        # Torque about the centre: (-R_i n) × F plus the rolling torque.
        txi += mx - r * (ny * fz - nz * fy)
        tyi += my - r * (nz * fx - nx * fz)
        tzi += mz - r * (nx * fy - ny * fx)
        n_kept += 1
        worst = max(worst, overlap / r)
        if slot < 0:
            slot = _free_slot(hist_normal, m, i, claimed)
        if slot >= 0:  # else more than N_SLOTS distinct contacts: this one has no memory
            claimed[slot] = True
            new_normal[slot, 0] = nbx
            new_normal[slot, 1] = nby
            new_normal[slot, 2] = nbz
            for a in range(3):
                new_shear[slot, a] = (rotation[m, 0, a] * shear[0] + rotation[m, 1, a] * shear[1]
                                      + rotation[m, 2, a] * shear[2])
                new_roll[slot, a] = (rotation[m, 0, a] * roll[0] + rotation[m, 1, a] * roll[1]
                                     + rotation[m, 2, a] * roll[2])
    n_slots = 0
    for s in range(N_SLOTS):
        if claimed[s]:
            n_slots += 1
        for a in range(3):
            hist_normal[m, i, s, a] = new_normal[s, a] if claimed[s] else 0.0
            hist_shear[m, i, s, a] = new_shear[s, a] if claimed[s] else 0.0
            hist_roll[m, i, s, a] = new_roll[s, a] if claimed[s] else 0.0
    hist_count[m, i] = n_slots
    force_N[i, 0] += fxi
    force_N[i, 1] += fyi
    force_N[i, 2] += fzi
    torque_Nm[i, 0] += txi
    torque_Nm[i, 1] += tyi
    torque_Nm[i, 2] += tzi
    contact_count[i] += n_kept
    overlap_ratio[i] = worst
    # Reaction on the mesh, conserving angular momentum about its origin whatever contact point
    # the law used: τ_mesh = -((x_i - origin) × F_i + τ_i).
    partial[c, m, 0] -= fxi
    partial[c, m, 1] -= fyi
    partial[c, m, 2] -= fzi
    partial[c, m, 3] -= py * fzi - pz * fyi + txi
    partial[c, m, 4] -= pz * fxi - px * fzi + tyi
    partial[c, m, 5] -= px * fyi - py * fxi + tzi


@njit(cache=True)
def _match_slot(hist_normal, m, i, claimed, nx, ny, nz):
    """Unclaimed slot whose stored normal is within MATCH_COSINE of (nx, ny, nz), or -1."""
    slot = -1
    best = MATCH_COSINE
    for s in range(N_SLOTS):
        if claimed[s]:
            continue
        cos = (hist_normal[m, i, s, 0] * nx + hist_normal[m, i, s, 1] * ny
               + hist_normal[m, i, s, 2] * nz)
        if cos > best:
            best = cos
            slot = s
    return slot


@njit(cache=True)
def _free_slot(hist_normal, m, i, claimed):
    """First unclaimed slot that held no contact in the last step, or -1."""
    for s in range(N_SLOTS):
        if not claimed[s] and hist_normal[m, i, s, 0] == 0.0 and (
                hist_normal[m, i, s, 1] == 0.0 and hist_normal[m, i, s, 2] == 0.0):
            return s
    return -1


@njit(cache=True)
def _clear_history(history, m, i):
    """Forget all contacts of particle i with mesh m."""
    hist_count, hist_normal, hist_shear, hist_roll = history
    hist_count[m, i] = 0
    for s in range(N_SLOTS):
        for a in range(3):
            hist_normal[m, i, s, a] = 0.0
            hist_shear[m, i, s, a] = 0.0
            hist_roll[m, i, s, a] = 0.0


class MeshWall:
    """A rigid triangle mesh in its own frame, its faces binned, with its motion and contacts.

    For one mesh driven from Python (``Simulation`` today) use the methods here: they run the
    kernels on a one-mesh :class:`MeshSet` (``set``). To put several meshes in one kernel call
    (or in a compiled step loop), build a :class:`MeshSet` of the walls instead.

    Args:
        name: wall name (``Simulation.set_mesh_motion`` / ``mesh_wrench``; error messages).
        vertices_m: float64[V,3] vertices in the mesh's own frame (m).
        faces: int[F,3] vertex indices.
        material_id: row of the pair table for the mesh material.
        reach_m: largest particle radius that will touch the mesh (m); faces are binned for it.
        cell_m: bin edge (m); default reach_m.
    """

    def __init__(self, name: str, vertices_m: np.ndarray, faces: np.ndarray, material_id: int,
                 reach_m: float, cell_m: float | None = None):
        path = f"walls.{name}"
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
        corners = vertices[faces]
        normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        length = np.linalg.norm(normals, axis=1)
        self.face_normals = normals / np.where(length > 0, length, 1.0)[:, None]
        centroid = corners.mean(axis=1)
        extent = np.linalg.norm(corners - centroid[:, None, :], axis=2).max(axis=1)
        self.face_spheres = np.column_stack([centroid, extent])
        self.center_b = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
        self.bound_radius_m = float(np.linalg.norm(vertices - self.center_b, axis=1).max())
        self.tolerance_m = ON_FACE_TOLERANCE * max(self.bound_radius_m, 1e-12)
        self.cell_request_m = cell_m
        self.bin(float(reach_m))
        self.set = MeshSet([self])

    @classmethod
    def from_trimesh(cls, name: str, mesh: trimesh.Trimesh, material_id: int, reach_m: float,
                     cell_m: float | None = None) -> "MeshWall":
        """Wall from a trimesh mesh in its own frame (e.g. from ``dem.geometry``); shared
        vertices are merged so that neighbouring faces meet exactly."""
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
            raise InputError(f"walls.{name}.file", f"cannot read {str(path)!r}: {error}") from None
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise InputError(f"walls.{name}.file", f"{str(path)!r} holds no triangles")
        mesh.apply_scale(scale_to_m)
        return cls.from_trimesh(name, mesh, material_id, reach_m, cell_m)

    def bin(self, reach_m: float) -> None:
        """(Re)bin the faces for spheres of radius up to `reach_m` (m)."""
        self.reach_m = reach_m
        cell = self.cell_request_m if self.cell_request_m else reach_m
        self.grid = mg.bin_faces(self.vertices_m, self.faces, reach_m, cell)
        self.max_bin = max(int(np.diff(self.grid[3]).max()), 1)

    def set_motion(self, position_m, quaternion_wxyz, linear_velocity_mps,
                   angular_velocity_radps) -> None:
        """Pose and twist of the mesh frame (``MeshSet.set_motion``)."""
        self.set.set_motion(self.name, position_m, quaternion_wxyz, linear_velocity_mps,
                            angular_velocity_radps)

    def advance_pose(self, dt_s: float) -> None:
        """Move the frame for `dt_s` with its twist."""
        self.set.advance(dt_s)

    def add_forces(self, position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg,
                   material_id, pair_params, dt_s, force_N, torque_Nm, max_radius_m=None,
                   active=None, contact_count=None, overlap_ratio=None):
        """Add this mesh's contacts to the particle accumulators (``MeshSet.add_forces``).

        `active` (default: all), `contact_count` and `overlap_ratio` are optional here.

        Returns:
            (force_N[3], torque_Nm[3]) of the particles on the mesh in this evaluation, world
            frame, torque about the mesh frame origin.
        """
        n = len(radius_m)
        wrench = self.set.add_forces(
            position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg, material_id,
            np.ones(n, np.bool_) if active is None else active, pair_params, dt_s, force_N,
            torque_Nm, np.zeros(n, np.int32) if contact_count is None else contact_count,
            np.zeros(n) if overlap_ratio is None else overlap_ratio, max_radius_m)
        return wrench[0, :3].copy(), wrench[0, 3:].copy()

    def reset_wrench(self) -> None:
        """Forget the wrench summed so far."""
        self.set.reset_wrench()

    def mean_wrench(self) -> tuple[np.ndarray, np.ndarray]:
        """Wrench on the mesh averaged over the evaluations since ``reset_wrench``."""
        return self.set.mean_wrench(self.name)

    def contacts(self, position_m, radius_m) -> list:
        """Distinct contacts of spheres with the mesh at its pose (``MeshSet.contacts``)."""
        return self.set.contacts(self.name, position_m, radius_m)

    def checkpoint(self) -> dict[str, np.ndarray]:
        """Arrays for an exact resume (``MeshSet.checkpoint``)."""
        return self.set.checkpoint()

    def restore(self, data: dict[str, np.ndarray]) -> None:
        """Inverse of ``checkpoint``."""
        self.set.restore(data)


def _stack(arrays: list[np.ndarray], empty_shape: tuple, dtype) -> np.ndarray:
    """Concatenate along axis 0 (an empty array of `empty_shape` when there are none)."""
    if not arrays:
        return np.zeros(empty_shape, dtype=dtype)
    return np.ascontiguousarray(np.concatenate(arrays), dtype=dtype)


class MeshSet:
    """Mesh walls packed for the kernels, with their motion, contact history and wrench.

    Args:
        walls: the walls, in the order of their index k (names must be unique).

    Attributes (the kernels' tuples, updated in place):
        geometry: (vertices[V,3], faces[F,3], normals[F,3], spheres[F,4], grid_origin[K,3],
            cell_m[K], dims[K,3], cell_base[K+1], cell_start[C+K], cell_faces[L],
            center_b[K,3], bound_radius[K], material[K], tol[K], max_bin), mesh frames, m;
            faces, cells and vertex indices of all meshes concatenated.
        motion: (position_m[K,3], quaternion_wxyz[K,4], rotation[K,3,3],
            linear_velocity_mps[K,3], angular_velocity_radps[K,3]), world frame.
        history: (slots_in_use[K,n], normal[K,n,S,3], shear_m[K,n,S,3], roll_Nm[K,n,S,3]);
            sized by ``ensure_particles``.
        wrench: (partial[chunks,K,6], sum[K,6], evaluations[1]).
    """

    def __init__(self, walls: list[MeshWall]):
        names = [w.name for w in walls]
        if len(set(names)) != len(names):
            raise InputError("walls", f"mesh names must be unique, got {names}")
        self.names = names
        self.walls = list(walls)
        self.pack()
        k = len(walls)
        identity = np.tile([1.0, 0.0, 0.0, 0.0], (k, 1))
        self.motion = (np.zeros((k, 3)), identity, np.tile(np.eye(3), (k, 1, 1)),
                       np.zeros((k, 3)), np.zeros((k, 3)))
        self.history = None
        self.wrench = (np.zeros((0, k, 6)), np.zeros((k, 6)), np.zeros(1, np.int64))
        self.ensure_particles(0)

    def pack(self) -> None:
        """(Re)build ``geometry`` from the walls (after a ``MeshWall.bin``)."""
        walls, k = self.walls, len(self.walls)
        v_base = np.cumsum([0] + [len(w.vertices_m) for w in walls])
        f_base = np.cumsum([0] + [len(w.faces) for w in walls])
        l_base = np.cumsum([0] + [len(w.grid[4]) for w in walls])
        self.geometry = (
            _stack([w.vertices_m for w in walls], (0, 3), np.float64),
            _stack([w.faces + v_base[j] for j, w in enumerate(walls)], (0, 3), np.int64),
            _stack([w.face_normals for w in walls], (0, 3), np.float64),
            _stack([w.face_spheres for w in walls], (0, 4), np.float64),
            np.array([w.grid[0] for w in walls], dtype=np.float64).reshape(k, 3),
            np.array([w.grid[1] for w in walls], dtype=np.float64),
            np.array([w.grid[2] for w in walls], dtype=np.int64).reshape(k, 3),
            np.cumsum([0] + [len(w.grid[3]) for w in walls]).astype(np.int64),
            _stack([w.grid[3] + l_base[j] for j, w in enumerate(walls)], (0,), np.int64),
            _stack([w.grid[4] + f_base[j] for j, w in enumerate(walls)], (0,), np.int64),
            np.array([w.center_b for w in walls], dtype=np.float64).reshape(k, 3),
            np.array([w.bound_radius_m for w in walls], dtype=np.float64),
            np.array([w.material_id for w in walls], dtype=np.int64),
            np.array([w.tolerance_m for w in walls], dtype=np.float64),
            max([w.max_bin for w in walls], default=1),
        )

    def ensure_particles(self, n_particles: int, max_radius_m: float = 0.0) -> None:
        """Size the history for `n_particles` (cleared if the size changes) and rebin walls
        binned for less than `max_radius_m`."""
        stale = [w for w in self.walls if w.reach_m < max_radius_m]
        for wall in stale:
            wall.bin(max_radius_m)
        if stale:
            self.pack()
        k = len(self.walls)
        if self.history is None or self.history[0].shape[1] != n_particles:
            self.history = (np.zeros((k, n_particles), np.int64),
                            np.zeros((k, n_particles, N_SLOTS, 3)),
                            np.zeros((k, n_particles, N_SLOTS, 3)),
                            np.zeros((k, n_particles, N_SLOTS, 3)))
            n_chunks = (n_particles + CHUNK - 1) // CHUNK
            self.wrench = (np.zeros((n_chunks, k, 6)),) + self.wrench[1:]

    def index(self, name: str) -> int:
        """Index k of the mesh called `name`; InputError listing the names if unknown."""
        if name not in self.names:
            raise InputError("mesh", f"no mesh called {name!r}; meshes: {', '.join(self.names)}")
        return self.names.index(name)

    def set_motion(self, name: str, position_m, quaternion_wxyz, linear_velocity_mps,
                   angular_velocity_radps) -> None:
        """Pose (frame origin, quaternion w,x,y,z: MuJoCo order) and twist of a mesh, world frame.

        `linear_velocity_mps` is the velocity of the frame origin: a mesh point p moves with
        v_origin + ω × (p - origin). The mesh keeps this twist until the next call.
        """
        k = self.index(name)
        values = [np.asarray(v, dtype=np.float64) for v in
                  (position_m, quaternion_wxyz, linear_velocity_mps, angular_velocity_radps)]
        keys = ("position_m", "quaternion_wxyz", "linear_velocity_mps", "angular_velocity_radps")
        for value, key, size in zip(values, keys, (3, 4, 3, 3)):
            if value.shape != (size,) or not np.all(np.isfinite(value)):
                raise InputError(f"mesh {name!r}.{key}",
                                 f"{value.tolist()!r}; expected {size} finite numbers")
        if not np.linalg.norm(values[1]) > 0:
            raise InputError(f"mesh {name!r}.quaternion_wxyz", "zero quaternion")
        position, quaternion, rotation, linear, angular = self.motion
        position[k] = values[0]
        quaternion[k] = values[1] / np.linalg.norm(values[1])
        rotation[k] = mg.rotation_matrix(quaternion[k])
        linear[k] = values[2]
        angular[k] = values[3]

    def advance(self, dt_s: float) -> None:
        """Move all meshes for `dt_s` with their twist (``advance_poses``)."""
        advance_poses(self.motion, dt_s)

    def add_forces(self, position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg,
                   material_id, active, pair_params, dt_s, force_N, torque_Nm, contact_count,
                   overlap_ratio, max_radius_m=None) -> np.ndarray:
        """``mesh_forces`` on these meshes; returns this evaluation's wrench float64[K, 6].

        `max_radius_m`: largest particle radius if known (else computed, O(n)).
        """
        r_max = float(np.max(radius_m, initial=0.0)) if max_radius_m is None else max_radius_m
        self.ensure_particles(len(radius_m), r_max)
        before = self.wrench[1].copy()
        mesh_forces(position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg,
                    material_id, active, pair_params, dt_s, self.geometry, self.motion,
                    self.history, self.wrench, force_N, torque_Nm, contact_count, overlap_ratio)
        return self.wrench[1] - before

    def reset_wrench(self) -> None:
        """Forget the wrench summed so far (call at the start of ``Simulation.step``)."""
        self.wrench[1][:] = 0.0
        self.wrench[2][:] = 0

    def mean_wrench(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(force_N[3], torque_Nm[3]) of the particles on mesh `name`, averaged over the force
        evaluations since ``reset_wrench``; world frame, torque about the mesh frame origin."""
        mean = self.wrench[1][self.index(name)] / max(int(self.wrench[2][0]), 1)
        return mean[:3].copy(), mean[3:].copy()

    def world_vertices(self, name: str) -> np.ndarray:
        """Vertices float64[V,3] of mesh `name` at its current pose, world frame (m)."""
        k = self.index(name)
        return self.walls[k].vertices_m @ self.motion[2][k].T + self.motion[0][k]

    def contacts(self, name: str, position_m, radius_m) -> list:
        """Distinct contacts of spheres with mesh `name` at its pose (inspection and tests).

        Returns:
            list over spheres of lists of (face, feature, closest_point_world_m[3], overlap_m).
        """
        k = self.index(name)
        origin, rotation = self.motion[0][k], self.motion[2][k]
        size = self.geometry[-1]
        scratch = (np.empty(size, np.int64), np.empty((size, 3)), np.empty(size),
                   np.empty(size, np.int64), np.empty(size, np.bool_))
        vertices, faces, normals, spheres, grid_origin, cell_m, dims, cell_base, cell_start, \
            cell_faces, _, _, _, tol, _ = self.geometry
        first_face = sum(len(w.faces) for w in self.walls[:k])
        found = []
        for p, r in zip(np.atleast_2d(position_m), np.atleast_1d(radius_m)):
            pb = rotation.T @ (np.asarray(p, dtype=np.float64) - origin)
            cell = cell_index(pb[0], pb[1], pb[2], k, grid_origin, cell_m, dims, cell_base)
            n = 0 if cell < 0 else particle_contacts(
                pb[0], pb[1], pb[2], float(r), cell, tol[k], vertices, faces, normals, spheres,
                cell_start, cell_faces, scratch)
            face, q, d2, feature, keep = scratch
            found.append([(int(face[j]) - first_face, int(feature[j]), rotation @ q[j] + origin,
                           float(r) - math.sqrt(d2[j])) for j in range(n) if keep[j]])
        return found

    def checkpoint(self) -> dict[str, np.ndarray]:
        """Arrays for an exact resume: motion, history, wrench sums."""
        arrays = {f"mesh_motion_{j}": a for j, a in enumerate(self.motion)}
        arrays.update({f"mesh_history_{j}": a for j, a in enumerate(self.history)})
        arrays.update({f"mesh_wrench_{j}": a for j, a in enumerate(self.wrench[1:], start=1)})
        return {key: value.copy() for key, value in arrays.items()}

    def restore(self, data: dict[str, np.ndarray]) -> None:
        """Inverse of ``checkpoint`` (copies into the arrays, sized as in the checkpoint)."""
        self.ensure_particles(data["mesh_history_0"].shape[1])
        groups = (("mesh_motion_", self.motion, 0), ("mesh_history_", self.history, 0),
                  ("mesh_wrench_", self.wrench, 1))
        for prefix, arrays, first in groups:
            for j in range(first, len(arrays)):
                arrays[j][...] = data[f"{prefix}{j}"]
