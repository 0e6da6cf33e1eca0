"""Velocity-Verlet NVE integration of sphere translation and rotation (eq. 4.1–4.4), and status.

One step of length dt: ``kick_drift`` (v += F/m dt/2, ω += T/I dt/2 with I = 2/5 m R², then
x += v dt), new forces at x and the half-step velocities, then ``kick_status`` (the second half
kick, the status codes of :mod:`dem.status`) and ``first_blowup`` (the NaN and overlap check).
Particles that are not active (out of the domain) are frozen.

The compiled step loop (:mod:`dem.stepper`) uses the fused forms ``kick_drift_moved`` (which also
returns how far the displacements since the neighbour build exceed the margins) and
``kick_status_blowup`` (which also finds the first blown-up particle): one pass over the particles
instead of two, and no serial pass. Both reduce per fixed chunk of ``CHUNK`` particles into a
caller's scratch, then over the chunks in order, with plain loops, so that the results do not
depend on the thread count. All forms share the per-particle updates below, so they give the same
bits.
"""

import math

import numpy as np
from numba import njit, prange

from dem.forces import gather_crossing
from dem.status import IN_BED, IN_FLIGHT, IN_REGION, OUT_OF_DOMAIN

CHUNK = 1024
"""Particles per reduction chunk of the fused kernels."""


@njit(cache=True, inline="always")
def _half_kick(i, velocity_mps, angular_velocity_radps, force_N, torque_Nm, mass_kg,
               inertia_kgm2, half_dt_s):
    inv_m = half_dt_s / mass_kg[i]
    inv_i = half_dt_s / inertia_kgm2[i]
    for k in range(3):
        velocity_mps[i, k] += force_N[i, k] * inv_m
        angular_velocity_radps[i, k] += torque_Nm[i, k] * inv_i


@njit(cache=True, inline="always")
def _drift(i, position_m, velocity_mps, dt_s):
    for k in range(3):
        position_m[i, k] += velocity_mps[i, k] * dt_s


@njit(cache=True, inline="always")
def _set_status(i, position_m, active, contact_count, status, region_id, domain_m, region_m):
    """Status code of particle i after its second half kick (OUT_OF_DOMAIN is final)."""
    if not (math.isfinite(position_m[i, 0]) and math.isfinite(position_m[i, 1])
            and math.isfinite(position_m[i, 2])):
        return  # left for the blow-up check to report, never filed as out of domain
    if not _inside(position_m, i, domain_m):
        status[i] = OUT_OF_DOMAIN
        region_id[i] = -1
        active[i] = False
        return
    region = -1
    for r in range(region_m.shape[0]):
        if _inside(position_m, i, region_m[r]):
            region = r
            break
    region_id[i] = region
    if region >= 0:
        status[i] = IN_REGION
    elif contact_count[i] > 0:
        status[i] = IN_BED
    else:
        status[i] = IN_FLIGHT


@njit(cache=True, inline="always")
def _blowup_code(i, position_m, velocity_mps, angular_velocity_radps, overlap_ratio, max_ratio):
    """1: non-finite position or velocity, 2: overlap ratio above `max_ratio`, else 0."""
    for k in range(3):
        if not (math.isfinite(velocity_mps[i, k]) and math.isfinite(angular_velocity_radps[i, k])
                and math.isfinite(position_m[i, k])):
            return 1
    if overlap_ratio[i] > max_ratio:
        return 2
    return 0


@njit(cache=True, parallel=True)
def kick_drift(position_m, velocity_mps, angular_velocity_radps, force_N, torque_Nm, mass_kg,
               inertia_kgm2, active, dt_s):
    """First half kick of v and ω with the last forces, then the drift of x by dt_s."""
    for i in prange(position_m.shape[0]):
        if active[i]:
            _half_kick(i, velocity_mps, angular_velocity_radps, force_N, torque_Nm, mass_kg,
                       inertia_kgm2, 0.5 * dt_s)
            _drift(i, position_m, velocity_mps, dt_s)


@njit(cache=True, parallel=True)
def kick_drift_moved(position_m, velocity_mps, angular_velocity_radps, force_N, torque_Nm,
                     mass_kg, inertia_kgm2, active, dt_s, reference_m, margin2_m2, chunk_worst):
    """``kick_drift``, then the largest excess d_i² - s_i² of an active particle's squared
    displacement from `reference_m` over its squared margin `margin2_m2`, or 0 (m²; as
    ``dem.neighbours.max_excess2``); `chunk_worst`: float64 scratch of at least ceil(n / CHUNK)
    entries."""
    n = position_m.shape[0]
    n_chunks = (n + CHUNK - 1) // CHUNK
    for c in prange(n_chunks):
        worst = 0.0
        for i in range(np.uint64(c * CHUNK), np.uint64(min(n, (c + 1) * CHUNK))):
            if not active[i]:
                continue
            _half_kick(i, velocity_mps, angular_velocity_radps, force_N, torque_Nm, mass_kg,
                       inertia_kgm2, 0.5 * dt_s)
            _drift(i, position_m, velocity_mps, dt_s)
            dx = position_m[i, 0] - reference_m[i, 0]
            dy = position_m[i, 1] - reference_m[i, 1]
            dz = position_m[i, 2] - reference_m[i, 2]
            excess = dx * dx + dy * dy + dz * dz - margin2_m2[i]
            if excess > worst:
                worst = excess
        chunk_worst[c] = worst
    worst = 0.0
    for c in range(n_chunks):
        if chunk_worst[c] > worst:
            worst = chunk_worst[c]
    return worst


@njit(cache=True, parallel=True)
def kick_status(position_m, velocity_mps, angular_velocity_radps, force_N, torque_Nm, mass_kg,
                inertia_kgm2, active, contact_count, status, region_id, domain_m, region_m,
                dt_s):
    """Second half kick, then status codes; returns nothing (see ``first_blowup``).

    Args:
        domain_m: float64[6] (xmin, xmax, ymin, ymax, zmin, zmax); particles outside become
            OUT_OF_DOMAIN and inactive for good.
        region_m: float64[R, 6] region boxes in the same layout; the first containing box wins.
    """
    for i in prange(position_m.shape[0]):
        if active[i]:
            _half_kick(i, velocity_mps, angular_velocity_radps, force_N, torque_Nm, mass_kg,
                       inertia_kgm2, 0.5 * dt_s)
            _set_status(i, position_m, active, contact_count, status, region_id, domain_m,
                        region_m)


@njit(cache=True, parallel=True)
def kick_status_blowup(position_m, velocity_mps, angular_velocity_radps, force_N, torque_Nm,
                       mass_kg, inertia_kgm2, active, contact_count, status, region_id, domain_m,
                       region_m, dt_s, overlap_ratio, max_ratio, chunk_first, gather, pair_out):
    """``kick_status``, then ``first_blowup`` of the particles still active; returns (code,
    particle) as it does. `chunk_first`: int64 scratch of at least 2 ceil(n / CHUNK) entries.
    With `gather`, each particle first adds its crossing pair reactions from `pair_out`
    (``dem.forces.gather_reactions`` fused in: one pass fewer)."""
    n = position_m.shape[0]
    n_chunks = (n + CHUNK - 1) // CHUNK
    for c in prange(n_chunks):
        chunk_first[2 * c] = 0
        # unsigned particle index: no negative-index wrap per array access (as dem.forces)
        for i in range(np.uint64(c * CHUNK), np.uint64(min(n, (c + 1) * CHUNK))):
            if not active[i]:
                continue
            if gather:
                gather_crossing(i, pair_out, force_N, torque_Nm, contact_count, overlap_ratio)
            _half_kick(i, velocity_mps, angular_velocity_radps, force_N, torque_Nm, mass_kg,
                       inertia_kgm2, 0.5 * dt_s)
            _set_status(i, position_m, active, contact_count, status, region_id, domain_m,
                        region_m)
            if chunk_first[2 * c] == 0 and active[i]:
                code = _blowup_code(i, position_m, velocity_mps, angular_velocity_radps,
                                    overlap_ratio, max_ratio)
                if code != 0:
                    chunk_first[2 * c] = code
                    chunk_first[2 * c + 1] = i
    for c in range(n_chunks):
        if chunk_first[2 * c] != 0:
            return chunk_first[2 * c], chunk_first[2 * c + 1]
    return 0, -1


@njit(cache=True, inline="always")
def _inside(position_m, i, box):
    return (box[0] <= position_m[i, 0] <= box[1] and box[2] <= position_m[i, 1] <= box[3]
            and box[4] <= position_m[i, 2] <= box[5])


@njit(cache=True)
def first_blowup(position_m, velocity_mps, angular_velocity_radps, overlap_ratio, active,
                 max_ratio):
    """First particle with a non-finite position or velocity (code 1) or an overlap ratio above
    `max_ratio` (code 2); returns (code, particle), (0, -1) when all is well."""
    for i in range(velocity_mps.shape[0]):
        if active[i]:
            code = _blowup_code(i, position_m, velocity_mps, angular_velocity_radps,
                                overlap_ratio, max_ratio)
            if code != 0:
                return code, i
    return 0, -1
