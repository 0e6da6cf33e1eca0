"""Optional freezing of resting grains (off by default): fixed obstacles, not integrated.

Issue 6 allows "particles far from every moving tool may be frozen ... as long as the accounting
still adds up". With ``dem.freeze.enabled`` a grain at rest becomes *frozen* at an update of the
frozen set (every ``interval_s`` from ``start_s``): it keeps its position, status and contact
histories, its velocity and spin are set to zero, it is not integrated, its contacts with other
frozen grains, planes and meshes are not evaluated, and it still pushes on the active grains
that touch it as a fixed sphere (``dem.forces.pair_forces``). It is counted as before (its
status stays the one it had: frozen grains are in the bed, never deleted).

At an update, with H = ``interval_s`` (the time to the next update) and |g| gravity:

* *wakers*: active grains that move (speed |v| or rim speed r|ω| at least ``speed_mps``) or
  touch nothing (in flight, they accelerate);
* a frozen grain j *wakes* when a waker i could reach it before the next update,
  |x_i − x_j| < r_i + r_j + 2 r_max + (|v_i| + |g| H) H (its own travel, plus one grain between
  them that it may strike on), or when it lies within ``tool_distance_m`` plus the travel
  (point-speed bound × H) of a *moving* mesh: a mesh whose points may move at ``speed_mps`` or
  more (|v_o| + |ω| × the farthest vertex from the frame origin), or one of ``awake_meshes``,
  distance taken to the mesh's bounding box in its own frame;
* an active grain *freezes* when it touches something (contact count > 0), moves slower than
  ``speed_mps`` (|v| and r|ω|), lies farther than ``tool_distance_m`` from every moving mesh and
  no waker could reach it (the wake rule above, so no grain freezes and wakes at once);
* with ``settled_below_z_m``, a grain whose centre has stayed below that height at every update
  since ``start_s`` is no waker and, touching something, freezes whatever its speed (still not
  near a moving mesh nor in a waker's reach): the bed below a height is dropped from the active
  set while nothing comes near it; a grain that was above it (thrown, or falling from the cup)
  keeps the speed rule, so it lands and bounces as before.

What it changes, by construction: between two updates a frozen grain does not yield to a grain
slower than ``speed_mps`` resting on it, nor to a push passed on through two or more active grains
(it acts as a rigid wall there, of infinite mass: a grain bounces off it harder than off a free
grain); frozen grains touch no mesh: a mesh slower than ``speed_mps`` passes through them and a
tool resting on them does not feel them (name it in ``awake_meshes`` to keep the grains near it
active); a grain creeping slower than ``speed_mps`` stops.
Measured effects: docs/dual_rasp_studies.md ("What the cup keeps").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from dem.neighbours import bin_particles, bucket, cell_key
from dem.schema import block, spec


@block
class FreezeConfig:
    """Freezing of resting grains far from moving meshes (module docstring); off by default."""

    enabled: bool = spec("freeze resting grains (fixed obstacles, not integrated)", default=False)
    start_s: float = spec("no grain freezes before this simulated time", unit="s", default=0.0,
                          ge=0)
    speed_mps: float = spec("at rest: speed |v| and rim speed r|ω| below this; a mesh moves "
                            "when its points may move this fast", unit="m/s", default=0.005, gt=0)
    tool_distance_m: float = spec("no grain freezes this close to a moving mesh's bounding box",
                                  unit="m", default=0.005, ge=0)
    interval_s: float = spec("time between two updates of the frozen set (rounded to whole "
                             "steps, at least one)", unit="s", default=0.002, gt=0)
    awake_meshes: list[str] = spec("meshes that count as moving whatever their speed (no grain "
                                   "freezes near them, e.g. a cup whose contents are measured)",
                                   default=[])
    settled_below_z_m: float | None = spec(
        "grains whose centre has stayed below this height (world z) since start_s count as at "
        "rest whatever their speed while they touch something, and wake no frozen grain: a bed "
        "whose own slow settling does not matter (null: off)", unit="m", default=None)


class Freezer:
    """The frozen set of a ``Simulation`` and its updates (module docstring).

    Args:
        config: the ``dem.freeze`` block (enabled).
        dt_s: the simulation's step.
    """

    def __init__(self, config: FreezeConfig, dt_s: float):
        self.config = config
        self.interval_steps = max(1, int(round(config.interval_s / dt_s)))
        self.horizon_s = self.interval_steps * dt_s
        self.start_step = int(math.ceil(config.start_s / dt_s - 1e-9))
        self.updates = 0
        self.rose: np.ndarray | None = None  # above settled_below_z_m at an update since start
        self._n_meshes = -1  # the meshes' boxes and extents, computed at the first update
        self._box_m: np.ndarray | None = None  # [meshes, 6] min/max per axis, mesh frame
        self._extent_m: np.ndarray | None = None  # [meshes] farthest vertex from the origin

    def next_update(self, step: int) -> int:
        """The first step index >= `step` at which the frozen set is updated."""
        if step <= self.start_step:
            return self.start_step
        late = (step - self.start_step) % self.interval_steps
        return step if late == 0 else step + self.interval_steps - late

    def update(self, state, active: np.ndarray, frozen: np.ndarray, gravity_mps2,
               mesh_set) -> tuple[int, int]:
        """Wake, then freeze (module docstring) the grains of `state`, in place on `active`,
        `frozen` and the velocities of the grains frozen; `mesh_set`: the simulation's
        ``dem.mesh_contact.MeshSet``. Returns (frozen now, woken by this update)."""
        c = self.config
        if self._n_meshes != len(mesh_set.walls):  # bounding boxes in the mesh frames
            vertices = [w.vertices_m for w in mesh_set.walls]
            self._box_m = np.array([[f(v[:, a]) for a in range(3) for f in (np.min, np.max)]
                                    for v in vertices], np.float64).reshape(-1, 6)
            self._extent_m = np.array([np.linalg.norm(v, axis=1).max() for v in vertices],
                                      np.float64)
            self._n_meshes = len(vertices)
        box = self._box_m
        position, _, rotation, linear, angular = mesh_set.motion
        point_speed = (np.linalg.norm(linear, axis=1)
                       + np.linalg.norm(angular, axis=1) * self._extent_m)
        moving = (point_speed >= c.speed_mps) | np.isin(mesh_set.names, c.awake_meshes)
        settled_z = -math.inf if c.settled_below_z_m is None else c.settled_below_z_m
        if self.rose is None:
            self.rose = np.zeros(len(frozen), bool)
        self.rose |= state.position_m[:, 2] >= settled_z
        woken = update_frozen(state.position_m, state.velocity_mps, state.angular_velocity_radps,
                              state.radius_m, state.contact_count, active, frozen,
                              float(np.linalg.norm(gravity_mps2)), c.speed_mps,
                              c.tool_distance_m, self.horizon_s, self.rose, position[moving],
                              rotation[moving], box[moving], point_speed[moving] * self.horizon_s)
        self.updates += 1
        return int(frozen.sum()), int(woken)


@njit(cache=True)
def _box_distance(px, py, pz, origin, rotation, box):
    """Distance (m) from a world point to an axis-aligned box of a mesh frame (0 inside)."""
    dx = px - origin[0]
    dy = py - origin[1]
    dz = pz - origin[2]
    gap2 = 0.0
    for a in range(3):
        local = rotation[0, a] * dx + rotation[1, a] * dy + rotation[2, a] * dz
        below = box[2 * a] - local
        above = local - box[2 * a + 1]
        if below > 0.0:
            gap2 += below * below
        elif above > 0.0:
            gap2 += above * above
    return math.sqrt(gap2)


@njit(cache=True)
def _near_tool(i, position_m, tool_m, mesh_origin, mesh_rotation, mesh_box, mesh_travel):
    for m in range(mesh_origin.shape[0]):
        if _box_distance(position_m[i, 0], position_m[i, 1], position_m[i, 2], mesh_origin[m],
                         mesh_rotation[m], mesh_box[m]) < tool_m + mesh_travel[m]:
            return True
    return False


@njit(cache=True)
def update_frozen(position_m, velocity_mps, angular_velocity_radps, radius_m, contact_count,
                  active, frozen, gravity_mps2, speed_mps, tool_m, horizon_s, rose,
                  mesh_origin, mesh_rotation, mesh_box, mesh_travel):
    """One update of the frozen set (module docstring), in place on `active` and `frozen`.

    The frozen-or-resting candidates are binned in the hashed cells of ``dem.neighbours`` (edge
    2 r_max); each waker visits the cells within its reach. Serial: the sets are small and the
    result must not depend on threads.

    Args:
        position_m, velocity_mps, angular_velocity_radps: [n, 3]; radius_m: [n];
        contact_count: [n] int32 of the last force evaluation.
        active, frozen: [n] bool (a frozen grain is not active; out-of-domain grains are
            neither).
        gravity_mps2: |g|. speed_mps, tool_m, horizon_s: the rule's threshold, tool distance and
            time to the next update. rose: [n] bool, False for the grains that stayed below
            ``settled_below_z_m`` (all True without it).
        mesh_origin [K, 3], mesh_rotation [K, 3, 3], mesh_box [K, 6], mesh_travel [K]: the
            moving meshes (frame origin, rotation whose columns are the mesh axes, box in the
            mesh frame, point-speed bound × horizon).

    Returns:
        the number of grains woken.
    """
    n = position_m.shape[0]
    r_max = 0.0
    for i in range(n):
        r_max = max(r_max, radius_m[i])
    # candidates: frozen grains (may wake) and resting active grains (may freeze)
    waker = np.zeros(n, np.bool_)
    candidate = np.zeros(n, np.bool_)
    for i in range(n):
        if active[i]:
            v = math.sqrt(velocity_mps[i, 0] ** 2 + velocity_mps[i, 1] ** 2
                          + velocity_mps[i, 2] ** 2)
            w = radius_m[i] * math.sqrt(angular_velocity_radps[i, 0] ** 2
                                        + angular_velocity_radps[i, 1] ** 2
                                        + angular_velocity_radps[i, 2] ** 2)
            settled = not rose[i]
            if settled and contact_count[i] == 0:
                continue  # hopping in the bed: neither waker nor candidate
            if not settled and (v >= speed_mps or w >= speed_mps or contact_count[i] == 0):
                waker[i] = True
            elif not _near_tool(i, position_m, tool_m, mesh_origin, mesh_rotation, mesh_box,
                                mesh_travel):
                candidate[i] = True
        elif frozen[i]:
            candidate[i] = True
    # the candidates in the hashed cells of dem.neighbours (edge 2 r_max; the margin unused)
    cell = 2.0 * r_max
    lo, _, ny, nz, mask, cell_start, cell_particles, cell_keys, cell_points = bin_particles(
        position_m, radius_m, np.zeros(n), candidate, cell)
    # each waker marks the candidates it could reach: they stay or become active
    reached = np.zeros(n, np.bool_)
    for i in range(n):
        if not waker[i]:
            continue
        v = math.sqrt(velocity_mps[i, 0] ** 2 + velocity_mps[i, 1] ** 2 + velocity_mps[i, 2] ** 2)
        travel = (v + gravity_mps2 * horizon_s) * horizon_s
        search = radius_m[i] + 3.0 * r_max + travel  # the reach below for r_j <= r_max
        first = np.empty(3, np.int64)
        last = np.empty(3, np.int64)
        for a in range(3):  # floor: a waker may lie below the candidates' corner lo
            first[a] = int(math.floor((position_m[i, a] - search - lo[a]) / cell))
            last[a] = int(math.floor((position_m[i, a] + search - lo[a]) / cell))
        for cx in range(first[0], last[0] + 1):
            for cy in range(first[1], last[1] + 1):
                for cz in range(first[2], last[2] + 1):
                    key = cell_key(cx, cy, cz)
                    b = bucket(cx, cy, cz, ny, nz, mask)
                    for k in range(cell_start[b], cell_start[b + 1]):
                        if cell_keys[k] != key:
                            continue  # another cell in the same bucket
                        dx = position_m[i, 0] - cell_points[k, 0]
                        dy = position_m[i, 1] - cell_points[k, 1]
                        dz = position_m[i, 2] - cell_points[k, 2]
                        reach = radius_m[i] + cell_points[k, 3] + 2.0 * r_max + travel
                        if dx * dx + dy * dy + dz * dz < reach * reach:
                            reached[cell_particles[k]] = True
    woken = 0
    for i in range(n):
        if frozen[i]:
            if reached[i] or _near_tool(i, position_m, tool_m, mesh_origin, mesh_rotation,
                                        mesh_box, mesh_travel):
                frozen[i] = False
                active[i] = True
                woken += 1
        elif candidate[i] and not reached[i]:
            frozen[i] = True
            active[i] = False
            for a in range(3):
                velocity_mps[i, a] = 0.0
                angular_velocity_radps[i, a] = 0.0
    return woken
