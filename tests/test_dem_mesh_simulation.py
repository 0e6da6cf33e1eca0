"""Mesh walls inside dem.simulation.Simulation: plane equivalence, resting wrench, exact resume."""

import math

import numpy as np
import pytest
import trimesh

from dem.simulation import Simulation

R = 0.5e-3
YSZ = {"youngs_modulus_Pa": 2.0e11, "poisson_ratio": 0.3, "density_kgm3": 6000.0}
AL = {"youngs_modulus_Pa": 6.9e10, "poisson_ratio": 0.33, "density_kgm3": 2700.0}
PAIR = {"restitution": 0.6424, "static_friction": 0.154, "rolling_friction": 0.005}
MASS = YSZ["density_kgm3"] * 4.0 / 3.0 * math.pi * R**3


def block(particles, walls=(), gravity=(0.0, 0.0, 0.0), dt=2e-8):
    return {"gravity_mps2": list(gravity), "dt_s": dt, "materials": {"ysz": YSZ, "al": AL},
            "pairs": [{"materials": ["ysz", "ysz"], **PAIR}, {"materials": ["ysz", "al"], **PAIR}],
            "particles": {"explicit": particles}, "walls": list(walls)}


def ball(x, v=(0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0)):
    return {"material": "ysz", "radius_m": R, "position_m": list(x), "velocity_mps": list(v),
            "angular_velocity_radps": list(w)}


def floor_grid(n=8, size=0.01):
    """Square [-size/2, size/2]² at z = 0 in n×n cells of two triangles."""
    x = np.linspace(-size / 2, size / 2, n + 1)
    xx, yy = np.meshgrid(x, x, indexing="ij")
    vertices = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(xx.size)])
    faces = []
    for i in range(n):
        for j in range(n):
            a, b = i * (n + 1) + j, (i + 1) * (n + 1) + j
            faces += [(a, b, b + 1), (a, b + 1, a + 1)]
    return vertices, np.array(faces)


def bounce(sim):
    """Step through one impact on the floor; (rebound velocity [3], steps in contact)."""
    steps = 0
    for _ in range(100_000):
        sim.step(1)
        if sim.state.position_m[0, 2] < R:
            steps += 1
        elif steps:
            return sim.state.velocity_mps[0].copy(), steps
    raise AssertionError("no rebound")


def test_oblique_drop_on_mesh_floor_matches_the_plane_wall():
    # Oblique, spinning impact centred on an interior vertex of an 8×8 floor: friction,
    # rolling resistance and the restitution all act; the mesh must give the plane's result
    # (same contact law and geometry: round-off only, far inside the brief's 1 %).
    start = ball((0.0, 0.0, R + 1e-7), (0.4, -0.2, -1.0), (30.0, 50.0, -20.0))
    plane = Simulation.from_dict(block(
        [start], [{"type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1], "material": "al"}]))
    mesh = Simulation.from_dict(block([start]))
    mesh.add_mesh("floor", *floor_grid(), "al")
    v_plane, steps_plane = bounce(plane)
    v_mesh, steps_mesh = bounce(mesh)
    assert steps_mesh == steps_plane
    np.testing.assert_allclose(v_mesh, v_plane, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(mesh.state.angular_velocity_radps,
                               plane.state.angular_velocity_radps, rtol=1e-9, atol=1e-9)
    assert v_mesh[2] == pytest.approx(0.6424, rel=1e-2)  # exact restitution mode


def test_resting_sphere_weighs_on_the_mesh():
    # A sphere resting on the floor at the Hertz equilibrium overlap m g = 4/3 E* √R δ^1.5
    # (eq. 4.6): the mean wrench over a step call is its weight, downwards, and the torque about
    # the mesh origin is r × F (1 %: the residual oscillation of the start is damped out).
    g = 9.81
    e_star = 1.0 / ((1 - 0.3**2) / YSZ["youngs_modulus_Pa"]
                    + (1 - 0.33**2) / AL["youngs_modulus_Pa"])
    overlap = (3.0 * MASS * g / (4.0 * e_star * math.sqrt(R))) ** (2.0 / 3.0)
    sim = Simulation.from_dict(block([ball((0.002, 0.001, R - overlap))], gravity=(0, 0, -g),
                                     dt=5e-8))
    sim.add_mesh("floor", *floor_grid(), "al")
    sim.step(500)
    sim.step(2000)
    force, torque = sim.mesh_wrench("floor")
    weight = np.array([0.0, 0.0, -MASS * g])
    np.testing.assert_allclose(force, weight, atol=1e-2 * MASS * g)
    lever = sim.state.position_m[0] - [0.0, 0.0, R]
    np.testing.assert_allclose(torque, np.cross(lever, weight), atol=1e-2 * MASS * g * 0.002)


def test_checkpoint_resumes_a_spinning_paddle_run_bit_for_bit():
    paddle = trimesh.creation.box(extents=(0.01, 0.001, 0.004))
    paddle.apply_translation([0.005, 0.0, 0.0])
    particles = [ball((0.004 + 0.0015 * k, 0.0010 + 0.5e-5 * k, 0.0)) for k in range(4)]

    def fresh():
        sim = Simulation.from_dict(block(particles, dt=5e-8))
        sim.add_mesh("paddle", paddle.vertices, paddle.faces, "al")
        sim.set_mesh_motion("paddle", [0, 0, 0], [1, 0, 0, 0], [0, 0, -0.002], [0, 0, 300.0])
        return sim

    sim = fresh()
    sim.step(60)  # in contact at the checkpoint: history matters
    assert np.any(sim.state.contact_count > 0) or np.any(sim.state.force_N != 0)
    saved = sim.checkpoint()
    sim.step(200)
    reference = sim.state.position_m.copy(), sim.mesh_wrench("paddle")
    again = fresh()
    again.restore(saved)
    again.step(200)
    np.testing.assert_array_equal(again.state.position_m, reference[0])
    np.testing.assert_array_equal(again.mesh_wrench("paddle")[0], reference[1][0])
