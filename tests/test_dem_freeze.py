"""dem.freeze: resting grains as fixed obstacles (optional, off by default).

A frozen grain holds an active grain up like a fixed sphere, does not move, wakes before a
falling grain reaches it, refreezes when at rest again; the feature is inert before its start and
checkpoints carry the frozen set.
"""

import math

import numpy as np
import pytest

from dem.errors import InputError
from dem.simulation import Simulation
from dem.status import IN_BED, OUT_OF_DOMAIN

R = 0.5e-3
SOFT = {"youngs_modulus_Pa": 1.0e8, "poisson_ratio": 0.35, "density_kgm3": 3000.0}
AL = {"youngs_modulus_Pa": 6.89e10, "poisson_ratio": 0.33, "density_kgm3": 2700.0}
G = 9.81


def block(particles, freeze=None, walls=True):
    """A ``dem:`` block of explicit grains over a floor plane (optional ``freeze:``)."""
    raw = {
        "gravity_mps2": [0, 0, -G], "dt_s": 1.0e-6,
        "materials": {"p": dict(SOFT), "al": dict(AL)},
        "pairs": [{"materials": ["p", "p"], "restitution": 0.5, "static_friction": 0.5,
                   "rolling_friction": 0.05},
                  {"materials": ["al", "p"], "restitution": 0.5, "static_friction": 0.5,
                   "rolling_friction": 0.05}],
        "particles": {"explicit": [{"material": "p", "radius_m": R, "position_m": list(x),
                                    "velocity_mps": list(v)} for x, v in particles]},
        "walls": [{"type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1],
                   "material": "al"}] if walls else [],
    }
    if freeze is not None:
        raw["freeze"] = freeze
    return raw


def layer(n_side=3, gap=0.01 * R):
    """n_side² grains at rest a hair above the floor, 2.1 R apart."""
    return [((i * 2.1 * R, j * 2.1 * R, R + gap), (0.0, 0.0, 0.0))
            for i in range(n_side) for j in range(n_side)]


def test_a_grain_rests_on_a_frozen_grain_at_the_hertz_overlap():
    # A frozen grain hovering without support holds a grain released just above it: the top
    # grain comes to rest where the Hertz force 4/3 E* √R* δ^3/2 equals its weight m g
    # (R* = R/2, E* = E / (2 (1 - ν²))), and the frozen grain does not move.
    sim = Simulation.from_dict(block([((0, 0, 0.01), (0, 0, 0)),
                                      ((0, 0, 0.01 + 2 * R + 0.02 * R), (0, 0, 0))],
                                     walls=False))
    sim.frozen[0] = True
    sim.restore(sim.checkpoint())  # the frozen flag as a checkpoint carries it
    assert not sim.active[0] and sim.active[1]
    before = sim.state.position_m[0].copy()
    sim.step(20000)  # 20 ms: the rebound (e = 0.5) has died out
    s = sim.state
    assert np.array_equal(s.position_m[0], before)
    assert np.array_equal(s.velocity_mps[0], np.zeros(3))
    mass = SOFT["density_kgm3"] * 4 / 3 * math.pi * R**3
    e_star = SOFT["youngs_modulus_Pa"] / (2 * (1 - SOFT["poisson_ratio"] ** 2))
    overlap = (3 * mass * G / (4 * e_star * math.sqrt(R / 2))) ** (2 / 3)
    measured = 2 * R - (s.position_m[1, 2] - s.position_m[0, 2])
    # 1 %: what is left of the damped oscillation after 20 ms (and rolling resistance, which
    # exerts no normal force)
    assert measured == pytest.approx(overlap, rel=0.01)
    assert abs(s.velocity_mps[1, 2]) < 1e-4


def test_resting_grains_freeze_and_a_falling_grain_wakes_them_before_it_arrives():
    # A layer settles on the floor and freezes (speed 5 mm/s, updates every 0.2 ms); a grain
    # dropped on its centre at 0.5 m/s wakes the grains it can reach before it touches any, so
    # it never strikes a frozen grain; all refreeze once at rest again. Every grain is always
    # active, frozen or out of the domain, and the frozen ones keep their IN_BED status.
    freeze = {"enabled": True, "speed_mps": 0.005, "tool_distance_m": 0.0, "interval_s": 2e-4}
    grains = layer()
    sim = Simulation.from_dict(block(grains, freeze))
    sim.step(15000)
    assert sim.frozen.all() and not sim.active.any()
    assert (sim.state.status == IN_BED).all()
    rest = sim.state.position_m.copy()
    sim.step(2000)
    assert np.array_equal(sim.state.position_m, rest)
    centre = rest[4]
    grains = [(tuple(x), (0.0, 0.0, 0.0)) for x in rest] + [
        ((centre[0], centre[1], centre[2] + 2 * R + 0.004), (0.0, 0.0, -0.5))]
    sim = Simulation.from_dict(block(grains, freeze))
    sim.frozen[:9] = True
    sim.restore(sim.checkpoint())
    touched_frozen = False
    woke = set()
    for _ in range(12000):
        sim.step(1)
        s = sim.state
        gap = np.linalg.norm(s.position_m[:9] - s.position_m[9], axis=1) - 2 * R
        touched_frozen |= bool((sim.frozen[:9] & (gap < 0)).any())
        woke |= set(np.flatnonzero(~sim.frozen[:9]).tolist())
        assert (sim.active ^ sim.frozen).all() or (s.status == OUT_OF_DOMAIN).any()
    assert not touched_frozen
    assert 4 in woke  # the struck grain was awake when struck
    # it bounces on the centre grain (e = 0.5) for about 0.2 s, then all rest in the hollow
    # over the centre grain, frozen
    sim.step(250000)
    assert sim.frozen.all()
    assert sim.state.position_m[9, 2] > rest[4, 2] + R


@pytest.mark.parametrize("speed_mps, awake", [(0.01, []), (0.0, ["plate"])])
def test_no_grain_freezes_near_a_moving_mesh(speed_mps, awake):
    # A square plate (a 4-sided prism: vertices at ±1.5 mm on x and y, 1 mm thick, over the
    # layer's x span and height) slides along x at 10 mm/s, twice the freeze speed, or stands
    # still but is named in awake_meshes; its box lies 3.6 / 2.55 / 1.5 mm from the rows at
    # y = 0 / 1.05 / 2.1 mm (it never touches them). With tool_distance_m = 2 mm the two far
    # rows freeze, the near row does not.
    freeze = {"enabled": True, "speed_mps": 0.005, "tool_distance_m": 0.002,
              "interval_s": 2e-4, "awake_meshes": awake}
    raw = block(layer(), freeze)
    raw["walls"].append({"type": "mesh", "name": "plate", "material": "al",
                         "generator": "lander_deck",
                         "params": {"n_sides": 4, "circumradius_m": 0.0015, "thickness_m": 0.001},
                         "position_m": [2.1 * R, 0.0051, 0.0],
                         "linear_velocity_mps": [speed_mps, 0.0, 0.0]})
    sim = Simulation.from_dict(raw)
    sim.step(15000)
    y = sim.state.position_m[:, 1]
    assert sim.frozen[y < 0.0015].all() and sim.frozen.sum() == 6
    assert not sim.frozen[y > 0.0015].any()


def test_an_unknown_awake_mesh_fails_at_the_first_step_not_at_the_start_of_freezing():
    # The freezing starts at 1 s, but a name that is no mesh fails before the first step is
    # made, naming the list item and the meshes; a mesh added after building (as a twin adds
    # its coupled meshes) counts.
    freeze = {"enabled": True, "start_s": 1.0, "awake_meshes": ["plate", "cup"]}
    raw = block(layer(1), freeze)
    raw["walls"].append({"type": "mesh", "name": "plate", "material": "al",
                         "generator": "lander_deck",
                         "params": {"n_sides": 4, "circumradius_m": 0.0015, "thickness_m": 0.001},
                         "position_m": [0.0, 0.005, 0.0]})
    sim = Simulation.from_dict(raw)
    with pytest.raises(InputError) as err:
        sim.step(1)
    assert err.value.path == "dem.freeze.awake_meshes.1"
    assert "'cup' is not a mesh of this scenario; meshes: plate" in str(err.value)
    assert sim.step_count == 0
    cup = Simulation.from_dict(raw)
    plate = cup.meshes["plate"]
    cup.add_mesh("cup", plate.vertices_m + [0.0, 0.01, 0.0], plate.faces, "al")
    cup.step(1)
    assert cup.step_count == 1


def brute_force_update(x, v, w, r, contacts, active, frozen, g, speed, horizon, rose):
    """The frozen-set update of the module docstring (no meshes) over all pairs: the frozen
    and active flags after it."""
    vs = np.sqrt(v[:, 0] ** 2 + v[:, 1] ** 2 + v[:, 2] ** 2)
    ws = r * np.sqrt(w[:, 0] ** 2 + w[:, 1] ** 2 + w[:, 2] ** 2)
    hopping = ~rose & (contacts == 0)
    waker = active & rose & ((vs >= speed) | (ws >= speed) | (contacts == 0))
    candidate = (active & ~waker & ~hopping) | frozen
    travel = (vs + g * horizon) * horizon
    d = x[waker][:, None, :] - x[None, :, :]
    reach = r[waker][:, None] + r[None, :] + 2.0 * r.max() + travel[waker][:, None]
    reached = candidate & ((d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]
                            < reach * reach).any(axis=0))
    now_frozen = (frozen & ~reached) | (candidate & ~frozen & ~reached)
    return now_frozen, active & ~now_frozen | (frozen & reached)


@pytest.mark.parametrize("seed", range(6))
def test_the_hashed_update_marks_what_an_all_pairs_search_marks(seed):
    # A random bed: 600 grains of radius 0.2-0.6 mm, a third frozen, speeds from 1 mm/s to
    # 1 m/s, some without contact, some never below the settled height; the wakers spread
    # over a box five times the size of the frozen grains' box, so that some lie below and
    # beyond it (cells left of the binned candidates' corner). The cell search must find every
    # pair that the all-pairs test finds: equal flags, and the woken count.
    from dem.freeze import update_frozen

    rng = np.random.default_rng(seed)
    n = 600
    r = rng.uniform(0.2e-3, 0.6e-3, n)
    frozen = rng.random(n) < 0.35
    x = rng.uniform(-0.004, 0.004, (n, 3)) * np.where(frozen, 1.0, 5.0)[:, None]
    v = rng.normal(0.0, 1.0, (n, 3)) * rng.choice([1e-3, 0.01, 0.2, 1.0], (n, 1),
                                                 p=[0.4, 0.4, 0.15, 0.05])
    w = rng.normal(0.0, 1.0, (n, 3)) * rng.choice([1.0, 30.0], (n, 1))
    v[frozen] = 0.0
    w[frozen] = 0.0
    contacts = (rng.integers(0, 4, n) * (rng.random(n) < 0.8)).astype(np.int32)
    active = ~frozen & (rng.random(n) > 0.02)  # a few out of the domain: neither
    rose = rng.random(n) < 0.7
    g, speed, horizon = 9.81, 0.005, 2e-3
    expected_frozen, expected_active = brute_force_update(x, v, w, r, contacts, active, frozen,
                                                          g, speed, horizon, rose)
    none = np.zeros((0, 3))
    woken = update_frozen(x, v, w, r, contacts, active, frozen, g, speed, 0.0, horizon, rose,
                          none, np.zeros((0, 3, 3)), np.zeros((0, 6)), np.zeros(0))
    assert np.array_equal(frozen, expected_frozen)
    assert np.array_equal(active, expected_active)
    assert woken > 0 and frozen.sum() > 0  # both rules were exercised
    assert np.all(v[frozen] == 0.0)


def test_grains_below_the_settled_height_freeze_whatever_their_speed():
    # With settled_below_z_m = 2 R the layer (resting on the floor) sliding at 50 mm/s, ten
    # times the freeze speed, freezes at the first update, except what a grain falling at 1 m/s
    # over the centre grain can reach before the next update (0.2 ms: within 2 R + 2 r_max +
    # 0.2 mm = 2.2 mm of it; the centre grain lies 2.1 mm below it, its neighbours 2.34 mm
    # away). That grain, above the height, stays active, and keeps the speed rule once below
    # it: it lands, bounces and freezes only at rest.
    freeze = {"enabled": True, "speed_mps": 0.005, "interval_s": 2e-4, "settled_below_z_m": 2 * R}
    grains = [((x, y, R - 1e-8), (0.05, 0.0, 0.0)) for (x, y, _), _ in layer()]
    grains.append(((2.1 * R, 2.1 * R, R + 0.0021), (0.0, 0.0, -1.0)))
    sim = Simulation.from_dict(block(grains, freeze))
    sim.step(1)
    assert sim.frozen[[0, 1, 2, 3, 5, 6, 7, 8]].all() and not sim.frozen[[4, 9]].any()
    assert np.array_equal(sim.state.velocity_mps[0], np.zeros(3))
    bounced = False
    for _ in range(60):
        sim.step(100)
        bounced |= bool(sim.state.velocity_mps[9, 2] > 0.05)
        if sim.state.position_m[9, 2] < 2 * R:
            assert sim.active[9] or np.linalg.norm(sim.state.velocity_mps[9]) == 0.0
    assert bounced


def test_freezing_is_inert_before_its_start_and_checkpoints_carry_the_frozen_set():
    grains = layer()
    plain = Simulation.from_dict(block(grains))
    late = Simulation.from_dict(block(grains, {"enabled": True, "start_s": 1.0}))
    plain.step(3000)
    late.step(3000)
    for key, value in plain.checkpoint().items():
        assert np.array_equal(value, late.checkpoint()[key]), key
    # with updates: 12000 steps at once = 6000, checkpoint, restore into a new run, 6000
    freeze = {"enabled": True, "speed_mps": 0.005, "interval_s": 2e-4}
    whole = Simulation.from_dict(block(grains, freeze))
    whole.step(12000)
    half = Simulation.from_dict(block(grains, freeze))
    half.step(6000)
    resumed = Simulation.from_dict(block(grains, freeze))
    resumed.restore(half.checkpoint())
    resumed.step(6000)
    assert whole.frozen.any()
    for key, value in whole.checkpoint().items():
        assert np.array_equal(value, resumed.checkpoint()[key]), key


@pytest.mark.parametrize("key, value", [("speed_mps", 0.0), ("interval_s", -1.0),
                                        ("tool_distance_m", -0.001), ("speed", 0.01)])
def test_bad_freeze_input_names_the_key(key, value):
    with pytest.raises(InputError) as err:
        Simulation.from_dict(block(layer(1), {"enabled": True, key: value}))
    assert "freeze" in str(err.value)
