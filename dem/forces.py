"""Force kernel: gravity, sphere–sphere and sphere–plane contacts of every active particle.

The first pass loops over the ``BLOCKS`` blocks of consecutive particles of
:mod:`dem.neighbours` in parallel and over the particles i of a block in order; it evaluates the
pairs (i, j > i) of the half neighbour list with the contact law of :mod:`dem.contact` (its scalar
form: no array views in the hot loop), adds them to i, and adds the reaction to row j when j is in
the same block (so a block writes only its own rows: race free with ``parallel=True``) or stores
it, in the slot the list gives that crossing pair, when j is in a later block. The second pass
adds to each j the stored reactions of its crossing pairs (consecutive slots), in increasing i.
Every sum runs in an order fixed by the list (blocks do not depend on the thread count; pairs out
of contact add nothing), so results do not depend on the thread count or on when the list was
rebuilt.
"""

import math

import numpy as np
from numba import njit, prange

from dem.contact import contact_force_scalar
from dem.materials import (PAIR_CLAMP, PAIR_GAMMA_N, PAIR_GAMMA_T, PAIR_MU_R, PAIR_MU_S,
                           PAIR_SHEAR, PAIR_VISCO_N, PAIR_YOUNGS)
from dem.neighbours import block_size


@njit(cache=True, parallel=True)
def pair_forces(position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg,
                    material_id, active, frozen, gravity_mps2, neighbours, count, shear, roll,
                    reverse_start, reverse_slot, pair_out, plane_point_m, plane_normal,
                    plane_material, plane_shear, plane_roll, plane_mask, pair_params, dt_s, force_N,
                    torque_Nm, contact_count, overlap_ratio):
    """The first pass: force, torque, contact count and worst overlap ratio of every particle,
    less the reactions of the pairs that cross from an earlier block (``gather_reactions``).

    Args:
        position_m, velocity_mps, angular_velocity_radps: [n, 3] state (velocities at the
            half step of velocity Verlet).
        radius_m, mass_kg: [n]. material_id: [n] int. active: [n] bool (others get zeros).
        frozen: [n] bool, fixed obstacles (``dem.freeze``; not active): their pairs with
            active grains are evaluated (the force acts on the active grain; the frozen row is
            unused), pairs of two frozen grains and their plane contacts are skipped, histories
            kept.
        gravity_mps2: float64[3].
        neighbours, count, shear, roll, reverse_start, reverse_slot, pair_out: the half
            neighbour list of ``dem.neighbours.NeighbourList`` (the kernel walks its compact
            ``pair_out`` table and the history ``shear``/``roll``; ``neighbours``, ``count``,
            ``reverse_start`` and ``reverse_slot`` are its row form, not read here).
        plane_point_m, plane_normal: [P, 3] a point on each plane and its unit normal (the side
            particles live on). plane_material: [P] int. plane_shear, plane_roll: [n, P, 3]
            history of each particle–plane contact; plane_mask: [n] int64, bit p set while the
            history of plane p may be non-zero (untouched histories are never read: memory
            traffic).
        pair_params: [M, M, N_PAIR_PARAMS] table of :mod:`dem.materials`.
        dt_s: time step, s.
        force_N, torque_Nm: [n, 3] outputs, N and N m (torque about the centre).
        contact_count: [n] int32 output, particle and plane contacts.
        overlap_ratio: [n] output, largest overlap / smaller radius of the particle's contacts.
    """
    n = position_m.shape[0]
    n_planes = plane_point_m.shape[0]
    start = pair_out.start
    partner = pair_out.partner
    cross_slot = pair_out.cross_slot
    reaction = pair_out.reaction
    near_planes = pair_out.near_planes
    planes_stale = pair_out.planes_stale[0] != 0
    margin_m = pair_out.margin_m
    split = pair_out.split
    block = block_size(n)
    # particle, pair and material indices are unsigned (np.uint64): numba adds a negative-index
    # wrap to every access with a signed index, which cost 12-17 % of this kernel (measured)
    for blk in prange((n + block - 1) // block):
        first = np.uint64(blk * block)
        last = np.uint64(min(n, blk * block + block))
        for i in range(first, last):
            for k in range(3):
                force_N[i, k] = 0.0
                torque_Nm[i, k] = 0.0
            contact_count[i] = 0
            overlap_ratio[i] = 0.0
        for i in range(first, last):
            # the reactions of the pairs (i' < i) of this block are already in row i
            fx = force_N[i, 0]
            fy = force_N[i, 1]
            fz = force_N[i, 2]
            tx = torque_Nm[i, 0]
            ty = torque_Nm[i, 1]
            tz = torque_Nm[i, 2]
            contacts = contact_count[i]
            worst = overlap_ratio[i]
            if active[i] or frozen[i]:
                ri = radius_m[i]
                mi = mass_kg[i]
                mat_i = np.uint64(material_id[i])
                xi = position_m[i, 0]
                yi = position_m[i, 1]
                zi = position_m[i, 2]
                vxi = velocity_mps[i, 0]
                vyi = velocity_mps[i, 1]
                vzi = velocity_mps[i, 2]
                wxi = angular_velocity_radps[i, 0]
                wyi = angular_velocity_radps[i, 1]
                wzi = angular_velocity_radps[i, 2]
                fx += mi * gravity_mps2[0]
                fy += mi * gravity_mps2[1]
                fz += mi * gravity_mps2[2]
                split_i = np.uint64(split[i])
                for p in range(np.uint64(start[i]), np.uint64(start[i + np.uint64(1)])):
                    j = np.uint64(partner[p])
                    dx = xi - position_m[j, 0]
                    dy = yi - position_m[j, 1]
                    dz = zi - position_m[j, 2]
                    rj = radius_m[j]
                    dist2 = dx * dx + dy * dy + dz * dz
                    reach = ri + rj
                    if dist2 >= reach * reach or not (active[j] or frozen[j]):
                        for k in range(3):
                            shear[p, k] = 0.0
                            roll[p, k] = 0.0
                        if p >= split_i:
                            reaction[np.uint64(cross_slot[p]), 6] = 0.0  # no contact
                        continue
                    if not active[i] and frozen[j]:  # two obstacles: no force, history kept
                        if p >= split_i:
                            reaction[np.uint64(cross_slot[p]), 6] = 0.0
                        continue
                    dist = math.sqrt(dist2)
                    inv = 1.0 / dist
                    nx = dx * inv
                    ny = dy * inv
                    nz = dz * inv
                    delta = reach - dist
                    # lever arms to the contact point, a_i + a_j = |x_i - x_j|, so that the
                    # pair exerts no net torque; arm-weighted spin a_i ω_i + a_j ω_j, symmetric
                    # in (i, j)
                    arm_i = ri - 0.5 * delta
                    arm_j = rj - 0.5 * delta
                    sx = arm_i * wxi + arm_j * angular_velocity_radps[j, 0]
                    sy = arm_i * wyi + arm_j * angular_velocity_radps[j, 1]
                    sz = arm_i * wzi + arm_j * angular_velocity_radps[j, 2]
                    vrx = vxi - velocity_mps[j, 0] - (sy * nz - sz * ny)
                    vry = vyi - velocity_mps[j, 1] - (sz * nx - sx * nz)
                    vrz = vzi - velocity_mps[j, 2] - (sx * ny - sy * nx)
                    mj = mass_kg[j]
                    inv_sum = 1.0 / ((ri + rj) * (mi + mj))  # one division for R* and m*
                    r_eff = ri * rj * (mi + mj) * inv_sum
                    m_eff = mi * mj * (ri + rj) * inv_sum
                    mat_j = np.uint64(material_id[j])
                    (cfx, cfy, cfz, mx, my, mz, shear[p, 0], shear[p, 1], shear[p, 2],
                     roll[p, 0], roll[p, 1], roll[p, 2]) = contact_force_scalar(
                        delta, nx, ny, nz, vrx, vry, vrz, wxi - angular_velocity_radps[j, 0],
                        wyi - angular_velocity_radps[j, 1], wzi - angular_velocity_radps[j, 2],
                        r_eff, m_eff, r_eff, pair_params[mat_i, mat_j, PAIR_YOUNGS],
                        pair_params[mat_i, mat_j, PAIR_SHEAR],
                        pair_params[mat_i, mat_j, PAIR_GAMMA_N],
                        pair_params[mat_i, mat_j, PAIR_GAMMA_T],
                        pair_params[mat_i, mat_j, PAIR_VISCO_N],
                        pair_params[mat_i, mat_j, PAIR_MU_S],
                        pair_params[mat_i, mat_j, PAIR_MU_R], pair_params[mat_i, mat_j, PAIR_CLAMP],
                        shear[p, 0], shear[p, 1], shear[p, 2], roll[p, 0], roll[p, 1], roll[p, 2],
                        dt_s)
                    fx += cfx
                    fy += cfy
                    fz += cfz
                    # torque of the contact force about the centre: (-a_i n) x F
                    cx = ny * cfz - nz * cfy
                    cy = nz * cfx - nx * cfz
                    cz = nx * cfy - ny * cfx
                    tx += mx - arm_i * cx
                    ty += my - arm_i * cy
                    tz += mz - arm_i * cz
                    contacts += 1
                    r_min = min(ri, rj)
                    ratio = delta / r_min  # selects, not branches: the test is a coin toss
                    worst = ratio if delta > worst * r_min else worst
                    # reaction on j: -F at the arm a_j along n, and -M_roll; into row j if j is in
                    # this block (it is later in it), else stored for the gather pass
                    if p < split_i:
                        force_N[j, 0] -= cfx
                        force_N[j, 1] -= cfy
                        force_N[j, 2] -= cfz
                        torque_Nm[j, 0] -= mx + arm_j * cx
                        torque_Nm[j, 1] -= my + arm_j * cy
                        torque_Nm[j, 2] -= mz + arm_j * cz
                        contact_count[j] += 1
                        worst_j = overlap_ratio[j]
                        overlap_ratio[j] = ratio if delta > worst_j * r_min else worst_j
                    else:
                        slot = np.uint64(cross_slot[p])
                        reaction[slot, 0] = -cfx
                        reaction[slot, 1] = -cfy
                        reaction[slot, 2] = -cfz
                        reaction[slot, 3] = -mx - arm_j * cx
                        reaction[slot, 4] = -my - arm_j * cy
                        reaction[slot, 5] = -mz - arm_j * cz
                        reaction[slot, 6] = delta
                        reaction[slot, 7] = r_min
                if planes_stale:
                    near = np.int64(0)
                    for p in range(n_planes):
                        gap = ((xi - plane_point_m[p, 0]) * plane_normal[p, 0]
                               + (yi - plane_point_m[p, 1]) * plane_normal[p, 1]
                               + (zi - plane_point_m[p, 2]) * plane_normal[p, 2])
                        if gap < ri + 2.0 * margin_m[i]:
                            near |= np.int64(1) << p
                    near_planes[i] = near
                visit = (near_planes[i] | plane_mask[i]) if active[i] else np.int64(0)
                for p in range(n_planes if visit != 0 else 0):
                    bit = np.int64(1) << p
                    if not visit & bit:
                        continue  # out of reach since the build and no history: no contact
                    nx = plane_normal[p, 0]
                    ny = plane_normal[p, 1]
                    nz = plane_normal[p, 2]
                    gap = ((xi - plane_point_m[p, 0]) * nx + (yi - plane_point_m[p, 1]) * ny
                           + (zi - plane_point_m[p, 2]) * nz)
                    delta = ri - gap
                    if delta <= 0.0:
                        if plane_mask[i] & bit:
                            for k in range(3):
                                plane_shear[i, p, k] = 0.0
                                plane_roll[i, p, k] = 0.0
                            plane_mask[i] &= ~bit
                        continue
                    plane_mask[i] |= bit
                    # lever arm R_i for walls, as LIGGGHTS and dem.mesh_contact
                    vrx = vxi - ri * (wyi * nz - wzi * ny)
                    vry = vyi - ri * (wzi * nx - wxi * nz)
                    vrz = vzi - ri * (wxi * ny - wyi * nx)
                    mat_p = plane_material[p]
                    (cfx, cfy, cfz, mx, my, mz, plane_shear[i, p, 0], plane_shear[i, p, 1],
                     plane_shear[i, p, 2], plane_roll[i, p, 0], plane_roll[i, p, 1],
                     plane_roll[i, p, 2]) = contact_force_scalar(
                        delta, nx, ny, nz, vrx, vry, vrz, wxi, wyi, wzi, ri, mi, ri,
                        pair_params[mat_i, mat_p, PAIR_YOUNGS],
                        pair_params[mat_i, mat_p, PAIR_SHEAR],
                        pair_params[mat_i, mat_p, PAIR_GAMMA_N],
                        pair_params[mat_i, mat_p, PAIR_GAMMA_T],
                        pair_params[mat_i, mat_p, PAIR_VISCO_N],
                        pair_params[mat_i, mat_p, PAIR_MU_S],
                        pair_params[mat_i, mat_p, PAIR_MU_R], pair_params[mat_i, mat_p, PAIR_CLAMP],
                        plane_shear[i, p, 0], plane_shear[i, p, 1], plane_shear[i, p, 2],
                        plane_roll[i, p, 0], plane_roll[i, p, 1], plane_roll[i, p, 2], dt_s)
                    fx += cfx
                    fy += cfy
                    fz += cfz
                    tx += mx - ri * (ny * cfz - nz * cfy)
                    ty += my - ri * (nz * cfx - nx * cfz)
                    tz += mz - ri * (nx * cfy - ny * cfx)
                    contacts += 1
                    if delta > worst * ri:
                        worst = delta / ri
            else:
                near_planes[i] = 0
                for p in range(split[i], start[i + np.uint64(1)]):  # it left: no reactions
                    reaction[cross_slot[p], 6] = 0.0
            force_N[i, 0] = fx
            force_N[i, 1] = fy
            force_N[i, 2] = fz
            torque_Nm[i, 0] = tx
            torque_Nm[i, 1] = ty
            torque_Nm[i, 2] = tz
            contact_count[i] = contacts
            overlap_ratio[i] = worst
    pair_out.planes_stale[0] = 0


@njit(cache=True, inline="always")
def gather_crossing(j, pair_out, force_N, torque_Nm, contact_count, overlap_ratio):
    """Add to row j (np.uint64) the stored reactions of its pairs that cross from an earlier
    block."""
    reaction = pair_out.reaction
    fx = force_N[j, 0]
    fy = force_N[j, 1]
    fz = force_N[j, 2]
    tx = torque_Nm[j, 0]
    ty = torque_Nm[j, 1]
    tz = torque_Nm[j, 2]
    contacts = contact_count[j]
    worst = overlap_ratio[j]
    for k in range(np.uint64(pair_out.cross_start[j]),
                   np.uint64(pair_out.cross_start[j + np.uint64(1)])):
        delta = reaction[k, 6]
        if delta > 0.0:
            fx += reaction[k, 0]
            fy += reaction[k, 1]
            fz += reaction[k, 2]
            tx += reaction[k, 3]
            ty += reaction[k, 4]
            tz += reaction[k, 5]
            contacts += 1
            if delta > worst * reaction[k, 7]:
                worst = delta / reaction[k, 7]
    force_N[j, 0] = fx
    force_N[j, 1] = fy
    force_N[j, 2] = fz
    torque_Nm[j, 0] = tx
    torque_Nm[j, 1] = ty
    torque_Nm[j, 2] = tz
    contact_count[j] = contacts
    overlap_ratio[j] = worst


@njit(cache=True, parallel=True)
def gather_reactions(active, pair_out, force_N, torque_Nm, contact_count, overlap_ratio):
    """The second pass: ``gather_crossing`` for every active particle."""
    for j in prange(active.shape[0]):
        if active[j]:
            gather_crossing(np.uint64(j), pair_out, force_N, torque_Nm, contact_count,
                            overlap_ratio)


@njit(cache=True)
def particle_forces(position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg,
                    material_id, active, frozen, gravity_mps2, neighbours, count, shear, roll,
                    reverse_start, reverse_slot, pair_out, plane_point_m, plane_normal,
                    plane_material, plane_shear, plane_roll, plane_mask, pair_params, dt_s, force_N,
                    torque_Nm, contact_count, overlap_ratio):
    """Set force, torque, contact count and worst overlap ratio of every particle: the two
    passes, ``pair_forces`` then ``gather_reactions`` (arguments of ``pair_forces``)."""
    pair_forces(position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg,
                material_id, active, frozen, gravity_mps2, neighbours, count, shear, roll,
                reverse_start, reverse_slot, pair_out, plane_point_m, plane_normal, plane_material,
                plane_shear, plane_roll, plane_mask, pair_params, dt_s, force_N, torque_Nm,
                contact_count, overlap_ratio)
    gather_reactions(active, pair_out, force_N, torque_Nm, contact_count, overlap_ratio)
