"""Forces of moving mesh walls (dem.mesh_contact) against plane contacts and conservation laws."""

import math

import numpy as np
import pytest
import trimesh

from dem.contact import contact_force
from dem.materials import build_tables
from dem.mesh_contact import MeshSet, MeshWall

RADIUS = 5e-4
DENSITY = 6000.0
MASS = DENSITY * 4.0 / 3.0 * math.pi * RADIUS**3
INERTIA = 0.4 * MASS * RADIUS**2
YSZ, AL = 0, 1


@pytest.fixture(scope="module")
def pair_params():
    """YSZ particles on Al 6061 (table 4.2 values), exact restitution mode."""
    tables = build_tables(
        {"ysz": (2.0e11, 0.3, DENSITY), "al6061": (6.9e10, 0.33, 2700.0)},
        [("ysz", "al6061", 0.6424, 0.154, 0.005), ("ysz", "ysz", 0.6424, 0.154, 0.005)],
    )
    return tables.pair_params


def _grid_square(n, size=0.01, z=0.0):
    """Flat square [0, size]² at height z split into n×n cells of two triangles each."""
    x = np.linspace(0.0, size, n + 1)
    xx, yy = np.meshgrid(x, x, indexing="ij")
    vertices = np.column_stack([xx.ravel(), yy.ravel(), np.full(xx.size, z)])
    faces = []
    for i in range(n):
        for j in range(n):
            a, b = i * (n + 1) + j, (i + 1) * (n + 1) + j
            faces += [(a, b, b + 1), (a, b + 1, a + 1)]
    return vertices, np.array(faces)


class _Spheres:
    """Equal YSZ spheres, velocity-Verlet (eq. 4.1-4.4), mesh walls as the only forces."""

    def __init__(self, walls, position, velocity, omega=None):
        self.x = np.array(position, dtype=np.float64).reshape(-1, 3)
        self.v = np.array(velocity, dtype=np.float64).reshape(-1, 3)
        n = len(self.x)
        self.w = np.zeros((n, 3)) if omega is None else np.array(omega, dtype=np.float64)
        self.r = np.full(n, RADIUS)
        self.m = np.full(n, MASS)
        self.mat = np.full(n, YSZ, dtype=np.int32)
        self.meshes = MeshSet(walls)

    def contacts(self, k=0):
        """Number of history slots in use per particle with mesh k (its distinct contacts)."""
        return self.meshes.history[0][k]

    def forces(self, params, dt):
        """Forces, torques and the wrench [K, 6] of the particles on the meshes."""
        f, t = np.zeros_like(self.x), np.zeros_like(self.x)
        count = np.zeros(len(self.x), np.int32)
        ratio = np.zeros(len(self.x))
        wrench = self.meshes.add_forces(self.x, self.v, self.w, self.r, self.m, self.mat,
                                        np.ones(len(self.x), bool), params, dt, f, t, count,
                                        ratio)
        return f, t, wrench.sum(axis=0)

    def step(self, params, dt, f, t):
        """One step; returns the new forces, torques and the particles' wrench on the walls."""
        self.v += 0.5 * dt * f / self.m[:, None]
        self.w += 0.5 * dt * t / INERTIA
        self.x += dt * self.v
        self.meshes.advance(dt)
        f, t, wrench = self.forces(params, dt)
        self.v += 0.5 * dt * f / self.m[:, None]
        self.w += 0.5 * dt * t / INERTIA
        return f, t, wrench


def _plane_force(height, v_rel, params, shear, roll, dt):
    """Reference: dem.contact for a sphere over the infinite plane z = 0 (normal +z)."""
    return np.array(contact_force(RADIUS - height, np.array([0.0, 0.0, 1.0]), v_rel,
                                  np.zeros(3), RADIUS, MASS, RADIUS, params, shear, roll, dt))


@pytest.mark.parametrize("n_cells", [1, 8])
def test_resting_sphere_over_shared_edge_or_vertex_feels_one_plane_contact(pair_params, n_cells):
    step = 0.01 / n_cells
    wall = MeshWall("floor", *_grid_square(n_cells), AL, reach_m=RADIUS)
    height = RADIUS - 2e-6
    # On the shared diagonal of a cell, just beside it, beside a face centre; for the 8×8 grid
    # also on an interior vertex (six triangles) and on an edge between two cells.
    spots = [(0.5 * step, 0.5 * step), (0.5 * step + 1e-10, 0.5 * step), (0.3 * step, 0.6 * step)]
    if n_cells > 1:
        spots += [(2 * step, 2 * step), (2 * step, 1.5 * step)]
    expected = _plane_force(height, np.zeros(3), pair_params[YSZ, AL], np.zeros(3), np.zeros(3),
                            1e-7)
    for x, y in spots:
        s = _Spheres([wall], [x, y, height], [0.0, 0.0, 0.0])
        f, t, wrench = s.forces(pair_params, 1e-7)
        # One contact: the plane force to round-off (two contacts would double it).
        np.testing.assert_allclose(f[0], expected[:3], rtol=1e-12, atol=1e-12 * expected[2])
        np.testing.assert_allclose(wrench[:3], -f[0], rtol=1e-15)


def test_sphere_sliding_across_many_edges_feels_the_plane_force_history(pair_params):
    # A sphere pressed into an 8x8-cell floor slides diagonally and sideways across edges and
    # vertices at 0.3 m/s; its force history must be the plane's (same tangential spring, no
    # spike or reset at an edge). The sphere's height and velocity are imposed each step.
    dt = 1e-7
    wall = MeshWall("floor", *_grid_square(8), AL, reach_m=RADIUS)
    height = RADIUS - 1e-6
    velocity = np.array([0.3, 0.17, 0.0])
    s = _Spheres([wall], [1.0e-3, 1.3e-3, height], velocity)
    shear, roll = np.zeros(3), np.zeros(3)
    for _ in range(60000 // 60):
        s.x[0] += velocity * 60 * dt  # 6 µm per step: crosses an edge every few steps
        f, _, _ = s.forces(pair_params, dt)
        ref = _plane_force(height, velocity, pair_params[YSZ, AL], shear, roll, dt)
        np.testing.assert_allclose(f[0], ref[:3], rtol=1e-9, atol=1e-9 * ref[2])
    assert s.x[0, 0] > 2.5e-3  # it crossed several cells


@pytest.mark.parametrize("n_cells", [1, 8])
def test_drop_on_mesh_floor_rebounds_as_on_the_infinite_plane(pair_params, n_cells):
    dt = 2e-8
    speed = 1.0
    wall = MeshWall("floor", *_grid_square(n_cells), AL, reach_m=RADIUS)
    # Centre above a shared vertex (n = 8) or the shared diagonal (n = 1).
    x0 = 0.005 if n_cells == 8 else 0.004
    s = _Spheres([wall], [x0, x0, RADIUS + 1e-7], [0.0, 0.0, -speed])
    f, t, _ = s.forces(pair_params, dt)
    # Reference: the same integrator with the plane force of dem.contact.
    z, vz, shear, roll = RADIUS + 1e-7, -speed, np.zeros(3), np.zeros(3)
    fz = 0.0
    touching_mesh = touching_plane = 0
    for _ in range(20000):
        f, t, _ = s.step(pair_params, dt, f, t)
        touching_mesh += s.contacts()[0] > 0
        vz += 0.5 * dt * fz / MASS
        z += dt * vz
        fz = 0.0
        if z < RADIUS:
            fz = _plane_force(z, np.array([0.0, 0.0, vz]), pair_params[YSZ, AL], shear, roll,
                              dt)[2]
            touching_plane += 1
        vz += 0.5 * dt * fz / MASS
        if s.x[0, 2] > RADIUS + 1e-7 and vz > 0:
            break
    # Same law, same contact: the rebound matches the plane to round-off, well within 1 %.
    assert s.v[0, 2] == pytest.approx(vz, rel=1e-9)
    assert touching_mesh == touching_plane
    # Realised restitution is the input e (exact mode) to the time discretisation, 1 %.
    assert s.v[0, 2] / speed == pytest.approx(0.6424, rel=1e-2)
    np.testing.assert_allclose(s.v[0, :2], 0.0, atol=1e-12)


def _paddle(length=0.01, width=0.004, thickness=0.001):
    """Flat paddle along +x from the rotation axis z: a box [0, length] × ±t/2 × ±w/2."""
    box = trimesh.creation.box(extents=(length, thickness, width))
    box.apply_translation([length / 2, 0.0, 0.0])
    return box


def test_spinning_paddle_flings_a_particle_with_its_surface_speed(pair_params):
    # Paddle spinning about +z at 2000 RPM hits a sphere at rest 1 µm in front of its leading
    # face (+y), 6 mm from the axis. In the paddle's frame the sphere arrives at u = ω r and
    # rebounds at e u: in the lab it leaves at (1 + e) ω r along ω × r = +y (the paddle turns by
    # < 1 mrad during the ~5 µs contact).
    omega = 2000.0 * 2.0 * math.pi / 60.0
    dt = 2e-8
    r_hit = 0.006
    wall = MeshWall.from_trimesh("paddle", _paddle(), AL, reach_m=RADIUS)
    s = _Spheres([wall], [r_hit, 5e-4 + RADIUS + 1e-6, 0.0], [0.0, 0.0, 0.0])
    s.meshes.set_motion("paddle", [0, 0, 0], [1, 0, 0, 0], [0, 0, 0], [0, 0, omega])
    f, t, _ = s.forces(pair_params, dt)
    contact_steps = 0
    torque_impulse = 0.0
    for _ in range(5000):
        f, t, wrench = s.step(pair_params, dt, f, t)
        torque_impulse += wrench[5] * dt
        contact_steps += s.contacts()[0] > 0
        if contact_steps and s.contacts()[0] == 0:
            break
    assert contact_steps > 50
    expected = (1.0 + 0.6424) * omega * r_hit
    # 1 %: restitution realised to the time discretisation; the paddle's turn during contact
    # changes the normal by < 1 mrad.
    assert s.v[0, 1] == pytest.approx(expected, rel=1e-2)
    # Friction with the paddle's slip ω × (contact offset of 0.5 mm) = -0.1 m/s along x drags
    # the sphere backwards, by less than that slip.
    assert -0.1 < s.v[0, 0] < 0.0
    # The particle brakes the paddle: torque on it about z is negative, and its angular
    # impulse balances the particle's angular momentum about the axis (1 %).
    assert torque_impulse < 0.0
    spin_momentum = MASS * (s.x[0, 0] * s.v[0, 1] - s.x[0, 1] * s.v[0, 0]) + INERTIA * s.w[0, 2]
    assert -torque_impulse == pytest.approx(spin_momentum, rel=1e-2)


def test_impulse_on_particles_equals_minus_impulse_on_mesh_over_a_pass(pair_params):
    # A spinning, plunging paddle sweeps through a few spheres with friction and rolling
    # resistance; what the particles gain in linear and angular momentum about the paddle
    # origin (it moves along the spin axis, so r × F about the moving origin and about the
    # start differ only by a z-offset × F, a relative 2e-5 here) is what the mesh wrench takes
    # away, to 1 %.
    omega = 3000.0 * 2.0 * math.pi / 60.0
    dt = 5e-8
    wall = MeshWall.from_trimesh("paddle", _paddle(), AL, reach_m=RADIUS)
    rng = np.random.default_rng(7)
    gaps = rng.uniform(1e-6, 2e-5, 4)
    pos = np.column_stack([[0.004, 0.0055, 0.007, 0.0085], 5e-4 + RADIUS + gaps,
                           rng.uniform(-0.0015, 0.0015, 4)])
    s = _Spheres([wall], pos, rng.normal(0, 0.05, (4, 3)), rng.normal(0, 50, (4, 3)))
    s.meshes.set_motion("paddle", [0, 0, 0], [1, 0, 0, 0], [0, 0, -0.002], [0, 0, omega])
    p0 = MASS * s.v.sum(axis=0)
    l0 = (MASS * np.cross(s.x, s.v) + INERTIA * s.w).sum(axis=0)
    f, t, _ = s.forces(pair_params, dt)
    impulse = np.zeros(6)
    touched = np.zeros(4, dtype=bool)
    for _ in range(4000):
        f_prev = f
        f, t, wrench = s.step(pair_params, dt, f, t)
        touched |= np.any(f != 0.0, axis=1)
        impulse += wrench * dt
        if touched.all() and not np.any(f) and not np.any(f_prev):
            break
    assert touched.all()
    dp = MASS * s.v.sum(axis=0) - p0
    dl = (MASS * np.cross(s.x, s.v) + INERTIA * s.w).sum(axis=0) - l0
    # Trapezoid (velocity-Verlet) versus rectangle sums of the same forces: equal once the
    # contacts are over; 1 % of the largest component.
    np.testing.assert_allclose(dp, -impulse[:3], atol=1e-2 * np.abs(dp).max())
    np.testing.assert_allclose(dl, -impulse[3:], atol=1e-2 * np.abs(dl).max())


def test_mesh_moving_against_a_resting_sphere_equals_sphere_moving_against_mesh(pair_params):
    # Galilean invariance: the relative motion is the same in both frames (round-off only).
    dt = 5e-8
    v = np.array([0.2, -0.1, -0.8])
    vertices, faces = _grid_square(4, z=0.0)
    start = np.array([0.004, 0.006, RADIUS + 2e-6])
    moving = MeshWall("moving", vertices, faces, AL, reach_m=RADIUS)
    resting = _Spheres([moving], start, [0.0, 0.0, 0.0])
    resting.meshes.set_motion("moving", [0, 0, 0], [1, 0, 0, 0], -v, [0, 0, 0])
    still = MeshWall("still", vertices, faces, AL, reach_m=RADIUS)
    flying = _Spheres([still], start, v)
    fa, ta, _ = resting.forces(pair_params, dt)
    fb, tb, _ = flying.forces(pair_params, dt)
    touched = 0
    for _ in range(600):
        fa, ta, _ = resting.step(pair_params, dt, fa, ta)
        fb, tb, _ = flying.step(pair_params, dt, fb, tb)
        touched += fa[0, 2] != 0.0
        np.testing.assert_allclose(fa, fb, rtol=1e-9, atol=1e-9 * max(np.abs(fb).max(), 1e-30))
    assert touched > 50
    origin = resting.meshes.motion[0][0]
    np.testing.assert_allclose(resting.x - origin, flying.x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(resting.v + v, flying.v, atol=1e-12)
    np.testing.assert_allclose(resting.w, flying.w, rtol=1e-9, atol=1e-9)


def test_two_meshes_in_one_set_act_independently(pair_params):
    # A set packs the meshes' faces, bins and vertices end to end: a sphere on the second
    # mesh must see it exactly as a set holding that mesh alone, and nothing on the first.
    paddle = MeshWall.from_trimesh("paddle", _paddle(), AL, reach_m=RADIUS)
    floor = MeshWall("floor", *_grid_square(8), AL, reach_m=RADIUS)
    pos = [0.0043, 0.0061, RADIUS - 1e-6]
    both = _Spheres([paddle, floor], pos, [0.1, 0.0, -0.2])
    both.meshes.set_motion("paddle", [0.0, 0.0, 0.05], [1, 0, 0, 0], [0, 0, 0], [0, 0, 100.0])
    alone = _Spheres([floor], pos, [0.1, 0.0, -0.2])
    fb, tb, _ = both.forces(pair_params, 1e-7)
    fa, ta, _ = alone.forces(pair_params, 1e-7)
    assert fa[0, 2] > 0
    np.testing.assert_array_equal(fb, fa)
    np.testing.assert_array_equal(tb, ta)
    np.testing.assert_array_equal(both.meshes.wrench[1][0], 0.0)
    np.testing.assert_array_equal(both.meshes.wrench[1][1], alone.meshes.wrench[1][0])
    assert both.meshes.contacts("floor", both.x, both.r)[0][0][0] == \
        alone.meshes.contacts("floor", alone.x, alone.r)[0][0][0]


def test_wrench_does_not_depend_on_the_thread_count(pair_params):
    # Per-chunk partial sums reduced in a fixed order: the same bits on 1 and 2 threads.
    import numba

    rng = np.random.default_rng(11)
    n = 900  # several chunks
    xy = rng.uniform(0.0, 0.01, (n, 2))
    pos = np.column_stack([xy, rng.uniform(RADIUS - 2e-6, RADIUS + 1e-6, n)])
    results = []
    for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
        numba.set_num_threads(threads)
        s = _Spheres([MeshWall("floor", *_grid_square(8), AL, reach_m=RADIUS)], pos,
                     np.full((n, 3), 0.05))
        results.append(s.forces(pair_params, 1e-7))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    np.testing.assert_array_equal(results[0][0], results[1][0])
    np.testing.assert_array_equal(results[0][2], results[1][2])


def test_history_is_kept_while_touching_and_cleared_after(pair_params):
    wall = MeshWall("floor", *_grid_square(8), AL, reach_m=RADIUS)
    s = _Spheres([wall], [0.005, 0.005, RADIUS - 1e-6], [0.2, 0.0, 0.0])
    s.forces(pair_params, 1e-7)
    s.forces(pair_params, 1e-7)
    shear = s.meshes.history[2][0, 0]
    assert s.contacts()[0] == 1 and np.linalg.norm(shear) > 0  # spring loaded by sliding
    s.x[0, 2] = RADIUS + 1e-6  # lift off
    s.forces(pair_params, 1e-7)
    assert s.contacts()[0] == 0
    np.testing.assert_array_equal(s.meshes.history[2][0, 0], 0.0)
    s.x[0, 2] = RADIUS - 1e-6  # touch again, then leave far (outside the bounding sphere)
    s.forces(pair_params, 1e-7)
    s.x[0, 2] = 0.5
    s.forces(pair_params, 1e-7)
    assert s.contacts()[0] == 0
    np.testing.assert_array_equal(s.meshes.history[2][0, 0], 0.0)


def test_sphere_rolling_over_a_convex_edge_keeps_one_contact_and_its_spring(pair_params):
    # The centre moves on a quarter circle around a box edge at constant overlap: the contact
    # goes face -> edge -> face. The normal force stays the Hertz force of that overlap (no
    # spike, no doubling where both faces are within reach) and the tangential spring is
    # inherited from step to step (never reset to zero) although the face changes.
    box = trimesh.creation.box(extents=(0.01, 0.01, 0.01))
    wall = MeshWall.from_trimesh("box", box, AL, reach_m=RADIUS)
    overlap = 1e-6
    arm = RADIUS - overlap
    s = _Spheres([wall], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    hertz = _plane_force(arm, np.zeros(3), pair_params[YSZ, AL], np.zeros(3), np.zeros(3),
                         1e-7)[2]
    edge = np.array([0.005, 0.0, 0.005])
    springs = []
    for angle in np.linspace(-0.3, 0.5 * np.pi + 0.3, 200):
        normal = np.array([np.sin(angle), 0.0, np.cos(angle)])
        if angle < 0:  # on the top face, before the edge
            centre = edge + [arm * angle, 0.0, arm]
            normal = np.array([0.0, 0.0, 1.0])
        elif angle > 0.5 * np.pi:  # on the side face, after it
            centre = edge + [arm, 0.0, -arm * (angle - 0.5 * np.pi)]
            normal = np.array([1.0, 0.0, 0.0])
        else:
            centre = edge + arm * normal
        s.x[0] = centre
        s.v[0] = [0.0, 1e-3, 0.0]  # creeping along the edge: loads the spring below the cap
        f, _, _ = s.forces(pair_params, 1e-7)
        assert s.contacts()[0] == 1
        # 1e-9: the normal force of dem.contact at this overlap (only tangential parts differ).
        assert np.dot(f[0], normal) == pytest.approx(hertz, rel=1e-9)
        springs.append(np.linalg.norm(s.meshes.history[2][0, 0]))
    # The spring only grows (until the Coulomb cap holds it): a reset would show as a drop.
    assert np.all(np.diff(springs) >= -1e-9 * max(springs))
    assert springs[-1] > 10 * springs[0]
