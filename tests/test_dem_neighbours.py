"""Verlet neighbour lists: equal to brute force, overflow handled, history survives a rebuild."""

import numpy as np

from dem.neighbours import LOOKAHEAD_STEPS, MAX_MARGIN_RADII, NeighbourList


def brute_force_pairs(position, radius, skin, active, margin=None):
    """All (i, j), i < j, with |x_i - x_j| < R_i + R_j + s_i + s_j (margins s, default skin/2),
    by the O(N²) definition."""
    d = np.linalg.norm(position[:, None, :] - position[None, :, :], axis=2)
    margin = np.full(len(radius), 0.5 * skin) if margin is None else margin
    reach = radius[:, None] + radius[None, :] + (margin[:, None] + margin[None, :])
    both = active[:, None] & active[None, :]
    i, j = np.nonzero(np.triu((d < reach) & both, k=1))
    return np.stack([i, j], axis=1)


def cloud(n=600, seed=1):
    rng = np.random.default_rng(seed)
    position = rng.uniform(0, 0.01, (n, 3))
    position[: n // 10] += 0.05  # a far, sparse group: grid spans a large empty region
    radius = rng.uniform(0.2e-3, 0.5e-3, n)
    return position, radius


def test_list_equals_brute_force_including_inactive_particles():
    position, radius = cloud()
    active = np.ones(len(radius), bool)
    active[::7] = False
    skin = 0.15e-3
    nl = NeighbourList(len(radius), skin, radius.max())
    nl.build(position, radius, active)
    np.testing.assert_array_equal(nl.pairs(), brute_force_pairs(position, radius, skin, active))
    # every row is sorted, holds only j > i, and the reverse index finds every pair from j
    for i in range(len(radius)):
        row = nl.neighbours[i, : nl.count[i]]
        assert np.all(np.diff(row) > 0) and np.all(row > i)
    for j in range(len(radius)):
        slots = nl.reverse_slot[nl.reverse_start[j]: nl.reverse_start[j + 1]]
        rows, b = np.divmod(slots, nl.capacity)
        np.testing.assert_array_equal(nl.neighbours[rows, b], j)
        np.testing.assert_array_equal(rows, np.sort(rows))
    assert nl.reverse_start[-1] == len(nl.pairs())


def test_overflow_grows_capacity_and_replays():
    position, radius = cloud()
    active = np.ones(len(radius), bool)
    nl = NeighbourList(len(radius), 0.15e-3, radius.max(), capacity=1)
    nl.build(position, radius, active)
    longest = int(nl.count.max())
    assert longest > 1 and nl.capacity >= longest  # overflowed on purpose, then reallocated
    np.testing.assert_array_equal(nl.pairs(), brute_force_pairs(position, radius, 0.15e-3, active))


def test_history_survives_rebuild_and_moves_with_the_pair():
    position, radius = cloud(200)
    active = np.ones(len(radius), bool)
    nl = NeighbourList(len(radius), 0.15e-3, radius.max())
    nl.build(position, radius, active)
    rows = np.repeat(np.arange(len(radius)), nl.count)
    cols = np.concatenate([nl.neighbours[i, : nl.count[i]] for i in range(len(radius))])
    # tag every directed entry with its (i, j)
    for i, j in zip(rows, cols):
        b = list(nl.neighbours[i, : nl.count[i]]).index(j)
        nl.shear[nl.pair_out.start[i] + b] = (i, j, 1.0)
        nl.roll[nl.pair_out.start[i] + b] = (j, i, 2.0)
    moved = position.copy()
    moved[:, 0] += np.linspace(0, 0.2e-3, len(radius))  # reorders some rows
    assert nl.needs_rebuild(moved, active)
    nl.build(moved, radius, active)
    kept = 0
    for i in range(len(radius)):
        for b in range(nl.count[i]):
            j = nl.neighbours[i, b]
            if j in cols[rows == i]:
                np.testing.assert_array_equal(nl.shear[nl.pair_out.start[i] + b], (i, j, 1.0))
                np.testing.assert_array_equal(nl.roll[nl.pair_out.start[i] + b], (j, i, 2.0))
                kept += 1
            else:
                p = nl.pair_out.start[i] + b
                assert not nl.shear[p].any() and not nl.roll[p].any()
    assert kept > 0.5 * len(rows)  # most pairs survive the shift


def test_fast_particles_get_wide_margins_and_the_list_holds_until_one_is_used_up():
    position, radius = cloud()
    active = np.ones(len(radius), bool)
    active[::11] = False
    rng = np.random.default_rng(2)
    velocity = np.zeros_like(position)
    fast = np.arange(0, len(radius), 7)
    velocity[fast] = rng.normal(size=(len(fast), 3)) * 8.0  # a few at 1-30 m/s, as thrown grains
    skin, dt = 0.15e-3, 2e-6
    nl = NeighbourList(len(radius), skin, radius.max(), dt_s=dt)
    nl.build(position, radius, active, velocity)
    speed = np.linalg.norm(velocity, axis=1)
    margin = np.where(active, np.clip(speed * LOOKAHEAD_STEPS * dt, 0.5 * skin,
                                      MAX_MARGIN_RADII * radius.max()), 0.5 * skin)
    np.testing.assert_allclose(nl.margin_m, margin, rtol=1e-15)
    assert (margin == MAX_MARGIN_RADII * radius.max()).any()  # some margins are capped
    assert (nl.margin_m > 0.5 * skin).sum() > 50
    np.testing.assert_array_equal(nl.pairs(),
                                  brute_force_pairs(position, radius, skin, active, margin))
    for i in range(len(radius)):
        row = nl.neighbours[i, : nl.count[i]]
        assert np.all(np.diff(row) > 0) and np.all(row > i)
    # valid while every particle stays within its margin, stale once one leaves it
    direction = rng.normal(size=position.shape)
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    moved = position + 0.99 * margin[:, None] * direction
    assert not nl.needs_rebuild(moved, active)
    moved[fast[1]] = position[fast[1]] + 1.01 * margin[fast[1]] * direction[fast[1]]
    assert nl.needs_rebuild(moved, active)
