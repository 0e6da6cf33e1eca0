"""Many velocity-Verlet steps in one compiled call when no Python hook needs to run in between.

Per step, three parallel passes over the particles when there are no meshes (``kick_drift_moved``,
``pair_forces``, ``kick_status_blowup`` with the reaction gather fused in), five with meshes (the
gather, then ``mesh_forces``, in the order of the Python path, so both give the same bits). Fewer
passes matter twice: memory traffic, and numba's TBB threading layer, which keeps about 7 kB per
parallel launch on 2 threads (numba 0.68.1, measured; 0 on 1 thread, or with the omp or
workqueue layers).
"""

import numpy as np
from numba import njit

from dem.forces import gather_reactions, pair_forces
from dem.integrate import CHUNK, kick_drift_moved, kick_status_blowup
from dem.mesh_contact import advance_poses, mesh_forces

DONE = 0
NEED_REBUILD = 1
BLOWUP_NAN = 2
BLOWUP_OVERLAP = 3


@njit(cache=True)
def run_steps(n_steps, resume_after_drift, position_m, velocity_mps, angular_velocity_radps,
              radius_m, mass_kg, inertia_kgm2, material_id, active, frozen, status, region_id,
              contact_count, force_N, torque_Nm, overlap_ratio, gravity_mps2, neighbours, count,
              shear, roll, reverse_start, reverse_slot, pair_out, reference_m, margin2_m2,
              plane_point_m, plane_normal, plane_material, plane_shear, plane_roll, plane_mask,
              pair_params, n_meshes, mesh_geometry, mesh_motion, mesh_history, mesh_wrench,
              domain_m, region_m, max_overlap_ratio, dt_s):
    """Advance up to `n_steps` steps; stop early when the neighbour list must be rebuilt.

    Mesh walls (the tuples of a ``dem.mesh_contact.MeshSet``, `n_meshes` of them) move with
    their twist after the drift and add their contacts after the particle forces.

    Returns:
        (steps_completed, code, particle): code DONE; NEED_REBUILD (the drift of step
        ``steps_completed`` is done: rebuild, then call again with `resume_after_drift`);
        BLOWUP_NAN or BLOWUP_OVERLAP with the offending particle (the step is completed).
    """
    n_chunks = (position_m.shape[0] + CHUNK - 1) // CHUNK
    chunk_worst = np.empty(n_chunks)
    chunk_first = np.empty(2 * n_chunks, np.int64)
    for s in range(n_steps):
        if not (s == 0 and resume_after_drift):
            excess = kick_drift_moved(position_m, velocity_mps, angular_velocity_radps, force_N,
                                      torque_Nm, mass_kg, inertia_kgm2, active, dt_s,
                                      reference_m, margin2_m2, chunk_worst)
            if n_meshes > 0:
                advance_poses(mesh_motion, dt_s)
            if excess > 0.0:
                return s, NEED_REBUILD, -1
        pair_forces(position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg,
                    material_id, active, frozen, gravity_mps2, neighbours, count, shear, roll,
                    reverse_start, reverse_slot, pair_out, plane_point_m, plane_normal,
                    plane_material, plane_shear, plane_roll, plane_mask, pair_params, dt_s,
                    force_N, torque_Nm, contact_count, overlap_ratio)
        if n_meshes > 0:  # the meshes add after the pair reactions, as the Python path does
            gather_reactions(active, pair_out, force_N, torque_Nm, contact_count,
                             overlap_ratio)
            mesh_forces(position_m, velocity_mps, angular_velocity_radps, radius_m, mass_kg,
                        material_id, active, pair_params, dt_s, mesh_geometry, mesh_motion,
                        mesh_history, mesh_wrench, force_N, torque_Nm, contact_count,
                        overlap_ratio)
        code, particle = kick_status_blowup(
            position_m, velocity_mps, angular_velocity_radps, force_N, torque_Nm, mass_kg,
            inertia_kgm2, active, contact_count, status, region_id, domain_m, region_m, dt_s,
            overlap_ratio, max_overlap_ratio, chunk_first, n_meshes == 0, pair_out)
        if code != 0:
            return s + 1, code + 1, particle
    return n_steps, DONE, -1
