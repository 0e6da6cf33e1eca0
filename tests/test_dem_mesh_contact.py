"""Sphere-mesh contact detection of dem.mesh_contact: one contact per touching surface patch."""

import numpy as np
import pytest
import trimesh

from dem.errors import InputError
from dem.mesh_contact import MeshSet, MeshWall
from dem.mesh_geometry import closest_point_on_triangle


def _grid_square(n, size=0.01):
    """Flat square [0, size]² at z = 0 split into n×n cells of two triangles each."""
    x = np.linspace(0.0, size, n + 1)
    xx, yy = np.meshgrid(x, x, indexing="ij")
    vertices = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(xx.size)])
    faces = []
    for i in range(n):
        for j in range(n):
            a, b = i * (n + 1) + j, (i + 1) * (n + 1) + j
            faces += [(a, b, b + 1), (a, b + 1, a + 1)]
    return vertices, np.array(faces)


def _brute_force_closest(vertices, faces, points):
    """Closest surface point and distance of each point over all faces (no bins, no culling)."""
    closest, distance = [], []
    for p in points:
        q = np.array([closest_point_on_triangle(*p, *vertices[f])[:3] for f in faces])
        d = np.linalg.norm(q - p, axis=1)
        closest.append(q[np.argmin(d)])
        distance.append(d.min())
    return np.array(closest), np.array(distance)


def _contacts(wall, points, radius):
    """Distinct contacts of spheres of `radius` at `points` with `wall` (at the identity pose)."""
    return MeshSet([wall]).contacts(wall.name, points, np.full(len(points), radius))


def _single_contact_overlaps(wall, points, radius):
    """Overlap of the one contact each sphere must have; fails if a sphere has 0 or >1."""
    overlaps = []
    for found in _contacts(wall, points, radius):
        assert len(found) == 1, found
        overlaps.append(found[0][3])
    return np.array(overlaps)


def test_sphere_over_shared_edges_and_vertices_of_a_flat_square_has_one_contact():
    radius, height = 5e-4, 4.9e-4
    for n in (1, 8):
        wall = MeshWall("floor", *_grid_square(n), 0, reach_m=radius)
        step = 0.01 / n
        # Over the diagonal of a cell (edge shared by its two triangles), over an interior
        # vertex (shared by up to six triangles), over an edge between cells, and just beside
        # each, where one triangle sees a face contact and its neighbours edge contacts.
        xy = [(0.5 * step, 0.5 * step), (0.3 * step, 0.3 * step), (0.5 * step, 0.5 * step + 1e-9)]
        if n > 1:
            xy += [(4 * step, 4 * step), (4 * step + 1e-9, 4 * step), (3 * step, 4.5 * step),
                   (3 * step - 1e-12, 4.5 * step)]
        points = np.array([(x, y, height) for x, y in xy])
        # Exactly the plane overlap (round-off only).
        np.testing.assert_allclose(_single_contact_overlaps(wall, points, radius),
                                   radius - height, rtol=1e-9)


def test_large_sphere_on_a_fine_grid_has_one_contact_everywhere():
    # Sphere radius 2.5 cells: it touches some 40 triangles, most of them by an edge or a
    # vertex that is not shared with the triangle under its centre.
    radius = 3e-3
    wall = MeshWall("floor", *_grid_square(8), 0, reach_m=radius)
    rng = np.random.default_rng(4)
    points = np.column_stack([rng.uniform(3e-3, 7e-3, (200, 2)), rng.uniform(1e-4, 2.9e-3, 200)])
    np.testing.assert_allclose(_single_contact_overlaps(wall, points, radius),
                               radius - points[:, 2], rtol=1e-9)


def test_convex_mesh_gives_one_contact_at_the_global_closest_point():
    # Outside a convex surface the distance has a single local minimum: one contact, at the
    # point a brute-force search over all faces finds.
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.004)
    radius = 6e-4
    wall = MeshWall.from_trimesh("ball", mesh, 0, reach_m=radius)
    rng = np.random.default_rng(5)
    directions = rng.normal(size=(300, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    points = directions * (0.004 + rng.uniform(0.0, 5.5e-4, 300))[:, None]
    closest, distance = _brute_force_closest(mesh.vertices, mesh.faces, points)
    found = _contacts(wall, points, radius)
    for pts, near, dist, contacts in zip(points, closest, distance, found):
        if dist >= radius:
            assert contacts == []
            continue
        assert len(contacts) == 1
        np.testing.assert_allclose(contacts[0][2], near, atol=1e-12)


def test_concave_corner_keeps_both_walls_and_convex_box_edge_only_one():
    radius = 5e-4
    box = trimesh.creation.box(extents=(0.01, 0.01, 0.01))
    wall = MeshWall.from_trimesh("box", box, 0, reach_m=radius)
    # Outside, near an edge of the box: faces on both sides of the ridge are within reach, but
    # the contact is the edge point (or the face point if beside it), once.
    edge_points = np.array([[0.0053, 0.0053, 0.0], [0.0049, 0.0053, 0.001],
                            [0.0052, 0.0052, 0.0052]])
    assert [len(c) for c in _contacts(wall, edge_points, radius)] == [1, 1, 1]
    # Inside the box (the box walls seen from within form concave corners): near an edge the
    # sphere touches two walls, near a corner three, each once.
    inner = np.array([[0.0047, 0.0047, 0.0], [0.0047, 0.0047, 0.0047], [0.0, 0.0, 0.0047]])
    found = _contacts(wall, inner, radius)
    assert [len(c) for c in found] == [2, 3, 1]
    for contacts in found:
        np.testing.assert_allclose([c[3] for c in contacts], radius - 3e-4, rtol=1e-9)


def test_bad_meshes_and_motions_are_refused_with_the_key():
    vertices, faces = _grid_square(1)
    with pytest.raises(InputError, match="walls.w.faces"):
        MeshWall("w", vertices, faces + 10, 0, reach_m=1e-3)
    with pytest.raises(InputError, match="walls.w.vertices_m"):
        MeshWall("w", np.full((4, 3), np.nan), faces, 0, reach_m=1e-3)
    with pytest.raises(InputError, match="walls.w.reach_m"):
        MeshWall("w", vertices, faces, 0, reach_m=0.0)
    with pytest.raises(InputError, match="walls.w.file"):
        MeshWall.from_file("w", "/nonexistent/cutter.stl", 0, reach_m=1e-3)
    wall = MeshWall("w", vertices, faces, 0, reach_m=1e-3)
    with pytest.raises(InputError, match="quaternion_wxyz"):
        wall.set_motion([0, 0, 0], [0, 0, 0, 0], [0, 0, 0], [0, 0, 0])
    with pytest.raises(InputError, match="angular_velocity_radps"):
        wall.set_motion([0, 0, 0], [1, 0, 0, 0], [0, 0, 0], [0, np.nan, 0])
    with pytest.raises(InputError, match="no mesh called 'x'"):
        MeshSet([wall]).mean_wrench("x")
    with pytest.raises(InputError, match="unique"):
        MeshSet([wall, wall])


def test_mesh_read_from_stl_in_millimetres_matches_the_generated_one(tmp_path):
    box = trimesh.creation.box(extents=(10.0, 10.0, 10.0))  # mm
    box.export(tmp_path / "box.stl")
    from_file = MeshWall.from_file("box", tmp_path / "box.stl", 0, reach_m=5e-4, scale_to_m=1e-3)
    generated = MeshWall.from_trimesh("box", trimesh.creation.box(extents=(0.01,) * 3), 0, 5e-4)
    points = np.array([[0.0052, 0.0, 0.001], [0.0052, 0.0052, 0.0]])
    for a, b in zip(_contacts(from_file, points, 5e-4), _contacts(generated, points, 5e-4)):
        assert len(a) == len(b) == 1
        np.testing.assert_allclose(a[0][2], b[0][2], atol=1e-12)
