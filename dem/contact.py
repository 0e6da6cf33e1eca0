"""Hertz–Mindlin contact with Coulomb limit and EPSD2 rolling resistance for one contact (§4.3.1.1).

One function serves particle–particle, particle–plane and particle–mesh contacts.  The caller
finds the overlap and the contact frame and keeps the two history vectors of the contact; the
function updates them in place and returns the force and rolling torque on "this" particle.

How callers build the inputs (LIGGGHTS ``hertz``/``mindlin``/``epsd2`` conventions):

* ``normal``: unit vector from the other body towards this particle's centre (for spheres
  ``(x_i - x_j)/|x_i - x_j|``; for a wall, the wall normal on the particle's side).
* ``v_rel``: velocity of this particle's contact point minus the other body's contact point,
  ``v_i - v_j - (a_i ω_i + a_j ω_j) × n`` for two spheres with lever arms a = R - δ/2 (so that
  a_i + a_j = |x_i - x_j| and the pair exerts no net torque), ``v_i - a_i ω_i × n - v_wall(c)``
  with a_i = R_i (as LIGGGHTS) for a wall moving with velocity ``v_wall(c) = v + Ω × (c -
  origin)`` at the contact point ``c``.
* ``w_rel``: ``ω_i - ω_j`` (``ω_i - Ω`` for a wall).
* The torque of the returned contact force about this particle's centre is ``-a_i n × F``; add
  the returned rolling torque to it.  For two spheres the other body receives ``-F``,
  ``-a_j n × F`` and ``-M_roll``; computing the contact from each side (full neighbour list)
  gives exactly those values because every operation below is odd in (n, v_rel, w_rel, history).
* ``r_eff``: R* = R_i R_j/(R_i + R_j) (R_i for a wall), ``m_eff``: m* (m_i for a wall),
  ``r_roll``: rolling radius R_r of eq. 4.16 (R* for spheres, R_i for a wall).
* ``params``: the row ``pair_params[mat_i, mat_j]`` of :mod:`dem.materials`.
* ``shear``, ``roll``: float64[3] history of this contact (zero when the contact starts; the caller
  zeroes them as soon as the overlap is gone).
"""

import math

from numba import njit

from dem.materials import (PAIR_CLAMP, PAIR_GAMMA_N, PAIR_GAMMA_T, PAIR_MU_R, PAIR_MU_S,
                           PAIR_SHEAR, PAIR_VISCO_N, PAIR_YOUNGS)


SERIES_MAX_STEP = 0.02
"""Overlap change per step, as a fraction of the overlap, below which the exact-mode damping uses
its series form (no square roots; equal to the closed form to round-off)."""


@njit(cache=True)
def contact_force(delta_n, normal, v_rel, w_rel, r_eff, m_eff, r_roll, params, shear, roll, dt):
    """Force and EPSD2 rolling torque on this particle for one contact with overlap delta_n > 0.

    Normal (eq. 4.5–4.9): ``F_n = k_n δ - γ_n v_n`` with ``k_n = 4/3 E* √(R* δ)``,
    ``γ_n = 2√(5/6) β √(S_n m*)``, ``S_n = 2 E* √(R* δ)``; clamped at F_n ≥ 0 where
    ``params[PAIR_CLAMP]`` is 1.  Tangential (eq. 4.10–4.15, LIGGGHTS ``tangential history``):
    the spring displacement ``shear`` is projected onto the current tangent plane (as LIGGGHTS),
    incremented by ``v_t dt``; ``F_t = -k_t shear - γ_t v_t`` with ``k_t = S_t =
    8 G* √(R* δ)``.  If ``|F_t| > μs |F_n|`` (eq. 4.11) F_t is scaled to the Coulomb limit and
    the spring alone made to carry it, ``shear = -F_t/k_t`` (as LIGGGHTS, which however tests
    the spring part alone and adds the damping below the limit, so that its total can exceed
    μs F_n at the start of a fast oblique contact: +16 % rebound spin at ψ = 10 in
    tests/test_dem_contact.py; eq. 4.11 bounds the total, as here.  Resetting the spring to
    ``-(F_t + γ_t v_t)/k_t`` as LAMMPS does flips the force at fast sliding.)  Rolling (eq. 4.16,
    LIGGGHTS ``rolling_friction epsd2``): a rolling spring ``k_r = 2.25 k_n μr² R_r²`` accumulates
    the torque ``roll += k_r ω_t dt`` (ω_t: ``w_rel`` without its normal part), capped at
    ``μr R_r |F_n|``; the torque on this particle is ``-roll``.  When rolling persists the cap holds
    and the torque is eq. 4.16, ``-μr R_r F_n ω_t/|ω_t|``; the spring gives a finite-stiffness
    static response instead of the sign flipping of the constant-torque form at rest.

    Args:
        delta_n: normal overlap, m (> 0).
        normal: unit normal (x, y, z) towards this particle.
        v_rel: contact-point relative velocity (x, y, z), m/s.
        w_rel: relative angular velocity (x, y, z), rad/s.
        r_eff: equivalent radius R*, m.
        m_eff: equivalent mass m*, kg.
        r_roll: rolling radius R_r, m.
        params: float64[N_PAIR_PARAMS] pair row of ``pair_params``.
        shear: float64[3] tangential spring displacement, m (updated in place).
        roll: float64[3] rolling spring torque, N m (updated in place).
        dt: time step, s.

    Returns:
        (fx, fy, fz, mx, my, mz): contact force on this particle (N) and rolling torque (N m).
    """
    nx, ny, nz = normal
    vx, vy, vz = v_rel
    wx, wy, wz = w_rel
    out = contact_force_scalar(
        delta_n, nx, ny, nz, vx, vy, vz, wx, wy, wz, r_eff, m_eff, r_roll, params[PAIR_YOUNGS],
        params[PAIR_SHEAR], params[PAIR_GAMMA_N], params[PAIR_GAMMA_T], params[PAIR_VISCO_N],
        params[PAIR_MU_S], params[PAIR_MU_R], params[PAIR_CLAMP], shear[0], shear[1], shear[2],
        roll[0], roll[1], roll[2], dt)
    shear[0], shear[1], shear[2] = out[6], out[7], out[8]
    roll[0], roll[1], roll[2] = out[9], out[10], out[11]
    return out[0], out[1], out[2], out[3], out[4], out[5]


@njit(cache=True, inline="always")
def contact_force_scalar(delta_n, nx, ny, nz, vx, vy, vz, wx, wy, wz, r_eff, m_eff, r_roll,
                         e_eff, g_eff, gamma_n_coef, gamma_t_coef, visco_coef, mu_s, mu_r,
                         clamp, s0, s1, s2, q0, q1, q2, dt):
    """``contact_force`` on scalars, for hot loops (no array views): the pair row is passed as
    its ``PAIR_*`` entries and the histories by value. Inlined, with ``_exact_normal_force``,
    into its callers: as calls, their arguments and the register spills around them cost 7-8 %
    of ``dem.forces.pair_forces`` (measured, session 7).

    Returns:
        (fx, fy, fz, mx, my, mz, s0, s1, s2, q0, q1, q2): force, rolling torque, and the updated
        shear and roll history.
    """
    sqrt_rd = math.sqrt(r_eff * delta_n)
    kn = 4.0 / 3.0 * e_eff * sqrt_rd
    kt = 8.0 * g_eff * sqrt_rd
    root = math.sqrt(sqrt_rd * m_eff)
    gamma_n = gamma_n_coef * root  # 2√(5/6) β √(2 E* √(R*δ) m*)
    gamma_t = gamma_t_coef * root  # 2√(5/6) β √(8 G* √(R*δ) m*)

    vn = vx * nx + vy * ny + vz * nz
    if clamp == 0.0:  # tsuji: eq. 4.7 as LIGGGHTS, the damping may pull
        fn = kn * delta_n - gamma_n * vn
    else:
        fn = _exact_normal_force(delta_n, vn, kn, gamma_n, visco_coef * sqrt_rd, m_eff, dt)
    fn_abs = abs(fn)

    vtx = vx - vn * nx
    vty = vy - vn * ny
    vtz = vz - vn * nz
    along = s0 * nx + s1 * ny + s2 * nz
    s0 += vtx * dt - along * nx
    s1 += vty * dt - along * ny
    s2 += vtz * dt - along * nz
    ftx = -kt * s0 - gamma_t * vtx
    fty = -kt * s1 - gamma_t * vty
    ftz = -kt * s2 - gamma_t * vtz
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    ft_limit = mu_s * fn_abs
    if ft2 > ft_limit * ft_limit:
        scale = ft_limit / math.sqrt(ft2)
        ftx *= scale
        fty *= scale
        ftz *= scale
        s0 = -ftx / kt
        s1 = -fty / kt
        s2 = -ftz / kt

    mx = 0.0
    my = 0.0
    mz = 0.0
    if mu_r > 0.0:
        wn = wx * nx + wy * ny + wz * nz
        kr_dt = 2.25 * kn * mu_r * mu_r * r_roll * r_roll * dt
        along = q0 * nx + q1 * ny + q2 * nz
        q0 += kr_dt * (wx - wn * nx) - along * nx
        q1 += kr_dt * (wy - wn * ny) - along * ny
        q2 += kr_dt * (wz - wn * nz) - along * nz
        roll2 = q0 * q0 + q1 * q1 + q2 * q2
        roll_limit = mu_r * r_roll * fn_abs
        if roll2 > roll_limit * roll_limit:
            scale = roll_limit / math.sqrt(roll2)
            q0 *= scale
            q1 *= scale
            q2 *= scale
        mx = -q0
        my = -q1
        mz = -q2
    else:
        q0 = 0.0
        q1 = 0.0
        q2 = 0.0

    return (fn * nx + ftx, fn * ny + fty, fn * nz + ftz, mx, my, mz, s0, s1, s2, q0, q1, q2)


@njit(cache=True, inline="always")
def _exact_normal_force(delta_n, vn, kn, gamma_hertz, gamma_visco, m_eff, dt):
    """Normal force of the exact mode (and of ``velocity_dependent_restitution``), >= 0.

    The damping force ``-(γ_H + γ_V) v_n`` (γ_H ∝ δ^(1/4): eq. 4.7; γ_V ∝ δ^(1/2):
    viscoelastic) is the time derivative of a function of δ, so its impulse over the step
    window [t - dt/2, t + dt/2] (the time velocity Verlet applies this force for) is
    exact for an overlap linear in time at rate -v_n: ``γ δ^p (hi^(p+1) - lo^(p+1)) /
    ((p+1) δ^p (-v_n dt))`` with ``lo, hi`` = δ at the window's ends, and ``lo = 0`` at the first
    step of a contact (the window starts at first touch).  The half-step velocity v_n lags by
    dt/2, which makes the damping act as on an inertia m* (1 - ε), ε = γ dt/(2 m*), raising the
    damping ratio by 1/√(1 - ε) ≈ 1 + ε/2; γ is divided by ``1 + γ dt/(4 m*)`` to compensate.
    At rest (v_n = 0) the force is the plain Hertz one.  See :mod:`dem.materials` for why and
    how well.
    """
    gamma = gamma_hertz + gamma_visco
    if dt <= 0.0:
        force = kn * delta_n - gamma * vn
        return force if force > 0.0 else 0.0
    step = vn * dt  # overlap change over one step is -step
    if abs(step) <= SERIES_MAX_STEP * delta_n:
        # a lasting contact (a resting bed): the window averages as their series in u = -step /
        # (2 δ), hi, lo = δ (1 ± u): γ_p [1 + (p-1)(p-2)/6 u² + (p-1)(p-2)(p-3)(p-4)/120 u⁴]
        # for δ^(p-1) damping, p = 5/4 and 3/2; the next terms are < 4e-15 at u = 0.01 (and the
        # closed form below loses digits to cancellation there)
        u = 0.5 * step / delta_n
        u2 = u * u
        gamma = (gamma_hertz * (1.0 - u2 * (1.0 / 32.0 + 0.00751953125 * u2))
                 + gamma_visco * (1.0 - u2 * (1.0 / 24.0 + 0.0078125 * u2)))
    else:
        lo = delta_n + 0.5 * step
        if delta_n + step <= 0.0:
            lo = 0.0
        hi = delta_n - 0.5 * step
        lo = lo if lo > 0.0 else 0.0
        hi = hi if hi > 0.0 else 0.0
        root_lo = math.sqrt(lo)
        root_hi = math.sqrt(hi)
        root = math.sqrt(delta_n)
        gamma = 0.0
        if gamma_hertz != 0.0:
            quad = math.sqrt(root)
            gamma = gamma_hertz * 0.8 * (hi * math.sqrt(root_hi) - lo * math.sqrt(root_lo)) / (
                -step * quad)
        if gamma_visco != 0.0:
            gamma += gamma_visco * (2.0 / 3.0) * (hi * root_hi - lo * root_lo) / (-step * root)
    # γ / (1 + γ dt / (4 m*)) with one division
    force = kn * delta_n - gamma * m_eff / (m_eff + 0.25 * gamma * dt) * vn
    return force if force > 0.0 else 0.0
