"""Stability checks of simulated footpad contacts against MISTRAL (eq. 2.10–2.15) over time.

Inputs are plain arrays in the terrain-fixed lander frame (LRF of ``twin.mistral``): the
ground's force on each footpad (e.g. summed MuJoCo contact forces per footpad geom) and the
soil's force on the tool (the sampling force acting on the lander through the arm). For every
step the measured margins are compared with MISTRAL's reactions for the same instantaneous tool
force, and the tool force is set against MISTRAL's F_s,max in that force's direction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dem.errors import InputError
from twin.mistral import (
    MistralInputs,
    analyse,
    fs_max_closed_form,
    influence_matrix,
    stability_margins_N,
    wrench,
)


@dataclass(frozen=True)
class ContactCheck:
    """Measured and predicted footpad stability over T steps of n footpads.

    Attributes:
        time_s: (T,).
        slide_margin_N, lift_margin_N: measured L_xy - R_xy and R_z - L_z, (T, n).
        violated: a measured limit reached, (T, n): slide margin < 0 or lift margin <= 0 (R_z <=
            L_z: with K_z = 0 an unloaded pad counts as lifted, as contacts only push).
        violation_steps: step indices with any violated footpad, (k,).
        predicted_reactions_N: MISTRAL R_n for the measured tool wrench, (T, n, 3).
        predicted_slide_margin_N, predicted_lift_margin_N: (T, n).
        reaction_error_N: measured minus predicted reactions, (T, n, 3).
        vertical_error_rel: max_n |R_nz meas - pred| / (ΣR_z pred), (T,).
        equilibrium_residual_N: ΣR_meas + F_tool + F_p (zero in statics), (T, 3).
        tool_force_magnitude_N: |F_tool|, (T,).
        fs_max_N: MISTRAL F_s,max in the instantaneous tool-force direction, (T,); the search
            bound force_max_N where the tool force is zero (no direction).
        utilisation: |F_tool| / F_s,max (>= 1: MISTRAL predicts slide or lift), (T,).
        fs_max_limit: index into ``twin.mistral.LIMIT_NAMES`` of the limit binding F_s,max, (T,).
        fs_max_footpad: 0-based footpad binding F_s,max, (T,).
    """

    time_s: np.ndarray
    slide_margin_N: np.ndarray
    lift_margin_N: np.ndarray
    violated: np.ndarray
    violation_steps: np.ndarray
    predicted_reactions_N: np.ndarray
    predicted_slide_margin_N: np.ndarray
    predicted_lift_margin_N: np.ndarray
    reaction_error_N: np.ndarray
    vertical_error_rel: np.ndarray
    equilibrium_residual_N: np.ndarray
    tool_force_magnitude_N: np.ndarray
    fs_max_N: np.ndarray
    utilisation: np.ndarray
    fs_max_limit: np.ndarray
    fs_max_footpad: np.ndarray


def _array(name: str, value, shape: tuple) -> np.ndarray:
    """Float array of `shape` (-1 = any length) or InputError naming the argument."""
    out = np.asarray(value, float)
    if out.ndim != len(shape) or any(s not in (-1, o) for s, o in zip(shape, out.shape)):
        raise InputError(name, f"expected shape {shape} (-1: any), got {out.shape}")
    if not np.isfinite(out).all():
        raise InputError(name, "contains NaN or infinite values")
    return out


def check_footpad_contacts(
    footpad_force_N,
    tool_force_N,
    tool_point_m,
    pads_m,
    weight_N,
    cg_m,
    footpad_mu: float,
    margin_xy: float,
    margin_z: float,
    kz_N: float = 0.0,
    time_s=None,
    tool_torque_Nm=None,
    force_max_N: float = 1.0e4,
) -> ContactCheck:
    """Margins per footpad over time, violation instants and MISTRAL's prediction side by side.

    Args:
        footpad_force_N: ground's force on each footpad, (T, n, 3), LRF.
        tool_force_N: soil's force on the tool (= sampling force on the lander), (T, 3), LRF.
        tool_point_m: where it acts, (3,) or (T, 3), LRF.
        pads_m: footpad contact points D_n, (n, 3) or (T, n, 3) (a lander that moves), LRF.
        weight_N: lander weight F_p in the LRF, (3,) (see ``twin.mistral.weight_N``).
        cg_m: centre of gravity, (3,) or (T, 3) (an arm moving on the lander), LRF.
        footpad_mu, margin_xy, margin_z, kz_N: μ, M_xy, M_z, K_z (eq. 2.13–2.15).
        time_s: step times (T,); default the step index.
        tool_torque_Nm: soil's torque on the tool about tool_point_m, (T, 3); default zero.
        force_max_N: upper bound F_s2 for F_s,max.

    Returns:
        ContactCheck.

    Raises:
        InputError: an argument of the wrong shape or with non-finite values.
    """
    measured = _array("footpad_force_N", footpad_force_N, (-1, -1, 3))
    steps, n_pads = measured.shape[:2]
    tool = _array("tool_force_N", tool_force_N, (steps, 3))
    point = np.asarray(tool_point_m, float)
    point = _array("tool_point_m", point, (3,) if point.ndim == 1 else (steps, 3))
    pads = np.asarray(pads_m, float)
    pads = _array("pads_m", pads, (n_pads, 3) if pads.ndim == 2 else (steps, n_pads, 3))
    weight = _array("weight_N", weight_N, (3,))
    cg = np.asarray(cg_m, float)
    cg = np.broadcast_to(_array("cg_m", cg, (3,) if cg.ndim == 1 else (steps, 3)), (steps, 3))
    times = np.arange(steps, dtype=float) if time_s is None else _array("time_s", time_s, (steps,))
    torque = (
        np.zeros((steps, 3))
        if tool_torque_Nm is None
        else _array("tool_torque_Nm", tool_torque_Nm, (steps, 3))
    )
    if footpad_mu <= 0:
        raise InputError("footpad_mu", f"{footpad_mu!r} is out of range; allowed: 0 < value")

    influence = np.broadcast_to(influence_matrix(pads), (steps, n_pads, 3, 6))
    weight_wrench = wrench(np.broadcast_to(weight, (steps, 3)), cg)
    tool_wrench = wrench(tool, point)
    tool_wrench[:, 3:] += torque
    predicted = np.einsum("tnij,tj->tni", influence, weight_wrench + tool_wrench)

    margins = (footpad_mu, margin_xy, margin_z, kz_N)
    slide, lift = stability_margins_N(measured, *margins)
    pred_slide, pred_lift = stability_margins_N(predicted, *margins)
    violated = (slide < 0.0) | (lift <= 0.0)

    magnitude = np.linalg.norm(tool, axis=-1)
    direction = np.divide(
        tool, magnitude[:, None], out=np.zeros_like(tool), where=magnitude[:, None] > 0
    )
    per_newton = np.einsum("tnij,tj->tni", influence, wrench(direction, point))
    r0 = np.einsum("tnij,tj->tni", influence, weight_wrench)
    fs_max, limit, footpad, _ = fs_max_closed_form(r0, per_newton, *margins, force_max_N)
    utilisation = np.divide(magnitude, fs_max, out=np.full(steps, np.inf), where=fs_max > 0)

    vertical_scale = np.abs(predicted[..., 2].sum(-1))
    vertical_error = np.abs(measured[..., 2] - predicted[..., 2]).max(-1) / vertical_scale
    return ContactCheck(
        time_s=times,
        slide_margin_N=slide,
        lift_margin_N=lift,
        violated=violated,
        violation_steps=np.flatnonzero(violated.any(-1)),
        predicted_reactions_N=predicted,
        predicted_slide_margin_N=pred_slide,
        predicted_lift_margin_N=pred_lift,
        reaction_error_N=measured - predicted,
        vertical_error_rel=vertical_error,
        equilibrium_residual_N=measured.sum(-2) + tool + weight,
        tool_force_magnitude_N=magnitude,
        fs_max_N=fs_max,
        utilisation=utilisation,
        fs_max_limit=limit,
        fs_max_footpad=footpad,
    )


def check_against_scenario(
    inputs: MistralInputs,
    footpad_force_N,
    tool_force_N,
    tool_point_m,
    pads_m=None,
    time_s=None,
    tool_torque_Nm=None,
) -> ContactCheck:
    """:func:`check_footpad_contacts` with lander, slope and margins from scalar MistralInputs.

    `pads_m` defaults to the dissertation's footpad positions for `inputs` (pass the MJCF's
    footpad contact points when they differ).
    """
    if inputs.shape() != ():
        raise InputError("inputs", f"expected scalar inputs, got a grid of shape {inputs.shape()}")
    design = analyse(inputs)
    return check_footpad_contacts(
        footpad_force_N,
        tool_force_N,
        tool_point_m,
        design.pads_m if pads_m is None else pads_m,
        design.weight_N,
        [inputs.cg_x_m, inputs.cg_y_m, inputs.cg_z_m],
        float(inputs.footpad_mu),
        float(inputs.margin_xy),
        float(inputs.margin_z),
        float(inputs.kz_N),
        time_s=time_s,
        tool_torque_Nm=tool_torque_Nm,
        force_max_N=float(inputs.force_max_N),
    )


def mujoco_footpad_forces_N(model, data, footpad_geom_ids) -> np.ndarray:
    """Total contact force on each footpad geom in the world frame, shape (n, 3).

    Sums ``mj_contactForce`` over the active contacts that involve each geom. The contact frame's
    first axis is the normal from geom1 to geom2 and the force acts on geom2 (minus it on geom1).
    Call it once per step to build the (T, n, 3) history for :func:`check_footpad_contacts`.
    """
    import mujoco

    ids = list(footpad_geom_ids)
    out = np.zeros((len(ids), 3))
    wrench6 = np.zeros(6)
    for c in range(data.ncon):
        contact = data.contact[c]
        for n, geom in enumerate(ids):
            if geom not in (contact.geom1, contact.geom2):
                continue
            mujoco.mj_contactForce(model, data, c, wrench6)
            force = contact.frame.reshape(3, 3).T @ wrench6[:3]
            out[n] += force if contact.geom2 == geom else -force
    return out
