r"""MISTRAL static lander-stability model (dissertation §2.1.2, eq. 2.1–2.20), vectorised numpy.

Every input of :class:`MistralInputs` is an array; all of them broadcast together, so one call
evaluates a whole parameter grid. The reactions are linear in the sampling-force magnitude F_s,
``R_n(F_s) = R_n0 + F_s R_n1``, which gives F_s,max in closed form (:func:`fs_max_closed_form`);
:func:`fs_max_minimise` is the dissertation's bounded scalar minimisation of J_xy, J_z
(eq. 2.16–2.19, MATLAB ``fminbnd`` there, ``scipy.optimize.minimize_scalar`` here) kept as the
cross-check.

Frames and footpad numbering (Lander Reference Frame, LRF: origin at ground level under the
body's centre, Z up, X towards the sampling side; the arm works between footpads 1 and 2)::

      3 legs (hexagonal body, side D)          4 legs (octagonal body)
                 Y                                       Y
                 ^    1 (Dx1, +Dy)                  4    ^    1
                 |   /                           (-Dg,+Dg) | (+Dg,+Dg)
    3 ------- (body) ------> X --> spot P         -----(body)-----> X --> spot P
  (-Dx2, 0)      |   \                           (-Dg,-Dg) | (+Dg,-Dg)
                 |    2 (Dx1, -Dy)                  3    |    2

Footpad radius from the centre: 3 legs ``D + L_g`` (eq. 2.10 legend: Dx1 = (D+L_g) sin 30°,
Dy = (D+L_g) sin 60°, Dx2 = D+L_g); 4 legs ``c + L_g`` with ``c = D/2 (√2 - cos45°) + d/2 cos45°``
(eq. 2.11 legend, Dg = (c+L_g) sin 45°). A figure is written by
``twin.mistral_envelope.plot_footpad_layout``.

Sign conventions. F_s and F_p are the loads *on the lander* (eq. 2.10 line 1:
ΣR_n + F_s + F_p = 0); the reactions R_n are the ground's forces on the footpads (R_nz > 0 when
the pad presses on the ground). β is measured from +X (the direction from the arm base to the
spot) towards +Z in the sampling-force plane: the force on the lander is
``F_s A_s Γ_s Δ_s [cos β, 0, sin β]`` (eq. 2.3–2.6). The slope angles δ, γ are right-handed
rotations of the terrain about X and Y. The force from the local surface rotates with the
terrain (eq. 2.6 as printed); gravity is fixed in space, so in the terrain-fixed LRF it is the
*transposed* rotation, ``F_p = (Γ_g Δ_g)^T [0, 0, -m g]``. Eq. 2.9 prints ``Γ_g Δ_g W``; with
that sign neither case study is a worst case, whereas the transpose reproduces both stated
worst cases (table 2.3: γ_g > 0 with the backhoe, β = 33.9°, pulling the lander downhill;
table 2.5: γ_g < 0 with β = 175° pushing it downhill) and the ~2 N / ~8 N of figure 2.23.

Closure (eq. 2.12): each pad is three equal springs, R_n = k d_n, and the lander is rigid, so
d_n = t + θ × D_n (the linearised side-length, perpendicularity and coplanarity conditions of
eq. 2.10–2.11 allow exactly the rigid motions). The six equilibrium equations fix (t, θ); k drops
out. For 3 legs the vertical reactions are statically determinate; the horizontal ones (and all
of the 4-leg ones) follow from the closure.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

LIMIT_NAMES = ("none", "slide", "lift")
"""Index -> name of the binding limit: no limit reached within the force bounds, L_xy, L_z."""


@dataclass(frozen=True)
class MistralInputs:
    """Boundary parameters of §2.1.2 as broadcastable arrays (SI, angles in degrees).

    Attributes:
        legs: 3 or 4 (a plain int: it sets the number of footpads).
        mass_kg, gravity_mps2: m and g (F_w = m g).
        body_side_m, leg_projection_m, footpad_diameter_m: D, L_g, d.
        cg_x_m, cg_y_m, cg_z_m: C_G position in the LRF.
        footpad_mu: footpad-to-ground friction coefficient μ.
        delta_g_deg, gamma_g_deg: global slope about X, Y (δ_g, γ_g).
        delta_s_deg, gamma_s_deg: local slope at the spot about X, Y (δ_s, γ_s).
        spot_x_m, spot_y_m: sampling spot P_x, P_y in the LRF.
        arm_base_x_m, arm_base_y_m: arm base R_Ax, R_Ay (origin of the RARF).
        beta_deg: inclination β of F_s with respect to the ground.
        margin_xy, margin_z, kz_N: M_xy, M_z and K_z of eq. 2.13–2.14.
        force_min_N, force_max_N: search interval (F_s1, F_s2) of eq. 2.18–2.19.
    """

    legs: int
    mass_kg: np.ndarray
    gravity_mps2: np.ndarray
    body_side_m: np.ndarray
    leg_projection_m: np.ndarray
    footpad_diameter_m: np.ndarray
    cg_x_m: np.ndarray
    cg_y_m: np.ndarray
    cg_z_m: np.ndarray
    footpad_mu: np.ndarray
    delta_g_deg: np.ndarray
    gamma_g_deg: np.ndarray
    delta_s_deg: np.ndarray
    gamma_s_deg: np.ndarray
    spot_x_m: np.ndarray
    spot_y_m: np.ndarray
    arm_base_x_m: np.ndarray
    arm_base_y_m: np.ndarray
    beta_deg: np.ndarray
    margin_xy: np.ndarray
    margin_z: np.ndarray
    kz_N: np.ndarray
    force_min_N: np.ndarray
    force_max_N: np.ndarray

    def replace(self, **arrays) -> MistralInputs:
        """Copy with some parameters replaced (e.g. by grid arrays for a sweep)."""
        return dataclasses.replace(self, **{k: np.asarray(v, float) for k, v in arrays.items()})

    def shape(self) -> tuple[int, ...]:
        """Broadcast shape of all array parameters."""
        arrays = [getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "legs"]
        return np.broadcast_shapes(*(np.shape(a) for a in arrays))


@dataclass(frozen=True)
class Analysis:
    """Result of :func:`analyse`; leading dimensions are the inputs' broadcast shape.

    Attributes:
        pads_m: footpad positions D_n, shape (..., n, 3).
        reactions_zero_N: R_n0, reactions without sampling force, (..., n, 3).
        reactions_per_N: R_n1, reactions per newton of F_s, (..., n, 3) (R_n = R_n0 + F_s R_n1).
        sampling_force_N: F_s vector per newton of magnitude (unit vector), (..., 3).
        weight_N: F_p, (..., 3).
        fs_max_N: F_s,max of eq. 2.20, (...).
        limit: index into LIMIT_NAMES, (...).
        footpad: 0-based index of the binding footpad, (...).
        violated_at_zero: a limit is already violated without sampling force, (...).
    """

    pads_m: np.ndarray
    reactions_zero_N: np.ndarray
    reactions_per_N: np.ndarray
    sampling_force_N: np.ndarray
    weight_N: np.ndarray
    fs_max_N: np.ndarray
    limit: np.ndarray
    footpad: np.ndarray
    violated_at_zero: np.ndarray

    def reactions_at(self, force_N) -> np.ndarray:
        """R_n(F_s) = R_n0 + F_s R_n1 for force magnitudes `force_N` (...), -> (..., n, 3)."""
        force = np.asarray(force_N, float)[..., None, None]
        return self.reactions_zero_N + force * self.reactions_per_N


def footpad_positions_m(legs: int, body_side_m, leg_projection_m, footpad_diameter_m) -> np.ndarray:
    """Footpad positions D_n in the LRF (eq. 2.10, 2.11 legends), shape (..., legs, 3)."""
    d_body = np.asarray(body_side_m, float)
    l_g = np.asarray(leg_projection_m, float)
    if legs == 3:
        radius = d_body + l_g
        angles = np.deg2rad([60.0, -60.0, 180.0])
    elif legs == 4:
        c = 0.5 * d_body * (np.sqrt(2.0) - np.cos(np.pi / 4)) + 0.5 * np.asarray(
            footpad_diameter_m, float
        ) * np.cos(np.pi / 4)
        radius = c + l_g
        angles = np.deg2rad([45.0, -45.0, -135.0, 135.0])
    else:
        raise ValueError(f"legs must be 3 or 4, got {legs}")
    radius = np.asarray(radius)[..., None]
    z = np.zeros(np.broadcast_shapes(radius.shape, angles.shape))
    return np.stack([radius * np.cos(angles), radius * np.sin(angles) + z, z], axis=-1)


def body_radius_m(legs: int, body_side_m, leg_projection_m, footpad_diameter_m) -> np.ndarray:
    """Radius of the body where the legs start (footpad radius minus L_g), shape (...)."""
    pads = footpad_positions_m(legs, body_side_m, leg_projection_m, footpad_diameter_m)
    return np.linalg.norm(pads[..., 0, :], axis=-1) - np.asarray(leg_projection_m, float)


def _rot_x(angle_rad) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.stack([one, zero, zero, zero, c, -s, zero, s, c], -1).reshape(c.shape + (3, 3))


def _rot_y(angle_rad) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.stack([c, zero, s, zero, one, zero, -s, zero, c], -1).reshape(c.shape + (3, 3))


def _rot_z(angle_rad) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.stack([c, -s, zero, s, c, zero, zero, zero, one], -1).reshape(c.shape + (3, 3))


def arm_plane_angle_rad(spot_x_m, spot_y_m, arm_base_x_m, arm_base_y_m) -> np.ndarray:
    """α, the RA plane's angle to the XZ plane: tan α = P_y1 / P_x1 with eq. 2.1–2.2."""
    return np.arctan2(
        np.asarray(spot_y_m, float) - arm_base_y_m, np.asarray(spot_x_m, float) - arm_base_x_m
    )


def sampling_direction(beta_deg, alpha_rad, delta_s_deg, gamma_s_deg) -> np.ndarray:
    """Unit sampling force on the lander, A_s Γ_s Δ_s [cos β, 0, sin β] (eq. 2.3–2.6), (..., 3)."""
    beta = np.deg2rad(np.asarray(beta_deg, float))
    shape = np.broadcast_shapes(
        beta.shape, np.shape(alpha_rad), np.shape(delta_s_deg), np.shape(gamma_s_deg)
    )
    base = np.stack([np.cos(beta), np.zeros_like(beta), np.sin(beta)], -1)
    base = np.broadcast_to(base, shape + (3,))
    rotation = (
        _rot_z(np.broadcast_to(alpha_rad, shape))
        @ _rot_x(np.deg2rad(np.broadcast_to(delta_s_deg, shape)))
        @ _rot_y(np.deg2rad(np.broadcast_to(gamma_s_deg, shape)))
    )
    return np.einsum("...ij,...j->...i", rotation, base)


def weight_N(mass_kg, gravity_mps2, delta_g_deg, gamma_g_deg) -> np.ndarray:
    """Weight in the terrain-fixed LRF, (Γ_g Δ_g)^T [0, 0, -m g] (eq. 2.7–2.9), shape (..., 3).

    See the module docstring for why the transpose of eq. 2.9's printed product is used.
    """
    f_w = np.asarray(mass_kg, float) * gravity_mps2
    shape = np.broadcast_shapes(f_w.shape, np.shape(delta_g_deg), np.shape(gamma_g_deg))
    rotation = _rot_x(np.deg2rad(np.broadcast_to(delta_g_deg, shape))) @ _rot_y(
        np.deg2rad(np.broadcast_to(gamma_g_deg, shape))
    )
    down = np.stack([np.zeros(shape), np.zeros(shape), -np.broadcast_to(f_w, shape)], -1)
    return np.einsum("...ji,...j->...i", rotation, down)


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]x with [v]x w = v x w, shape (..., 3, 3)."""
    zero = np.zeros_like(v[..., 0])
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([zero, -z, y, z, zero, -x, -y, x, zero], -1).reshape(v.shape + (3,))


def influence_matrix(pads_m: np.ndarray) -> np.ndarray:
    """Map from the external wrench (F, M about the LRF origin) to footpad reactions (eq. 2.12).

    With R_n = t + θ × D_n (k = 1), equilibrium ΣR_n + F = 0, ΣD_n × R_n + M = 0 fixes (t, θ).

    Args:
        pads_m: footpad positions D_n, shape (..., n, 3).

    Returns:
        G, shape (..., n, 3, 6), with R_n = G_n @ [F; M].
    """
    n = pads_m.shape[-2]
    skew = _skew(pads_m)  # (..., n, 3, 3)
    eye = np.broadcast_to(np.eye(3), skew.shape)
    b = np.concatenate([eye, -skew], axis=-1)  # R_n = B_n q, (..., n, 3, 6)
    s1 = skew.sum(axis=-3)
    s2 = (skew @ skew).sum(axis=-3)
    top = np.concatenate([n * np.broadcast_to(np.eye(3), s1.shape), -s1], axis=-1)
    k = np.concatenate([top, np.concatenate([s1, -s2], axis=-1)], axis=-2)  # (..., 6, 6)
    return -b @ np.linalg.inv(k)[..., None, :, :]


def wrench(force_N: np.ndarray, point_m: np.ndarray) -> np.ndarray:
    """[F; D × F] about the LRF origin for force(s) at point(s), shape (..., 6)."""
    force = np.asarray(force_N, float)
    point = np.broadcast_to(np.asarray(point_m, float), force.shape)
    return np.concatenate([force, np.cross(point, force)], axis=-1)


def footpad_reactions_N(pads_m: np.ndarray, external_wrench: np.ndarray) -> np.ndarray:
    """Footpad reactions R_n (..., n, 3) balancing `external_wrench` (..., 6) (eq. 2.10–2.12)."""
    return np.einsum("...nij,...j->...ni", influence_matrix(pads_m), external_wrench)


def stability_margins_N(reactions_N, footpad_mu, margin_xy, margin_z, kz_N):
    """Slide margin L_xy - R_xy (eq. 2.13, 2.15) and lift margin R_z - L_z (eq. 2.14).

    Args:
        reactions_N: R_n, shape (..., n, 3).
        footpad_mu, margin_xy, margin_z, kz_N: μ, M_xy, M_z, K_z, broadcastable to (...).

    Returns:
        (slide_margin_N, lift_margin_N), each (..., n); negative means the limit is exceeded.
    """
    r = np.asarray(reactions_N, float)
    limit_xy = (
        np.asarray(footpad_mu, float)[..., None]
        * r[..., 2]
        / (1.0 + np.asarray(margin_xy, float)[..., None])
    )
    limit_z = (np.asarray(kz_N, float) * (1.0 + np.asarray(margin_z, float)))[..., None]
    return limit_xy - np.hypot(r[..., 0], r[..., 1]), r[..., 2] - limit_z


def _first_slide_root(r0, r1, mu_eff):
    """Smallest F >= 0 with mu_eff R_z(F) = |R_xy(F)| and R_z >= 0; inf if none. Shapes (..., n)."""
    a, b = r0[..., 2], r1[..., 2]
    qa = r1[..., 0] ** 2 + r1[..., 1] ** 2 - mu_eff**2 * b**2
    qb = 2.0 * (r0[..., 0] * r1[..., 0] + r0[..., 1] * r1[..., 1] - mu_eff**2 * a * b)
    qc = r0[..., 0] ** 2 + r0[..., 1] ** 2 - mu_eff**2 * a**2
    disc = qb**2 - 4.0 * qa * qc
    sqrt_disc = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
    q = -0.5 * (qb + np.where(qb >= 0.0, 1.0, -1.0) * sqrt_disc)
    with np.errstate(divide="ignore", invalid="ignore"):
        roots = np.stack([q / qa, qc / q], axis=-1)
    a, b = a[..., None], b[..., None]
    with np.errstate(invalid="ignore"):
        scale = np.abs(a) + np.abs(b * roots) + 1e-300
        ok = np.isfinite(roots) & (roots >= 0.0) & (a + b * roots >= -1e-12 * scale)
    return np.where(ok, roots, np.inf).min(axis=-1)


def fs_max_closed_form(r0, r1, footpad_mu, margin_xy, margin_z, kz_N, force_max_N):
    """F_s,max of eq. 2.20 from the linear reactions R_n = r0 + F_s r1, in closed form.

    Lift (eq. 2.14): R_z linear, one root. Slide (eq. 2.13, 2.15): μ' R_z - |R_xy| is concave in
    F_s, so its first zero is the smallest non-negative root of |R_xy|^2 = μ'^2 R_z^2 with R_z >= 0.

    Args:
        r0, r1: reactions at zero force and per newton, shape (..., n, 3).
        footpad_mu, margin_xy, margin_z, kz_N, force_max_N: broadcastable to (...).

    Returns:
        (fs_max_N, limit, footpad, violated_at_zero), each shape (...); limit indexes LIMIT_NAMES,
        footpad is 0-based. Where no limit is reached below force_max_N, fs_max_N = force_max_N
        and limit = 0 ("none").
    """
    mu_eff = (np.asarray(footpad_mu, float) / (1.0 + np.asarray(margin_xy, float)))[..., None]
    limit_z = (np.asarray(kz_N, float) * (1.0 + np.asarray(margin_z, float)))[..., None]
    slide0, lift0 = stability_margins_N(r0, footpad_mu, margin_xy, margin_z, kz_N)
    f_slide = np.where(slide0 < 0.0, 0.0, _first_slide_root(r0, r1, mu_eff))
    b = r1[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        f_lift = np.where(b < 0.0, (limit_z - r0[..., 2]) / b, np.inf)
    f_lift = np.where(lift0 < 0.0, 0.0, f_lift)
    candidates = np.stack([f_slide, f_lift], axis=-1)  # (..., n, 2)
    flat = candidates.reshape(candidates.shape[:-2] + (-1,))
    best = flat.argmin(axis=-1)
    fs = np.take_along_axis(flat, best[..., None], -1)[..., 0]
    force_max = np.broadcast_to(np.asarray(force_max_N, float), fs.shape)
    reached = fs <= force_max
    limit = np.where(reached, best % 2 + 1, 0)
    footpad = np.where(reached, best // 2, 0)
    violated = (slide0 < 0.0).any(axis=-1) | (lift0 < 0.0).any(axis=-1)
    return np.where(reached, fs, force_max), limit, footpad, violated


def analyse(inputs: MistralInputs) -> Analysis:
    """Reactions and F_s,max for every point of the inputs' broadcast grid (eq. 2.1–2.20)."""
    p = inputs
    shape = p.shape()
    pads = footpad_positions_m(p.legs, p.body_side_m, p.leg_projection_m, p.footpad_diameter_m)
    influence = influence_matrix(pads)  # on the geometry's own (usually scalar) shape
    pads = np.broadcast_to(pads, shape + pads.shape[-2:])
    alpha = arm_plane_angle_rad(p.spot_x_m, p.spot_y_m, p.arm_base_x_m, p.arm_base_y_m)
    direction = np.broadcast_to(
        sampling_direction(p.beta_deg, alpha, p.delta_s_deg, p.gamma_s_deg), shape + (3,)
    )
    weight = np.broadcast_to(
        weight_N(p.mass_kg, p.gravity_mps2, p.delta_g_deg, p.gamma_g_deg), shape + (3,)
    )
    zero = np.zeros(shape)
    spot = np.stack([zero + p.spot_x_m, zero + p.spot_y_m, zero], -1)
    cg = np.stack([zero + p.cg_x_m, zero + p.cg_y_m, zero + p.cg_z_m], -1)
    r0 = np.einsum("...nij,...j->...ni", influence, wrench(weight, cg))
    r1 = np.einsum("...nij,...j->...ni", influence, wrench(direction, spot))
    fs, limit, footpad, violated = fs_max_closed_form(
        r0, r1, p.footpad_mu, p.margin_xy, p.margin_z, p.kz_N, p.force_max_N
    )
    fs = np.maximum(fs, np.broadcast_to(p.force_min_N, shape))
    return Analysis(pads, r0, r1, direction, weight, fs, limit, footpad, violated)


def fs_max_minimise(
    r0: np.ndarray,
    r1: np.ndarray,
    footpad_mu: float,
    margin_xy: float,
    margin_z: float,
    kz_N: float,
    force_bounds_N: tuple[float, float],
) -> tuple[float, int, int]:
    """F_s,max of one case by bounded minimisation of J_xy and J_z per footpad (eq. 2.16–2.20).

    J = (limit - reaction)^2 is minimised on [F_s1, F_s2] with ``minimize_scalar(method=
    "bounded")`` (Brent, as MATLAB's fminbnd). A minimum is a limit only where the margin there
    is zero to within 1e-9 of the reaction scale; otherwise the limit is not reached in bounds.

    Args:
        r0, r1: reactions at zero force and per newton, shape (n, 3).
        footpad_mu, margin_xy, margin_z, kz_N: μ, M_xy, M_z, K_z.
        force_bounds_N: (F_s1, F_s2).

    Returns:
        (fs_max_N, limit index into LIMIT_NAMES, 0-based footpad).
    """
    low, high = force_bounds_N
    scale = np.abs(r0).max() + high * np.abs(r1).max()
    best = (high, 0, 0)
    for pad in range(r0.shape[0]):
        for limit in (1, 2):

            def margin(force, pad=pad, limit=limit):
                slide, lift = stability_margins_N(
                    r0[pad] + force * r1[pad], footpad_mu, margin_xy, margin_z, kz_N
                )
                return float((slide if limit == 1 else lift)[0])

            if margin(low) < 0.0:
                return low, limit, pad
            found = minimize_scalar(
                lambda f: margin(f) ** 2,
                bounds=(low, high),
                method="bounded",
                options={"xatol": 1e-12 * max(high, 1.0)},
            )
            if abs(margin(found.x)) <= 1e-9 * scale and found.x < best[0]:
                best = (float(found.x), limit, pad)
    return best
