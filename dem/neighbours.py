"""Half Verlet neighbour lists from hashed linked cells, with per-pair contact history across rebuilds.

A build fills row i of ``neighbours[n, capacity]`` (int32 indices j > i, sorted, the first
``count[i]`` valid), then compacts the rows into the ``PairTable`` the force kernel walks (CSR:
the pairs of i are ``start[i]:start[i + 1]``, in row order), so that the per-pair arrays, the
history ``shear[P, 3]`` and ``roll[P, 3]`` and the reaction scratch, hold no padding and are read
front to back. Each pair is evaluated once, from its lower index. The force kernel works on
``BLOCKS`` blocks of consecutive particles: a pair within a block adds its reaction to j at
once, a pair crossing into a later block (the tail ``split[i]:start[i + 1]`` of a row) stores it
in its slot ``cross_slot[p]`` of the reaction scratch, where the slots of the crossing pairs of
each j are consecutive (``cross_start``), so that a second pass reads them front to back.
``reverse_start[n+1]`` with ``reverse_slot[P]`` lists every pair by its second member j (slots
i * capacity + b of ``neighbours``, i increasing) for other pair terms.

Each particle has a margin s_i, a pair is listed when ``|x_i - x_j| < R_i + R_j + s_i + s_j``, and
the list stays valid until some particle has moved more than its margin since the build
(``max_excess2``): an unlisted pair can then not touch. The margin is skin/2, or for a particle
moving at speed v at the build ``v LOOKAHEAD_STEPS dt`` up to ``MAX_MARGIN_RADII`` R_max: a few
grains thrown at 15 m/s would otherwise force a rebuild every 2-3 steps (measured on the Dual-Rasp
studies). The rows of these wide particles are filled by a serial pass (``_fill_wide``) that
searches as many cells as their reach needs. A rebuild remaps the history of every pair still
listed by a merge of the old and new sorted rows; pairs no longer listed are not in contact, and
their history is zero anyway. Which extra (not touching) pairs are listed changes no result. When a
row would exceed the capacity, ``build`` grows it and builds again.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

CAPACITY_GROWTH = 1.5
"""Factor applied to the required row length when a build overflows."""

BLOCKS = 8
"""The force kernel's work items: particles i in [b B, (b + 1) B), B = ceil(n / BLOCKS). A pair
inside a block adds its reaction to j directly; a pair that crosses into a later block stores it
for a gather pass. Few blocks keep that crossing share small (blocks are slabs of the cell
order); the count is fixed so that the sums do not depend on the thread count."""


LOOKAHEAD_STEPS = 50
"""A particle's margin covers this many steps at its speed at the build (at least skin/2)."""

MAX_MARGIN_RADII = 2.0
"""Largest margin, in largest radii: bounds the rows of fast particles inside a dense bed."""


@njit(cache=True)
def max_excess2(position_m, reference_m, margin2_m2, active):
    """Largest excess d_i² - s_i² of an active particle's squared displacement since the
    reference positions over its squared margin (m²), or 0: the list is stale if positive."""
    worst = 0.0
    for i in range(position_m.shape[0]):
        if active[i]:
            dx = position_m[i, 0] - reference_m[i, 0]
            dy = position_m[i, 1] - reference_m[i, 1]
            dz = position_m[i, 2] - reference_m[i, 2]
            excess = dx * dx + dy * dy + dz * dz - margin2_m2[i]
            if excess > worst:
                worst = excess
    return worst


@njit(cache=True)
def _set_margins(velocity_mps, active, half_skin_m, lookahead_s, max_margin_m, margin_m,
                 margin2_m2):
    """Margin of each particle: max(skin/2, min(|v| lookahead, max_margin)) (inactive: skin/2).
    Returns the number of wide particles (margin above skin/2)."""
    wide = 0
    for i in range(margin_m.shape[0]):
        s = half_skin_m
        if active[i]:
            v = math.sqrt(velocity_mps[i, 0] ** 2 + velocity_mps[i, 1] ** 2
                          + velocity_mps[i, 2] ** 2)
            s = max(half_skin_m, min(v * lookahead_s, max_margin_m))
        if s > half_skin_m:
            wide += 1
        margin_m[i] = s
        margin2_m2[i] = s * s
    return wide


@njit(cache=True, inline="always")
def cell_key(cx, cy, cz):
    """One int64 per cell; distinct for the cells of any cube less than 2**20 cells wide."""
    return cx * 4398046511104 + cy * 2097152 + cz


@njit(cache=True, inline="always")
def bucket(cx, cy, cz, ny, nz, mask):
    """Hash-table bucket of cell (cx, cy, cz): its index in a grid of ny × nz columns, wrapped
    (& mask), so that neighbouring cells of the bulk are neighbouring buckets."""
    return ((cx * ny + cy) * nz + cz) & mask


@njit(cache=True)
def bin_particles(position_m, radius_m, margin_m, active, cell_m):
    """Counting sort of the active particles into the buckets of a hash table of cubic cells of
    edge `cell_m` (at least twice as many buckets as particles, so that grains thrown far from
    the bed cost no empty cells and never coarsen the cells).

    Returns:
        (lo[3], cell_m, ny, nz, mask, cell_start[buckets + 1], cell_particles[n_active],
        cell_keys[n_active], cell_points[n_active, 5]): cell (cx, cy, cz) = floor((x - lo) /
        cell_m) is in bucket ``bucket(cx, cy, cz, ny, nz, mask)``; ``cell_keys`` tells the
        particles of colliding cells apart; ``cell_points`` holds x, y, z, radius and margin in
        bucket order, read front to back by the search.
    """
    n = position_m.shape[0]
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    n_active = 0
    for i in range(n):
        if active[i]:
            n_active += 1
            for k in range(3):
                lo[k] = min(lo[k], position_m[i, k])
                hi[k] = max(hi[k], position_m[i, k])
    if n_active == 0:
        lo[:] = 0.0
        hi[:] = 0.0
    ny = int((hi[1] - lo[1]) / cell_m) + 1
    nz = int((hi[2] - lo[2]) / cell_m) + 1
    buckets = 1
    while buckets < 2 * n_active:
        buckets *= 2
    mask = buckets - 1
    key_of = np.empty(n, np.int64)
    bucket_of = np.empty(n, np.int64)
    cell_start = np.zeros(buckets + 1, np.int64)
    for i in range(n):
        if active[i]:
            cx = int((position_m[i, 0] - lo[0]) / cell_m)
            cy = int((position_m[i, 1] - lo[1]) / cell_m)
            cz = int((position_m[i, 2] - lo[2]) / cell_m)
            key_of[i] = cell_key(cx, cy, cz)
            bucket_of[i] = bucket(cx, cy, cz, ny, nz, mask)
            cell_start[bucket_of[i] + 1] += 1
    for b in range(buckets):
        cell_start[b + 1] += cell_start[b]
    fill = cell_start[:-1].copy()
    cell_particles = np.empty(n_active, np.int64)
    cell_keys = np.empty(n_active, np.int64)
    cell_points = np.empty((n_active, 5))
    for i in range(n):
        if active[i]:
            f = fill[bucket_of[i]]
            cell_particles[f] = i
            cell_keys[f] = key_of[i]
            for k in range(3):
                cell_points[f, k] = position_m[i, k]
            cell_points[f, 3] = radius_m[i]
            cell_points[f, 4] = margin_m[i]
            fill[bucket_of[i]] += 1
    return lo, cell_m, ny, nz, mask, cell_start, cell_particles, cell_keys, cell_points


@njit(cache=True)
def _insert(neighbours, count, i, j):
    """Add j to row i, keeping it sorted; a row past capacity only counts."""
    m = count[i]
    if m < neighbours.shape[1]:
        p = m
        while p > 0 and neighbours[i, p - 1] > j:
            neighbours[i, p] = neighbours[i, p - 1]
            p -= 1
        neighbours[i, p] = j
    count[i] = m + 1


@njit(cache=True, parallel=True)
def _fill_rows(position_m, radius_m, active, skin_m, margin_m, lo, cell_m, ny, nz, mask,
               cell_start, cell_particles, cell_keys, cell_points, neighbours, count):
    """Fill each active row with the sorted indices within reach, leaving out wide particles
    (margin above skin/2: ``_fill_wide`` adds their pairs); rows past capacity keep counting
    (``count[i]`` > capacity) without writing. The candidate test is one branch (``&``, not
    ``and``): j > i alone would be a coin toss for the branch predictor."""
    capacity = neighbours.shape[1]
    half_skin_m = 0.5 * skin_m
    for i in prange(position_m.shape[0]):
        count[i] = 0
        if not active[i] or margin_m[i] > half_skin_m:
            continue
        xi = position_m[i, 0]
        yi = position_m[i, 1]
        zi = position_m[i, 2]
        ri = radius_m[i]
        cx = int((xi - lo[0]) / cell_m)
        cy = int((yi - lo[1]) / cell_m)
        cz = int((zi - lo[2]) / cell_m)
        m = 0
        for ax in range(cx - 1, cx + 2):
            for ay in range(cy - 1, cy + 2):
                # cells z - 1, z, z + 1 of a column are consecutive buckets: one scan (two
                # where the table wraps between them), keys within 1 of the middle cell's
                key = cell_key(ax, ay, cz)
                b0 = bucket(ax, ay, cz - 1, ny, nz, mask)
                b2 = bucket(ax, ay, cz + 1, ny, nz, mask)
                for part in range(1 + (b0 > b2)):
                    first = cell_start[b0] if part == 0 else 0
                    last = cell_start[b2 + 1] if b0 <= b2 or part == 1 else cell_start[mask + 1]
                    for idx in range(first, last):
                        j = cell_particles[idx]
                        dx = xi - cell_points[idx, 0]
                        dy = yi - cell_points[idx, 1]
                        dz = zi - cell_points[idx, 2]
                        reach = ri + cell_points[idx, 3] + skin_m
                        if ((dx * dx + dy * dy + dz * dz < reach * reach) & (j > i)
                                & (abs(cell_keys[idx] - key) <= 1)
                                & (cell_points[idx, 4] <= half_skin_m)):
                            if m < capacity:  # written out: a helper taking arrays costs
                                p = m         # reference counting in a parallel loop
                                while p > 0 and neighbours[i, p - 1] > j:
                                    neighbours[i, p] = neighbours[i, p - 1]
                                    p -= 1
                                neighbours[i, p] = j
                            m += 1
        count[i] = m


@njit(cache=True)
def _fill_wide(position_m, radius_m, active, skin_m, margin_m, lo, cell_m, ny, nz, mask,
               cell_start, cell_particles, cell_keys, cell_points, neighbours, count):
    """Add every pair with a wide particle w (margin above skin/2) within reach R_w + R_j + s_w
    + s_j to row min(w, j), searching as many cells around w as the largest reach needs."""
    n = position_m.shape[0]
    half_skin_m = 0.5 * skin_m
    r_max = 0.0
    s_max = 0.0
    for i in range(n):
        if active[i]:
            r_max = max(r_max, radius_m[i])
            s_max = max(s_max, margin_m[i])
    for w in range(n):
        if not active[w] or margin_m[w] <= half_skin_m:
            continue
        k = int((radius_m[w] + r_max + margin_m[w] + s_max) / cell_m) + 1
        cx = int((position_m[w, 0] - lo[0]) / cell_m)
        cy = int((position_m[w, 1] - lo[1]) / cell_m)
        cz = int((position_m[w, 2] - lo[2]) / cell_m)
        for ax in range(cx - k, cx + k + 1):
            for ay in range(cy - k, cy + k + 1):
                for az in range(cz - k, cz + k + 1):
                    key = cell_key(ax, ay, az)
                    b = bucket(ax, ay, az, ny, nz, mask)
                    for idx in range(cell_start[b], cell_start[b + 1]):
                        j = cell_particles[idx]
                        if cell_keys[idx] != key or j == w or (j < w and margin_m[j] > half_skin_m):
                            continue  # a pair of two wide particles is added from the first
                        dx = position_m[w, 0] - position_m[j, 0]
                        dy = position_m[w, 1] - position_m[j, 1]
                        dz = position_m[w, 2] - position_m[j, 2]
                        reach = radius_m[w] + radius_m[j] + (margin_m[w] + margin_m[j])
                        if dx * dx + dy * dy + dz * dz < reach * reach:
                            _insert(neighbours, count, min(w, j), max(w, j))


@njit(cache=True)
def _compact(neighbours, count, start, partner, split, reverse_start, reverse_slot, cross_start,
             cross_slot):
    """Fill the CSR rows (``start``, ``partner``, ``split``), the reverse index of all pairs
    grouped by j, i increasing (``reverse_start``, ``reverse_slot`` = i * capacity + b) and the
    slots of the pairs that cross a block boundary in the same grouping (``cross_start``;
    ``cross_slot[p]``, the slot of crossing pair p)."""
    n, capacity = neighbours.shape
    block = block_size(n)
    start[0] = 0
    reverse_start[:] = 0
    cross_start[:] = 0
    for i in range(n):
        start[i + 1] = start[i] + count[i]
        block_end = (i // block + 1) * block
        split[i] = start[i + 1]
        for b in range(count[i]):
            j = neighbours[i, b]
            partner[start[i] + b] = j
            reverse_start[j + 1] += 1
            if j >= block_end:
                cross_start[j + 1] += 1
                if split[i] == start[i + 1]:
                    split[i] = start[i] + b
    for j in range(n):
        reverse_start[j + 1] += reverse_start[j]
        cross_start[j + 1] += cross_start[j]
    fill = reverse_start[:-1].copy()
    cross_fill = cross_start[:-1].copy()
    for i in range(n):
        for b in range(count[i]):
            j = neighbours[i, b]
            reverse_slot[fill[j]] = i * capacity + b
            fill[j] += 1
            if start[i] + b >= split[i]:
                cross_slot[start[i] + b] = cross_fill[j]
                cross_fill[j] += 1


@njit(cache=True)
def block_size(n):
    """Particles per block of the force kernel: ``BLOCKS`` blocks whatever the thread count."""
    return max(1, (n + BLOCKS - 1) // BLOCKS)


@njit(cache=True, parallel=True)
def _remap_history(old_start, old_partner, old_shear, old_roll, start, partner, shear, roll):
    """Copy the history of pairs present in both the old and the new sorted rows; zero the rest."""
    for i in prange(start.shape[0] - 1):
        a = old_start[i]
        na = old_start[i + 1]
        for p in range(start[i], start[i + 1]):
            j = partner[p]
            while a < na and old_partner[a] < j:
                a += 1
            if a < na and old_partner[a] == j:
                for k in range(3):
                    shear[p, k] = old_shear[a, k]
                    roll[p, k] = old_roll[a, k]
            else:
                for k in range(3):
                    shear[p, k] = 0.0
                    roll[p, k] = 0.0


@njit(cache=True)
def _set_entries(start, partner, rows, cols, shear_in, roll_in, shear, roll):
    """Write history entries (rows[k], cols[k]) into the matching pairs; False if one is missing."""
    for k in range(rows.shape[0]):
        i = rows[k]
        found = False
        for p in range(start[i], start[i + 1]):
            if partner[p] == cols[k]:
                for d in range(3):
                    shear[p, d] = shear_in[k, d]
                    roll[p, d] = roll_in[k, d]
                found = True
                break
        if not found:
            return False
    return True


@njit(cache=True)
def _row_max(count):
    worst = 0
    for i in range(count.shape[0]):
        if count[i] > worst:
            worst = count[i]
    return worst


class PairTable(NamedTuple):
    """The compact (CSR) form of the half list that the force kernels walk, with their scratch.

    Attributes:
        start: [n + 1] int64, the pairs of particle i are ``start[i]:start[i + 1]``.
        partner: [P] int32, the second member j > i of each pair, increasing along a row.
        split: [n] int64, the pairs ``split[i]:start[i + 1]`` of row i cross into a later block
            (``block_size``); those before it have j in the block of i.
        cross_start: [n + 1] int64, the crossing pairs of particle j (as its second member) have
            the slots ``cross_start[j]:cross_start[j + 1]``, i increasing.
        cross_slot: [P] int32, the slot of each crossing pair (the entries of other pairs are
            not used).
        reaction: [C, 8] float64 scratch, a row per slot of the C crossing pairs, so that the
            gather pass reads it front to back: force (N) and torque (N m) of the pair on j,
            its overlap (m; 0 when not in contact) and smaller radius (m).
        near_planes: [n] int64, bit p set when plane p was within reach of particle i at the
            build (gap below R_i + 2 s_i); the kernels visit only these planes (and those with
            history).
        planes_stale: [1] int64, 1 until a kernel has filled ``near_planes`` after a build.
        margin_m: [n] float64, the margin s_i of each particle at the build (m).
    """

    start: np.ndarray
    partner: np.ndarray
    split: np.ndarray
    cross_start: np.ndarray
    cross_slot: np.ndarray
    reaction: np.ndarray
    near_planes: np.ndarray
    planes_stale: np.ndarray
    margin_m: np.ndarray


class NeighbourList:
    """Allocation, rebuild and capacity growth of the half neighbour list with its history.

    Attributes:
        neighbours: [n, capacity] int32, row i lists its partners j > i, sorted, ``count[i]`` of
            them (the rows are built here, then compacted into ``pair_out``).
        count: [n] int32.  capacity: row length of ``neighbours``.
        reverse_start, reverse_slot: the reverse index, slots i * capacity + b grouped by j.
        shear, roll: [P, 3] tangential and rolling history of each listed pair, in the order of
            ``pair_out.partner`` (row by row).
        pair_out: the ``PairTable`` the force kernels walk.
        margin_m, margin2_m2: [n] margin s_i of each particle (m) and its square (m²).
        reference_m: [n, 3] positions at the build.

    Args:
        n: number of particles.
        skin_m: Verlet skin (m); pairs with a gap below it are listed (twice the least margin).
        max_radius_m: largest particle radius (m); cells have edge 2 R_max + skin.
        capacity: initial row capacity.
        dt_s: time step (s); a moving particle's margin covers ``LOOKAHEAD_STEPS`` of them
            (0: every margin is skin/2).
    """

    def __init__(self, n: int, skin_m: float, max_radius_m: float, capacity: int = 10,
                 dt_s: float = 0.0):
        self.skin_m = float(skin_m)
        self.cell_m = 2.0 * float(max_radius_m) + self.skin_m
        self.lookahead_s = LOOKAHEAD_STEPS * float(dt_s)
        self.max_margin_m = max(MAX_MARGIN_RADII * float(max_radius_m), 0.5 * self.skin_m)
        self.margin_m = np.full(n, 0.5 * self.skin_m)
        self.margin2_m2 = self.margin_m**2
        self.rebuilds = 0
        self.capacity = int(capacity)
        self.reference_m = np.zeros((n, 3))
        self.neighbours = np.zeros((n, self.capacity), np.int32)
        self.count = np.zeros(n, np.int32)
        self.shear = np.zeros((0, 3))
        self.roll = np.zeros((0, 3))
        self.reverse_start = np.zeros(n + 1, np.int64)
        self.reverse_slot = np.zeros(0, np.int64)
        self.pair_out = PairTable(np.zeros(n + 1, np.int64), np.zeros(0, np.int32),
                                  np.zeros(n, np.int64), np.zeros(n + 1, np.int64),
                                  np.zeros(0, np.int32), np.zeros((0, 8)), np.zeros(n, np.int64),
                                  np.ones(1, np.int64), self.margin_m)

    def needs_rebuild(self, position_m: np.ndarray, active: np.ndarray) -> bool:
        """True once some active particle moved more than its margin since the last build."""
        return max_excess2(position_m, self.reference_m, self.margin2_m2, active) > 0.0

    def build(self, position_m, radius_m, active, velocity_mps=None) -> None:
        """Rebuild the rows, growing the capacity until they fit, and carry the history over;
        margins from `velocity_mps` (None: skin/2 for all)."""
        n = len(radius_m)
        wide = 0
        if velocity_mps is not None and self.lookahead_s > 0.0:
            wide = _set_margins(velocity_mps, active, 0.5 * self.skin_m, self.lookahead_s,
                                self.max_margin_m, self.margin_m, self.margin2_m2)
        else:
            self.margin_m[:] = 0.5 * self.skin_m
            self.margin2_m2[:] = self.margin_m**2
        while True:
            grid = bin_particles(position_m, radius_m, self.margin_m, active, self.cell_m)
            if self.neighbours.shape[1] != self.capacity:
                self.neighbours = np.empty((n, self.capacity), np.int32)
            _fill_rows(position_m, radius_m, active, self.skin_m, self.margin_m, *grid,
                       self.neighbours, self.count)
            if wide:
                _fill_wide(position_m, radius_m, active, self.skin_m, self.margin_m, *grid,
                           self.neighbours, self.count)
            longest = _row_max(self.count)
            if longest <= self.capacity:
                break
            self.capacity = int(math.ceil(longest * CAPACITY_GROWTH))
        old = self.pair_out
        pairs = int(self.count.sum())
        table = PairTable(np.empty(n + 1, np.int64), np.empty(pairs, np.int32), old.split,
                          old.cross_start, np.empty(pairs, np.int32), old.reaction,
                          old.near_planes, np.ones(1, np.int64), self.margin_m)
        self.reverse_slot = np.empty(pairs, np.int64)
        _compact(self.neighbours, self.count, table.start, table.partner, table.split,
                 self.reverse_start, self.reverse_slot, table.cross_start, table.cross_slot)
        crossing = int(table.cross_start[n])
        if len(old.reaction) != crossing:
            table = table._replace(reaction=np.zeros((crossing, 8)))
        shear = np.empty((pairs, 3))
        roll = np.empty((pairs, 3))
        _remap_history(old.start, old.partner, self.shear, self.roll, table.start,
                       table.partner, shear, roll)
        self.shear, self.roll, self.pair_out = shear, roll, table
        self.reference_m[:] = position_m
        self.rebuilds += 1

    def history_entries(self):
        """Pairs (i < j) with a non-zero history: (rows[K], cols[K], shear[K,3], roll[K,3])."""
        table = self.pair_out
        nonzero = np.flatnonzero(np.any(self.shear != 0, axis=1) | np.any(self.roll != 0, axis=1))
        rows = np.repeat(np.arange(len(self.count)), np.diff(table.start))[nonzero]
        return (rows.astype(np.int64), table.partner[nonzero].astype(np.int64),
                self.shear[nonzero].copy(), self.roll[nonzero].copy())

    def set_history(self, rows, cols, shear, roll) -> None:
        """Inverse of ``history_entries`` after a build (every entry must be a listed pair)."""
        self.shear[:] = 0.0
        self.roll[:] = 0.0
        ok = _set_entries(self.pair_out.start, self.pair_out.partner, np.asarray(rows, np.int64),
                          np.asarray(cols, np.int64), np.asarray(shear, np.float64).reshape(-1, 3),
                          np.asarray(roll, np.float64).reshape(-1, 3), self.shear, self.roll)
        if not ok:
            raise ValueError("checkpoint history names a pair that is not in contact range")

    def pairs(self) -> np.ndarray:
        """Listed pairs (i, j), i < j, shape [P, 2], sorted; for tests and checkpoints."""
        table = self.pair_out
        rows = np.repeat(np.arange(len(self.count)), np.diff(table.start))
        return np.stack([rows, table.partner.astype(np.int64)], axis=1)
