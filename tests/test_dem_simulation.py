"""Simulation API: determinism, checkpoints, status bookkeeping, time step, input errors, output."""

import copy
import json

import numpy as np
import pytest

from dem.errors import BlowUpError, InputError
from dem.output import run_dem_scenario
from dem.simulation import Simulation
from dem.status import IN_BED, IN_FLIGHT, IN_REGION, OUT_OF_DOMAIN

R = 0.5e-3
SOFT = {"youngs_modulus_Pa": 1.0e8, "poisson_ratio": 0.35, "density_kgm3": 3000.0}
AL = {"youngs_modulus_Pa": 6.89e10, "poisson_ratio": 0.33, "density_kgm3": 2700.0}


def heap(n_side=4, layers=3, jitter=0.1, seed=0):
    """Spheres on a jittered lattice above a floor, falling (a small deterministic pile)."""
    rng = np.random.default_rng(seed)
    spacing = 2.2 * R
    particles = []
    for k in range(layers):
        for i in range(n_side):
            for j in range(n_side):
                x = np.array([i, j, k], float) * spacing + (0, 0, 1.2 * R)
                x[:2] += rng.uniform(-jitter, jitter, 2) * R
                particles.append({"material": "p", "radius_m": R, "position_m": x.tolist(),
                                  "velocity_mps": rng.uniform(-0.05, 0.05, 3).tolist()})
    return {
        "gravity_mps2": [0, 0, -9.81], "dt_s": "auto", "duration_s": 2e-4,
        "materials": {"p": dict(SOFT), "al": dict(AL)},
        "pairs": [{"materials": ["p", "p"], "restitution": 0.5, "static_friction": 0.5,
                   "rolling_friction": 0.05},
                  {"materials": ["al", "p"], "restitution": 0.5, "static_friction": 0.5,
                   "rolling_friction": 0.05}],
        "particles": {"explicit": particles},
        "walls": [{"type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1], "material": "al"},
                  {"type": "plane", "point_m": [-1.2 * R, 0, 0], "normal": [1, 0, 0],
                   "material": "al"}],
    }


def final_state(sim):
    s = sim.state
    return np.concatenate([s.position_m.ravel(), s.velocity_mps.ravel(),
                           s.angular_velocity_radps.ravel()])


class NoForce:
    """An extra force term that adds nothing: forces the step-by-step Python path."""

    def add_forces(self, state, force_N, torque_Nm):
        force_N += 0.0


def test_same_input_is_bit_identical_and_paths_agree():
    a, b, c = (Simulation.from_dict(heap(), seed=3) for _ in range(3))
    c.add_force_term(NoForce())
    for sim in (a, b):
        sim.step(800)
    for _ in range(800):
        c.step(1)
    assert a.neighbours.rebuilds > 1  # the run crossed neighbour rebuilds
    np.testing.assert_array_equal(final_state(a), final_state(b))
    np.testing.assert_array_equal(final_state(a), final_state(c))


def test_wide_margins_of_fast_particles_change_no_bit_and_save_rebuilds():
    raw = heap(n_side=6, layers=3)
    for k, p in enumerate(raw["particles"]["explicit"][-6:]):  # thrown into the pile
        p["position_m"][2] += 4 * R
        p["velocity_mps"] = [(-1) ** k * 3.0, 2.0, -8.0]
    wide, fixed = (Simulation.from_dict(raw, seed=1) for _ in range(2))
    fixed.neighbours.lookahead_s = 0.0  # every margin skin/2: the plain Verlet list
    fixed.neighbours.build(fixed.state.position_m, fixed.state.radius_m, fixed.active)
    for sim in (wide, fixed):
        sim.step(600)
    np.testing.assert_array_equal(final_state(wide), final_state(fixed))
    np.testing.assert_array_equal(wide.state.force_N, fixed.state.force_N)
    # grains at ~9 m/s use up skin/2 = 0.075 mm in about 3 steps of 3 µs (measured: 135 vs 17)
    assert fixed.neighbours.rebuilds > 1.5 * wide.neighbours.rebuilds


def test_checkpoint_restore_continues_bit_for_bit():
    straight = Simulation.from_dict(heap())
    straight.step(1200)
    resumed = Simulation.from_dict(heap())
    resumed.step(500)
    saved = copy.deepcopy(resumed.checkpoint())
    resumed.step(300)  # wander off, then come back
    resumed.restore(saved)
    assert resumed.step_count == 500
    resumed.step(700)
    np.testing.assert_array_equal(final_state(straight), final_state(resumed))
    # a fresh simulation restored from the checkpoint also continues exactly
    fresh = Simulation.from_dict(heap())
    fresh.restore(saved)
    fresh.step(700)
    np.testing.assert_array_equal(final_state(straight), final_state(fresh))


def test_status_domain_and_regions():
    raw = heap(n_side=2, layers=1)
    raw["particles"]["explicit"][0]["velocity_mps"] = [0, 0, 5.0]  # leaves through the top
    raw["domain"] = {"min_m": [-0.01, -0.01, -0.01], "max_m": [0.01, 0.01, 0.0022]}
    raw["regions"] = {"corner": {"min_m": [1.5 * R, 1.5 * R, 0], "max_m": [0.01, 0.01, 0.01]}}
    sim = Simulation.from_dict(raw)
    sim.step(int(2e-3 / sim.dt_s))
    s = sim.state
    assert s.status[0] == OUT_OF_DOMAIN
    frozen = s.position_m[0].copy()
    sim.step(10)
    np.testing.assert_array_equal(s.position_m[0], frozen)  # kept, excluded, not integrated
    assert s.status[3] == IN_REGION and s.region_id[3] == 0
    assert set(s.status[1:3]) <= {IN_BED, IN_FLIGHT}
    assert len(s.status) == 4  # nothing vanishes


def test_dt_auto_and_explicit_limits():
    sim = Simulation.from_dict(heap(n_side=1, layers=1))
    assert sim.dt_s == pytest.approx(0.2 * sim.critical_dt_s)
    assert "Rayleigh" in sim.dt_note
    raw = heap(n_side=1, layers=1)
    raw["dt_s"] = 2 * sim.critical_dt_s
    with pytest.raises(InputError) as error:
        Simulation.from_dict(raw)
    assert error.value.path == "dem.dt_s"
    assert f"{sim.critical_dt_s:.4g}" in str(error.value) and f"{2 * sim.critical_dt_s:.4g}" in str(
        error.value)


@pytest.mark.parametrize("edit, path", [
    (lambda r: r["particles"]["explicit"][0].update(radius_m=-1e-3),
     "dem.particles.explicit.0.radius_m"),
    (lambda r: r["materials"]["p"].update(poisson_ratio=0.5), "dem.materials.p.poisson_ratio"),
    (lambda r: r["pairs"][0].update(restitution=1.2), "dem.pairs.0.restitution"),
    (lambda r: r["pairs"][0].update(restitution=0.0), "dem.pairs.0.restitution"),
    (lambda r: r["particles"]["explicit"][0].update(position_m=[0, float("nan"), 0]),
     "dem.particles.explicit.0.position_m.1"),
    (lambda r: r["particles"]["explicit"][1].update(
        position_m=r["particles"]["explicit"][0]["position_m"]), "dem.particles"),
    (lambda r: r["particles"]["explicit"][0].update(position_m=[0, 0, 0.5 * R]), "dem.particles"),
    (lambda r: r["pairs"].pop(1), "dem.pairs"),
    (lambda r: r["particles"]["explicit"][0].update(material="ice"),
     "dem.particles.explicit.0.material"),
    (lambda r: r.update(restitution_mode="lammps"), "dem.restitution_mode"),
    (lambda r: r.update(gravity="down"), "dem.gravity"),
])
def test_bad_input_names_the_key(edit, path):
    raw = heap(n_side=2, layers=1)
    edit(raw)
    with pytest.raises(InputError) as error:
        Simulation.from_dict(raw)
    assert error.value.path == path


def test_yaml_style_string_numbers_are_read_as_numbers():
    raw = heap(n_side=1, layers=1)
    raw["materials"]["p"]["youngs_modulus_Pa"] = "1.0e8"
    sim = Simulation.from_dict(raw)
    assert sim.tables.youngs_modulus_Pa[0] == 1.0e8


def test_blowup_reports_step_time_and_particle():
    raw = heap(n_side=1, layers=1)
    raw["particles"]["explicit"][0].update(velocity_mps=[0, 0, -200.0])  # far too fast for dt
    sim = Simulation.from_dict(raw)
    with pytest.raises(BlowUpError) as error:
        sim.step(2000)
    assert error.value.particle == 0 and error.value.step > 0
    assert error.value.time_s == pytest.approx(error.value.step * sim.dt_s)


class NaNForce:
    """A broken force term: particle 1 gets a NaN force at the first step."""

    def add_forces(self, state, force_N, torque_Nm):
        force_N[1, 0] = np.nan


def test_nan_stops_the_run_instead_of_leaving_the_domain():
    raw = heap(n_side=2, layers=1)
    raw["domain"] = {"min_m": [-0.01, -0.01, -0.01], "max_m": [0.01, 0.01, 0.01]}
    sim = Simulation.from_dict(raw)
    sim.add_force_term(NaNForce())
    with pytest.raises(BlowUpError) as error:
        sim.step(5)
    assert error.value.particle == 1 and error.value.step == 1
    assert "non-finite" in error.value.reason
    assert sim.state.status[1] != OUT_OF_DOMAIN


def test_run_dem_scenario_writes_frames_and_results(tmp_path):
    raw = {"kind": "dem", "name": "pile", "dem": heap(n_side=2, layers=2),
           "output": {"interval_s": 5e-5}}
    results = run_dem_scenario(raw, tmp_path, seed=0)
    with np.load(tmp_path / "particles.npz") as npz:
        t, x, status = npz["t_s"], npz["position_m"], npz["status"]
        assert x.shape == (len(t), 8, 3) and status.shape == (len(t), 8)
        assert npz["velocity_mps"].shape == npz["angular_velocity_radps"].shape == x.shape
    assert t[0] == 0 and t[-1] == pytest.approx(2e-4, abs=results["dt_s"])
    np.testing.assert_allclose(np.diff(t)[:-1], np.diff(t)[0])
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["n_particles"] == 8 and sum(saved["status_counts"].values()) == 8


ISSUE_EXAMPLE = """
kind: dem
dem:
  gravity_mps2: [0, 0, -9.81]
  dt_s: auto
  duration_s: 0.0002
  restitution_mode: exact
  materials:
    ysz: {youngs_modulus_Pa: 2.0e11, poisson_ratio: 0.3, density_kgm3: 6000}
    al6061: {youngs_modulus_Pa: 6.89e10, poisson_ratio: 0.33, density_kgm3: 2700}
  pairs:
    - {materials: [ysz, al6061], restitution: 0.6424, static_friction: 0.154, rolling_friction: 0.005}
  particles:
    explicit:
      - {material: ysz, radius_m: 0.0005, position_m: [0, 0, 0.00051], velocity_mps: [0, 0, -1], angular_velocity_radps: [0, 0, 0]}
  walls:
    - {type: plane, point_m: [0, 0, 0], normal: [0, 0, 1], material: al6061}
output:
  interval_s: 1.0e-6
"""


def test_issue_interface_example_runs_and_rebounds(tmp_path):
    import yaml

    raw = yaml.safe_load(ISSUE_EXAMPLE)
    assert isinstance(raw["dem"]["materials"]["ysz"]["youngs_modulus_Pa"], str)  # PyYAML: "2.0e11"
    run_dem_scenario(raw, tmp_path)
    with np.load(tmp_path / "particles.npz") as npz:
        v_end = npz["velocity_mps"][-1, 0, 2]
    # exact mode at the auto step: the 1 m/s impact rebounds with e = 0.6424 (1 %); gravity
    # over the 0.2 ms adds -2e-3 m/s
    assert v_end == pytest.approx(0.6424 - 9.81 * 2e-4, rel=0.01)


def test_mesh_wall_from_generator_and_file(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    box = trimesh.creation.box(extents=(0.01, 0.01, 0.002))
    box.export(tmp_path / "slab.stl")
    for wall in ({"type": "mesh", "name": "slab", "file": str(tmp_path / "slab.stl"),
                  "material": "al", "position_m": [0, 0, -0.001]},
                 {"type": "mesh", "name": "cutter", "generator": "dual_rasp_cutter",
                  "params": {"length_m": 0.01}, "material": "al",
                  "position_m": [0.0, 0.0, -0.01]}):  # axis along z: lands on the end cap
        raw = heap(n_side=1, layers=1)
        raw["walls"] = [wall]
        raw["particles"]["explicit"][0].update(position_m=[0, 0, 1.5 * R], velocity_mps=[0, 0, -0.5])
        sim = Simulation.from_dict(raw)
        assert sim.mesh_names == (wall["name"],)
        sim.step(int(2e-3 / sim.dt_s))
        assert sim.state.velocity_mps[0, 2] > 0  # bounced off the mesh
        force, _ = sim.mesh_wrench(wall["name"])
        assert force.shape == (3,)
    raw["walls"][0]["generator"] = "no_such_part"
    with pytest.raises(InputError) as error:
        Simulation.from_dict(raw)
    assert error.value.path == "dem.walls.0.generator"


def test_mesh_walls_give_the_same_run_compiled_and_step_by_step():
    trimesh = pytest.importorskip("trimesh")
    slab = trimesh.creation.box(extents=(0.01, 0.01, 0.002))
    runs = []
    for term in (None, NoForce()):
        raw = heap(n_side=3, layers=2)
        raw["walls"] = raw["walls"][1:]  # the mesh slab replaces the floor plane
        sim = Simulation.from_dict(raw)
        sim.add_mesh("slab", slab.vertices, slab.faces, "al")
        sim.set_mesh_motion("slab", [0, 0, -0.001 + 0.15 * R], [1, 0, 0, 0], [0, 0, 0.01],
                            [0, 0, 20.0])
        if term is not None:
            sim.add_force_term(term)
        sim.step(600)
        runs.append((final_state(sim), *sim.mesh_wrench("slab")))
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)
    assert runs[0][1][2] < 0  # the heap weighs on the slab


def test_output_that_would_not_fit_in_memory_is_refused(tmp_path):
    raw = {"kind": "dem", "dem": {**heap(n_side=2, layers=1), "duration_s": 1.0e3},
           "output": {"interval_s": 1e-9}}
    with pytest.raises(InputError) as error:
        run_dem_scenario(raw, tmp_path)
    assert error.value.path == "output.interval_s" and "GiB" in error.value.message


def test_pair_reactions_balance_and_do_not_depend_on_the_thread_count():
    # 5000 spheres (above PARALLEL_MIN_PARTICLES) in a jittered, compressed cluster with random
    # velocities and spins, no walls, no gravity: the force kernel adds each reaction either in
    # its block or in the gather pass (dem.neighbours.BLOCKS); both must reach j. Newton's
    # third law then makes the total force and the total torque about the origin vanish up to
    # round-off of the individual contact forces (1e-12 of their sum is ~1000 x double
    # precision over ~15,000 contacts).
    import numba

    from dem.simulation import PARALLEL_MIN_PARTICLES

    raw = heap(n_side=25, layers=8, jitter=0.005, seed=2)
    rng = np.random.default_rng(5)
    for p in raw["particles"]["explicit"]:
        p["position_m"] = (np.array(p["position_m"]) * 0.9).tolist()  # overlaps of 2-3 % R
        p["angular_velocity_radps"] = rng.uniform(-50, 50, 3).tolist()
    raw.update(gravity_mps2=[0, 0, 0], walls=[], initial_overlap_ratio=0.05)
    assert len(raw["particles"]["explicit"]) > PARALLEL_MIN_PARTICLES
    states = []
    for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
        numba.set_num_threads(threads)
        sim = Simulation.from_dict(raw)
        sim.step(3)
        states.append(final_state(sim))
        s = sim.state
        scale = np.abs(s.force_N).sum()
        assert scale > 0 and s.contact_count.sum() > 2 * sim.n_particles
        np.testing.assert_allclose(s.force_N.sum(axis=0), 0.0, atol=1e-12 * scale)
        torque = np.cross(s.position_m, s.force_N).sum(axis=0) + s.torque_Nm.sum(axis=0)
        np.testing.assert_allclose(torque, 0.0, atol=1e-12 * scale * np.abs(s.position_m).max())
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    np.testing.assert_array_equal(states[0], states[1])
