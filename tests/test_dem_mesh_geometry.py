"""Closest point on a triangle, poses and face binning of dem.mesh_geometry."""

import numpy as np
import pytest

from dem import mesh_geometry as mg


def _dense_samples(a, b, c, n):
    """Points of triangle (a, b, c) on a barycentric lattice of n intervals per edge."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    keep = i + j <= n
    u, v = i[keep] / n, j[keep] / n
    return a + u[:, None] * (b - a) + v[:, None] * (c - a)


def test_closest_point_matches_dense_sampling_on_random_triangles():
    rng = np.random.default_rng(1)
    n = 300
    for _ in range(60):
        a, b, c = rng.normal(size=(3, 3))
        samples = _dense_samples(a, b, c, n)
        # The lattice spacing bounds how far the best sample can be from the true closest point.
        spacing = max(np.linalg.norm(b - a), np.linalg.norm(c - a), np.linalg.norm(c - b)) / n
        for p in rng.normal(scale=2.0, size=(8, 3)):
            qx, qy, qz, feature = mg.closest_point_on_triangle(p[0], p[1], p[2], a, b, c)
            q = np.array([qx, qy, qz])
            d_kernel = np.linalg.norm(p - q)
            d_samples = np.linalg.norm(samples - p, axis=1)
            # q lies on the triangle: it is within one lattice spacing of a sample.
            assert np.min(np.linalg.norm(samples - q, axis=1)) <= spacing
            # Nothing on the triangle is closer than q (round-off slack only) ...
            assert d_kernel <= d_samples.min() + 1e-12
            # ... and the best sample is at most one spacing farther.
            assert d_samples.min() - d_kernel <= spacing
            _check_feature(p, q, a, b, c, feature)


def _check_feature(p, q, a, b, c, feature):
    """The reported feature holds q and p - q is orthogonal to that feature."""
    tol = 1e-9
    if feature == mg.FACE:
        normal = np.cross(b - a, c - a)
        assert np.linalg.norm(np.cross(p - q, normal)) <= tol * np.linalg.norm(normal) * 10
    elif feature in (mg.EDGE_AB, mg.EDGE_BC, mg.EDGE_CA):
        s, e = {mg.EDGE_AB: (a, b), mg.EDGE_BC: (b, c), mg.EDGE_CA: (c, a)}[feature]
        assert abs(np.dot(p - q, e - s)) <= tol
        assert np.linalg.norm(np.cross(q - s, e - s)) <= tol
    else:
        vertex = {mg.VERTEX_A: a, mg.VERTEX_B: b, mg.VERTEX_C: c}[feature]
        np.testing.assert_array_equal(q, vertex)


def test_feature_codes_for_points_in_each_voronoi_region():
    a, b, c = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    cases = {
        (0.2, 0.2, 1.0): mg.FACE,
        (0.5, -1.0, 0.3): mg.EDGE_AB,
        (1.0, 1.0, -0.2): mg.EDGE_BC,
        (-1.0, 0.5, 0.0): mg.EDGE_CA,
        (-1.0, -1.0, 0.5): mg.VERTEX_A,
        (2.0, -0.5, 0.0): mg.VERTEX_B,
        (-0.5, 2.0, 0.0): mg.VERTEX_C,
    }
    for p, expected in cases.items():
        assert mg.closest_point_on_triangle(*p, a, b, c)[3] == expected


def test_rotation_matrix_and_quaternion_integration_agree():
    rng = np.random.default_rng(2)
    q0 = rng.normal(size=4)
    omega = np.array([30.0, -20.0, 210.0])
    rot0 = mg.rotation_matrix(q0)
    np.testing.assert_allclose(rot0 @ rot0.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(rot0) == pytest.approx(1.0, abs=1e-14)
    dt = 1e-3
    q1 = mg.integrate_quaternion(q0, omega, dt)
    # d R / dt = [ω]x R for a world-frame ω: compare with the closed-form rotation about ω.
    axis = omega / np.linalg.norm(omega)
    angle = np.linalg.norm(omega) * dt
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rodrigues = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    np.testing.assert_allclose(mg.rotation_matrix(q1), rodrigues @ rot0, atol=1e-14)
    # MuJoCo order: (w, x, y, z); 90 degrees about z maps x to y.
    quarter_z = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    np.testing.assert_allclose(mg.rotation_matrix(quarter_z) @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_bins_list_every_face_a_sphere_in_the_cell_can_touch():
    rng = np.random.default_rng(3)
    vertices = rng.uniform(-1e-2, 1e-2, size=(30, 3))
    faces = rng.integers(0, 30, size=(40, 3))
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2])
                  & (faces[:, 0] != faces[:, 2])]
    reach = 1e-3
    origin, cell, dims, start, listed = mg.bin_faces(vertices, faces, reach, 1.3e-3)
    points = rng.uniform(-1.1e-2, 1.1e-2, size=(3000, 3))
    for p in points:
        ijk = np.floor((p - origin) / cell).astype(int)
        if np.any(ijk < 0) or np.any(ijk >= dims):
            in_cell = set()
        else:
            c = (ijk[0] * dims[1] + ijk[1]) * dims[2] + ijk[2]
            in_cell = set(listed[start[c]:start[c + 1]].tolist())
        for f, (ia, ib, ic) in enumerate(faces):
            q = mg.closest_point_on_triangle(*p, vertices[ia], vertices[ib], vertices[ic])[:3]
            if np.linalg.norm(p - np.array(q)) < reach:
                assert f in in_cell
