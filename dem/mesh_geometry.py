"""Triangle-mesh geometry kernels: closest point on a triangle, rigid poses, body-frame cell bins.

The closest-point routine is Ericson's Voronoi-region walk (Real-Time Collision Detection, 2005,
§5.1.5); it also reports which feature (face, edge or vertex) holds the closest point.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FACE = 0
"""Feature code: the closest point lies inside the triangle."""
EDGE_AB, EDGE_BC, EDGE_CA = 1, 2, 3
"""Feature codes: the closest point lies on an edge (vertices a-b, b-c, c-a)."""
VERTEX_A, VERTEX_B, VERTEX_C = 4, 5, 6
"""Feature codes: the closest point is a vertex."""

MAX_CELLS = 2_000_000
"""Upper bound on the number of bins of one mesh grid; the cell size grows to respect it."""


@njit(cache=True)
def closest_point_on_triangle(px, py, pz, a, b, c):
    """Closest point of triangle (a, b, c) to point p, and the feature that holds it.

    Args:
        px, py, pz: the query point (m).
        a, b, c: triangle vertices, float64[3] each (m).

    Returns:
        (qx, qy, qz, feature): the closest point (m) and its feature code (FACE, EDGE_*, VERTEX_*).
        A degenerate triangle (zero area) is handled: the result is then an edge or vertex point.
    """
    return _closest_point(px, py, pz, a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2])


@njit(cache=True, inline="always")
def closest_point_on_face(px, py, pz, vertices, faces, f):
    """``closest_point_on_triangle`` for face f of a mesh (vertices [V,3], faces [F,3])."""
    ia, ib, ic = faces[f, 0], faces[f, 1], faces[f, 2]
    return _closest_point(px, py, pz, vertices[ia, 0], vertices[ia, 1], vertices[ia, 2],
                          vertices[ib, 0], vertices[ib, 1], vertices[ib, 2],
                          vertices[ic, 0], vertices[ic, 1], vertices[ic, 2])


@njit(cache=True)
def _closest_point(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Scalar core of ``closest_point_on_triangle`` (no arrays: nothing to reference-count)."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, VERTEX_A
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz, VERTEX_B
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return ax + t * abx, ay + t * aby, az + t * abz, EDGE_AB
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz, VERTEX_C
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return ax + t * acx, ay + t * acy, az + t * acz, EDGE_CA
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return (
            bx + t * (cx - bx),
            by + t * (cy - by),
            bz + t * (cz - bz),
            EDGE_BC,
        )
    denom = va + vb + vc
    if denom <= 0.0:  # degenerate (zero-area) triangle that slipped past the region tests
        t = max(0.0, min(1.0, d1 / max(abx * abx + aby * aby + abz * abz, 1e-300)))
        return ax + t * abx, ay + t * aby, az + t * abz, EDGE_AB
    v = vb / denom
    w = vc / denom
    return (
        ax + abx * v + acx * w,
        ay + aby * v + acy * w,
        az + abz * v + acz * w,
        FACE,
    )


@njit(cache=True)
def rotation_matrix(quaternion_wxyz):
    """Rotation matrix float64[3,3] of a quaternion (w, x, y, z), MuJoCo order.

    The quaternion is normalised first; body-to-world: ``x_world = R @ x_body + position``.
    """
    norm = math.sqrt(quaternion_wxyz[0] ** 2 + quaternion_wxyz[1] ** 2
                     + quaternion_wxyz[2] ** 2 + quaternion_wxyz[3] ** 2)
    w = quaternion_wxyz[0] / norm
    x = quaternion_wxyz[1] / norm
    y = quaternion_wxyz[2] / norm
    z = quaternion_wxyz[3] / norm
    out = np.empty((3, 3))
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - w * z)
    out[0, 2] = 2.0 * (x * z + w * y)
    out[1, 0] = 2.0 * (x * y + w * z)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - w * x)
    out[2, 0] = 2.0 * (x * z - w * y)
    out[2, 1] = 2.0 * (y * z + w * x)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return out


@njit(cache=True)
def integrate_quaternion(quaternion_wxyz, angular_velocity_radps, dt_s):
    """Unit quaternion after turning for `dt_s` at constant world-frame angular velocity (exact).

    q(t + dt) = exp(ω dt / 2) ⊗ q(t), with ω in the world frame (left multiplication).
    """
    wx, wy, wz = angular_velocity_radps[0], angular_velocity_radps[1], angular_velocity_radps[2]
    rate = math.sqrt(wx * wx + wy * wy + wz * wz)
    w, x, y, z = quaternion_wxyz[0], quaternion_wxyz[1], quaternion_wxyz[2], quaternion_wxyz[3]
    out = np.empty(4)
    if rate * dt_s == 0.0:
        out[0], out[1], out[2], out[3] = w, x, y, z
    else:
        s = math.sin(0.5 * rate * dt_s) / rate
        rw, rx, ry, rz = math.cos(0.5 * rate * dt_s), wx * s, wy * s, wz * s
        out[0] = rw * w - rx * x - ry * y - rz * z
        out[1] = rw * x + rx * w + ry * z - rz * y
        out[2] = rw * y - rx * z + ry * w + rz * x
        out[3] = rw * z + rx * y - ry * x + rz * w
    norm = math.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2 + out[3] ** 2)
    for a in range(4):
        out[a] /= norm
    return out


@njit(cache=True)
def _cell_range(lo, hi, origin, cell_m, dims, axis):
    """Index range [first, last] of the cells of `axis` overlapping the interval [lo, hi]."""
    first = int(math.floor((lo - origin[axis]) / cell_m))
    last = int(math.floor((hi - origin[axis]) / cell_m))
    return max(first, 0), min(last, dims[axis] - 1)


@njit(cache=True)
def _bin_pass(vertices, faces, origin, cell_m, dims, reach_m, cell_start, cell_faces, fill):
    """Count (fill=False) or write (fill=True) every (cell, face) pair within reach of the cell."""
    half_diag = 0.5 * math.sqrt(3.0) * cell_m
    limit2 = (reach_m + half_diag) ** 2
    cursor = cell_start.copy()
    for f in range(faces.shape[0]):
        a = vertices[faces[f, 0]]
        b = vertices[faces[f, 1]]
        c = vertices[faces[f, 2]]
        lo = np.minimum(np.minimum(a, b), c) - reach_m
        hi = np.maximum(np.maximum(a, b), c) + reach_m
        i0, i1 = _cell_range(lo[0], hi[0], origin, cell_m, dims, 0)
        j0, j1 = _cell_range(lo[1], hi[1], origin, cell_m, dims, 1)
        k0, k1 = _cell_range(lo[2], hi[2], origin, cell_m, dims, 2)
        for i in range(i0, i1 + 1):
            cx = origin[0] + (i + 0.5) * cell_m
            for j in range(j0, j1 + 1):
                cy = origin[1] + (j + 0.5) * cell_m
                for k in range(k0, k1 + 1):
                    cz = origin[2] + (k + 0.5) * cell_m
                    qx, qy, qz, _ = closest_point_on_triangle(cx, cy, cz, a, b, c)
                    if (qx - cx) ** 2 + (qy - cy) ** 2 + (qz - cz) ** 2 > limit2:
                        continue
                    cell = (i * dims[1] + j) * dims[2] + k
                    if fill:
                        cell_faces[cursor[cell]] = f
                        cursor[cell] += 1
                    else:
                        cell_start[cell + 1] += 1


def bin_faces(
    vertices_m: np.ndarray, faces: np.ndarray, reach_m: float, cell_m: float
) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray]:
    """Bin the faces of a mesh in a uniform grid of its own frame (compressed sparse rows).

    Cell c lists every face that comes within `reach_m` of some point of the cell, so a sphere
    of radius <= `reach_m` whose centre lies in cell c can only touch faces listed in c: one cell
    is looked up per particle. The grid covers the mesh bounding box grown by `reach_m`.

    Args:
        vertices_m: float64[V,3] vertices in the mesh frame (m).
        faces: int64[F,3] vertex indices.
        reach_m: contact range, the largest particle radius (m).
        cell_m: requested cell edge (m); enlarged if the grid would exceed MAX_CELLS.

    Returns:
        (origin_m float64[3], cell_m, dims int64[3], cell_start int64[C+1], cell_faces int64[K]).
    """
    lo = vertices_m.min(axis=0) - reach_m
    hi = vertices_m.max(axis=0) + reach_m
    extent = hi - lo
    while np.prod(np.ceil(extent / cell_m) + 1) > MAX_CELLS:
        cell_m *= 1.25
    dims = np.maximum(np.ceil(extent / cell_m).astype(np.int64), 1)
    n_cells = int(np.prod(dims))
    cell_start = np.zeros(n_cells + 1, dtype=np.int64)
    cell_faces = np.zeros(0, dtype=np.int64)
    _bin_pass(vertices_m, faces, lo, cell_m, dims, reach_m, cell_start, cell_faces, False)
    np.cumsum(cell_start, out=cell_start)
    cell_faces = np.empty(int(cell_start[-1]), dtype=np.int64)
    _bin_pass(vertices_m, faces, lo, cell_m, dims, reach_m, cell_start, cell_faces, True)
    return lo, float(cell_m), dims, cell_start, cell_faces
