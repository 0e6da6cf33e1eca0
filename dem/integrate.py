"""Velocity-Verlet NVE integration of sphere translation and rotation (eq. 4.1–4.4), and status.

One step of length dt: ``kick_drift`` (v += F/m dt/2, ω += T/I dt/2 with I = 2/5 m R², then
x += v dt), new forces at x and the half-step velocities, then ``kick_status`` (the second half
kick, the status codes of :mod:`dem.status`, and the NaN check).  Particles that are not active
(out of the domain) are frozen.
"""

import math

from numba import njit, prange

from dem.status import IN_BED, IN_FLIGHT, IN_REGION, OUT_OF_DOMAIN


@njit(cache=True, parallel=True)
def kick_drift(position_m, velocity_mps, angular_velocity_radps, force_N, torque_Nm, mass_kg,
               inertia_kgm2, active, dt_s):
    """First half kick of v and ω with the last forces, then the drift of x by dt_s."""
    half = 0.5 * dt_s
    for i in prange(position_m.shape[0]):
        if not active[i]:
            continue
        inv_m = half / mass_kg[i]
        inv_i = half / inertia_kgm2[i]
        for k in range(3):
            velocity_mps[i, k] += force_N[i, k] * inv_m
            angular_velocity_radps[i, k] += torque_Nm[i, k] * inv_i
            position_m[i, k] += velocity_mps[i, k] * dt_s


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
    half = 0.5 * dt_s
    for i in prange(position_m.shape[0]):
        if not active[i]:
            continue
        inv_m = half / mass_kg[i]
        inv_i = half / inertia_kgm2[i]
        for k in range(3):
            velocity_mps[i, k] += force_N[i, k] * inv_m
            angular_velocity_radps[i, k] += torque_Nm[i, k] * inv_i
        if not (math.isfinite(position_m[i, 0]) and math.isfinite(position_m[i, 1])
                and math.isfinite(position_m[i, 2])):
            continue  # left for first_blowup to report, never filed as out of domain
        if not _inside(position_m, i, domain_m):
            status[i] = OUT_OF_DOMAIN
            region_id[i] = -1
            active[i] = False
            continue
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


@njit(cache=True)
def _inside(position_m, i, box):
    return (box[0] <= position_m[i, 0] <= box[1] and box[2] <= position_m[i, 1] <= box[3]
            and box[4] <= position_m[i, 2] <= box[5])


@njit(cache=True)
def first_blowup(position_m, velocity_mps, angular_velocity_radps, overlap_ratio, active,
                 max_ratio):
    """First particle with a non-finite position or velocity (code 1) or an overlap ratio above
    `max_ratio` (code 2); returns (code, particle), (0, -1) when all is well."""
    for i in range(velocity_mps.shape[0]):
        if not active[i]:
            continue
        for k in range(3):
            if not (math.isfinite(velocity_mps[i, k]) and math.isfinite(angular_velocity_radps[i, k])
                    and math.isfinite(position_m[i, k])):
                return 1, i
        if overlap_ratio[i] > max_ratio:
            return 2, i
    return 0, -1
