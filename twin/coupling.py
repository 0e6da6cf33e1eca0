"""Two-way MuJoCo–DEM coupling: tool poses to the DEM meshes, particle wrenches back, every step.

One MuJoCo step of ``Coupler.step``:

1. ``mj_step1``: kinematics and velocities at time t.
2. The prescribed joints get their servo targets (motion + disturbance, :class:`ServoDrive`).
3. The pose and twist of every particle-touching body frame go to its DEM mesh
   (``Simulation.set_mesh_motion``); the DEM advances ``substeps`` sub-steps, an integer ratio of
   the two time steps (:func:`substep_ratio`), so both clocks stay equal.
4. The net particle force F and torque τ_o about the mesh origin o (averaged over the
   sub-steps) go into ``data.xfrc_applied``, which acts at the body's centre of mass c:
   τ_c = τ_o + (o − c) × F.
   They then travel through the joints and actuators into the arm's F/T sensors and the lander.
5. ``mj_step2``: actuation, constraints, integration to t + dt.

Prescribed joints follow their trajectories by stiff position control, not kinematically:
overwriting qpos would bypass the dynamics, so the actuator torques that carry the particle
loads into the arm, its F/T sensors and the footpads would be missing. Each prescribed joint's
actuator (position, velocity or general, with fixed gain and affine bias) is turned into a
servo with kp = I (2π f_s)² and kv = 2 ζ I (2π f_s) from the joint's inertia I (diagonal of the
joint-space inertia at the initial pose): bandwidth f_s (default 200 Hz, 18 times the highest
disturbance frequency of table 4.41, so the tracking error of the 11 Hz line is (11/200)² ≈
0.3 % without feed-forward), damping ratio ζ (default 1). The control is
ctrl = q* + (kv q̇* + I q̈*) / kp, which turns MuJoCo's ``kp (ctrl − q) − kv q̇`` into PD
tracking with velocity and acceleration feed-forward. A load torque τ lags the joint by
τ / kp. The model must use ``integrator="implicitfast"`` (the kv term is then implicit; with
Euler kp = 5e4 diverges), and 2π f_s dt must stay below 0.5. The servos' control limits are
lifted (the feed-forward may leave the joint range; the joint limit itself still holds).

Gathering is batched: every coupled body's pose and velocity come from one fancy-indexed numpy
update per step (body-frame origin velocity from ``cvel`` at the subtree COM, equal to
``mj_objectVelocity(..., mjOBJ_XBODY, ...)``; MuJoCo quaternions are w, x, y, z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from dem.errors import InputError
from dem.schema import block, spec

SERVO_STABILITY_LIMIT = 0.5
"""Largest allowed 2π f_s dt of the explicit stiffness term of the servo."""


@block
class CoupledBody:
    """A MuJoCo body whose particle-touching mesh is a DEM wall."""

    mesh: str = spec("DEM mesh name (Simulation.mesh_names)")
    body: str = spec("MuJoCo body carrying the mesh")
    site: str | None = spec("site whose frame is the mesh frame (null: the body frame)",
                            default=None)


@block
class CouplingConfig:
    """How MuJoCo and the DEM exchange motion and loads."""

    mujoco_timestep_s: float | None = spec(
        "MuJoCo step (null: the model's); must be an integer multiple of the DEM step",
        unit="s", default=None, gt=0,
    )
    servo_frequency_hz: float = spec("bandwidth of the prescribed-joint position servos",
                                     unit="Hz", default=200.0, gt=0)
    servo_damping_ratio: float = spec("damping ratio of the servos", default=1.0, gt=0)
    bodies: list[CoupledBody] = spec("bodies coupled to DEM meshes", default=[])
    footpad_geoms: list[str] = spec("lander footpad geoms whose contact forces are recorded",
                                    default=[])
    record_every: int = spec("record the time series every this many MuJoCo steps",
                             default=1, ge=1)


def substep_ratio(mujoco_dt_s: float, dem_dt_s: float, path: str = "twin.coupling") -> int:
    """Number of DEM sub-steps per MuJoCo step; InputError unless the ratio is an integer."""
    ratio = mujoco_dt_s / dem_dt_s
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * ratio:
        raise InputError(
            f"{path}.mujoco_timestep_s",
            f"MuJoCo timestep {mujoco_dt_s:.6g} s is not an integer multiple of the DEM timestep "
            f"{dem_dt_s:.6g} s (ratio {ratio:.6g}); choose e.g. {max(n, 1) * dem_dt_s:.6g} s",
        )
    return n


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a ⊗ b of quaternions (w, x, y, z), float64[n, 4] each."""
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=1)


class ServoDrive:
    """Stiff position servos that make prescribed joints follow a MotionPlan (module docstring).

    Args:
        model, data: MuJoCo model (its actuator gains are set here) and data.
        plan: the joint trajectories (``twin.motions.MotionPlan``).
        config: coupling block (servo bandwidth and damping).
        disturbance: optional ``twin.disturbances.DisturbanceModel``; its world-frame tool offset
            is realised on `disturbance_joints` through the pseudo-inverse of the site Jacobian.
        disturbance_site: site the disturbance displaces.
        disturbance_joints: joint names carrying it (default: the plan's joints); joints not in
            the plan are servoed to hold their initial position.
        held_joints: further joints servoed to hold their initial position (a still arm).
        path: key path for error messages.
    """

    def __init__(self, model, data, plan, config: CouplingConfig, disturbance=None,
                 disturbance_site: str = "", disturbance_joints: list[str] | None = None,
                 held_joints: list[str] = (), path: str = "twin"):
        self.plan = plan
        if model.opt.integrator != mujoco.mjtIntegrator.mjINT_IMPLICITFAST:
            raise InputError(f"{path}.model", "prescribed joints use stiff position servos, which "
                             "need integrator=\"implicitfast\" in the MJCF <option>")
        omega = 2 * math.pi * config.servo_frequency_hz
        dt = config.mujoco_timestep_s or model.opt.timestep
        if omega * dt > SERVO_STABILITY_LIMIT:
            raise InputError(
                f"{path}.coupling.servo_frequency_hz",
                f"{config.servo_frequency_hz} Hz with a {dt:.3g} s MuJoCo step gives "
                f"2π f dt = {omega * dt:.3g} > {SERVO_STABILITY_LIMIT}; lower it or the step")
        names = list(disturbance_joints or plan.joint_names) if disturbance is not None else []
        held = []
        for key, group in (("hold_joints", held_joints), ("effects.disturbances.joints", names)):
            for n in group:
                _name_id(model, mujoco.mjtObj.mjOBJ_JOINT, n, f"{path}.{key}")
                if n not in plan.joint_names and n not in held:
                    held.append(n)
        held_ids = np.array([model.joint(n).id for n in held], dtype=np.int64)
        # Servoed joints: the plan's, then those only held (and disturbed) at the start pose.
        self.joint_names = plan.joint_names + held
        joint_ids = np.concatenate([np.asarray(plan.joint_ids, dtype=np.int64), held_ids])
        self.qpos_adr = model.jnt_qposadr[joint_ids]
        self.dof_adr = model.jnt_dofadr[joint_ids]
        self._held_q = data.qpos[model.jnt_qposadr[held_ids]].copy()
        self.actuator_ids = np.array([_position_actuator(model, j, path) for j in joint_ids],
                                     dtype=np.int64)
        probe = mujoco.MjData(model)
        probe.qpos[:] = data.qpos
        probe.qpos[plan.qpos_adr] = plan.initial_q
        mujoco.mj_forward(model, probe)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, probe, full)
        self.inertia = full[self.dof_adr, self.dof_adr].copy()
        self.kp = self.inertia * omega**2
        self.kv = 2 * config.servo_damping_ratio * self.inertia * omega
        model.actuator_gainprm[self.actuator_ids, 0] = self.kp
        model.actuator_biasprm[self.actuator_ids, 0] = 0.0
        model.actuator_biasprm[self.actuator_ids, 1] = -self.kp
        model.actuator_biasprm[self.actuator_ids, 2] = -self.kv
        # The feed-forward terms may put ctrl outside the joint range; the joint limit still holds.
        model.actuator_ctrllimited[self.actuator_ids] = 0
        self.disturbance = disturbance
        if disturbance is not None:
            self._site = _name_id(model, mujoco.mjtObj.mjOBJ_SITE, disturbance_site,
                                  f"{path}.effects.disturbances.site")
            self._columns = np.array([self.joint_names.index(n) for n in names])
            self._jacp = np.zeros((3, model.nv))

    def targets(self, model, data, time_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Servo targets (q*, q̇*, q̈*) of the servoed joints at `time_s`, motion + disturbance."""
        q, qd, qdd = self.plan.evaluate(time_s)
        zeros = np.zeros(len(self._held_q))
        q, qd, qdd = (np.concatenate([q, self._held_q]), np.concatenate([qd, zeros]),
                      np.concatenate([qdd, zeros]))
        if self.disturbance is not None:
            p, v, a = self.disturbance.evaluate(time_s)
            mujoco.mj_jacSite(model, data, self._jacp, None, self._site)
            jac = self._jacp[:, self.dof_adr[self._columns]]
            # Damped least squares J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹, λ tiny: rank-deficient arms stay finite.
            gram = jac @ jac.T + 1e-12 * np.eye(3)
            dq = jac.T @ np.linalg.solve(gram, np.stack([p, v, a], axis=1))
            q[self._columns] += dq[:, 0]
            qd[self._columns] += dq[:, 1]
            qdd[self._columns] += dq[:, 2]
        return q, qd, qdd

    def apply(self, model, data, time_s: float) -> None:
        """Write the controls of the prescribed joints' actuators for time `time_s`."""
        q, qd, qdd = self.targets(model, data, time_s)
        data.ctrl[self.actuator_ids] = q + (self.kv * qd + self.inertia * qdd) / self.kp


@dataclass(frozen=True)
class MeshFrame:
    """Pose and twist of a mesh's frame (world frame, SI): origin, rotation ``[3, 3]`` (its
    columns are the mesh axes), velocity of the origin, angular velocity."""

    origin_m: np.ndarray
    rotation: np.ndarray
    velocity_mps: np.ndarray
    angular_velocity_radps: np.ndarray

    @classmethod
    def from_pose(cls, origin_m, quaternion_wxyz, velocity_mps=(0.0, 0.0, 0.0),
                  angular_velocity_radps=(0.0, 0.0, 0.0)) -> MeshFrame:
        """The frame at `origin_m` ``[3]`` (m) turned by `quaternion_wxyz` ``[4]``, moving with
        `velocity_mps` and `angular_velocity_radps` ``[3]`` (default: at rest)."""
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, np.asarray(quaternion_wxyz, dtype=float))
        return cls(np.asarray(origin_m, float), rotation.reshape(3, 3),
                   np.asarray(velocity_mps, float), np.asarray(angular_velocity_radps, float))

    def to_local(self, points_m: np.ndarray) -> np.ndarray:
        """World points ``[n, 3]`` (m) in the mesh frame."""
        return (points_m - self.origin_m) @ self.rotation

    def in_box(self, points_m: np.ndarray, min_m, max_m) -> np.ndarray:
        """bool ``[n]``: which world points ``[n, 3]`` (m) lie in the box from `min_m` to `max_m`
        ``[3]`` (m, mesh frame, faces included)."""
        local = self.to_local(points_m)
        return np.all((local >= min_m) & (local <= max_m), axis=1)

    def relative_velocity_mps(self, points_m: np.ndarray, velocity_mps: np.ndarray) -> np.ndarray:
        """Velocities ``[n, 3]`` of world points ``[n, 3]`` relative to the moving frame (world
        axes): v − v_o − ω × (x − o)."""
        return velocity_mps - self.velocity_mps - np.cross(self.angular_velocity_radps,
                                                           points_m - self.origin_m)


class Coupler:
    """Steps MuJoCo and (optionally) the DEM together; see the module docstring.

    Args:
        model, data: MuJoCo model and data.
        config: the coupling block.
        drive: servos of the prescribed joints, or None.
        sim: ``dem.simulation.Simulation`` holding the meshes of ``config.bodies``, or None.
        path: key path for error messages.
    """

    def __init__(self, model, data, config: CouplingConfig, drive: ServoDrive | None = None,
                 sim=None, path: str = "twin"):
        self.model, self.data, self.config, self.drive, self.sim = model, data, config, drive, sim
        if config.mujoco_timestep_s is not None:
            model.opt.timestep = config.mujoco_timestep_s
        self.substeps = 0
        if sim is not None:
            self.substeps = substep_ratio(model.opt.timestep, sim.dt_s, f"{path}.coupling")
        bodies, sites, names = [], [], []
        for i, cb in enumerate(config.bodies):
            here = f"{path}.coupling.bodies.{i}"
            bodies.append(_name_id(model, mujoco.mjtObj.mjOBJ_BODY, cb.body, f"{here}.body"))
            site = -1
            if cb.site is not None:
                site = _name_id(model, mujoco.mjtObj.mjOBJ_SITE, cb.site, f"{here}.site")
                if model.site_bodyid[site] != bodies[-1]:
                    raise InputError(f"{here}.site", f"site {cb.site!r} is not on body {cb.body!r}")
            sites.append(site)
            if sim is not None and cb.mesh not in sim.mesh_names:
                raise InputError(f"{here}.mesh", f"no DEM mesh {cb.mesh!r}; meshes: "
                                 f"{list(sim.mesh_names)}")
            names.append(cb.mesh)
        self.mesh_names = names
        self.body_ids = np.array(bodies, dtype=np.int64)
        self._root_ids = model.body_rootid[self.body_ids]
        sites = np.array(sites, dtype=np.int64)
        on_site = sites >= 0
        self._local_pos = np.zeros((len(bodies), 3))
        self._local_quat = np.tile([1.0, 0.0, 0.0, 0.0], (len(bodies), 1))
        self._local_pos[on_site] = model.site_pos[sites[on_site]]
        self._local_quat[on_site] = model.site_quat[sites[on_site]]
        self._coupled = np.unique(self.body_ids)
        self.wrench = np.zeros((len(bodies), 6))
        """Last particle wrench per coupled mesh: force (N), torque about the mesh origin (N m)."""
        self.applied_impulse_Ns = np.zeros(3)
        """Σ F dt over all steps of the particle forces applied to the tool bodies, N s."""
        self.footpads = [_name_id(model, mujoco.mjtObj.mjOBJ_GEOM, g, f"{path}.coupling."
                                  f"footpad_geoms.{k}") for k, g in enumerate(config.footpad_geoms)]

    def frames(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Mesh-frame poses and twists of the coupled bodies from the current kinematics.

        Returns:
            position_m [B,3], quaternion_wxyz [B,4], linear_velocity_mps [B,3] (of the frame
            origin), angular_velocity_radps [B,3]; world frame.
        """
        d, b = self.data, self.body_ids
        rotation = d.xmat[b].reshape(-1, 3, 3)
        position = d.xpos[b] + np.einsum("bij,bj->bi", rotation, self._local_pos)
        quaternion = quat_multiply(d.xquat[b], self._local_quat)
        omega = d.cvel[b, :3]
        velocity = d.cvel[b, 3:] + np.cross(omega, position - d.subtree_com[self._root_ids])
        return position, quaternion, velocity, omega

    def mesh_frame(self, mesh: int) -> MeshFrame:
        """The frame of coupled mesh `mesh` (index into ``mesh_names``) now."""
        position, quaternion, velocity, omega = self.frames()
        return MeshFrame.from_pose(position[mesh], quaternion[mesh], velocity[mesh], omega[mesh])

    def step(self) -> None:
        """Advance MuJoCo by one step and the DEM by ``substeps`` sub-steps, exchanging loads."""
        m, d = self.model, self.data
        mujoco.mj_step1(m, d)
        if self.drive is not None:
            self.drive.apply(m, d, d.time)
        if self.sim is not None and len(self.body_ids):
            self._exchange()
        mujoco.mj_step2(m, d)

    def _exchange(self) -> None:
        d, sim = self.data, self.sim
        position, quaternion, velocity, omega = self.frames()
        for i, name in enumerate(self.mesh_names):
            sim.set_mesh_motion(name, position[i], quaternion[i], velocity[i], omega[i])
        sim.step(self.substeps)
        for i, name in enumerate(self.mesh_names):
            force, torque = sim.mesh_wrench(name)
            self.wrench[i, :3] = force
            self.wrench[i, 3:] = torque
        force = self.wrench[:, :3]
        torque_com = self.wrench[:, 3:] + np.cross(position - d.xipos[self.body_ids], force)
        d.xfrc_applied[self._coupled] = 0.0
        np.add.at(d.xfrc_applied, self.body_ids, np.concatenate([force, torque_com], axis=1))
        self.applied_impulse_Ns += force.sum(axis=0) * self.model.opt.timestep

    def footpad_forces(self) -> np.ndarray:
        """Contact force on each footpad geom from all it touches, world frame, float64[P,3] N.

        Valid after ``mj_step2`` (the contact forces of the step just taken).
        """
        m, d = self.model, self.data
        out = np.zeros((len(self.footpads), 3))
        if d.ncon == 0 or not self.footpads:
            return out
        geoms = d.contact.geom[: d.ncon]
        wrench = np.zeros(6)
        for k, g in enumerate(self.footpads):
            for i in np.nonzero((geoms[:, 0] == g) | (geoms[:, 1] == g))[0]:
                mujoco.mj_contactForce(m, d, int(i), wrench)
                # Contact-frame force of geom1 on geom2; rows of `frame` are the axes in world.
                world = d.contact.frame[i].reshape(3, 3).T @ wrench[:3]
                out[k] += world if geoms[i, 1] == g else -world
        return out


def _position_actuator(model, joint_id: int, path: str) -> int:
    """The position actuator (affine bias, gain = −bias[1]) driving joint `joint_id`."""
    for a in range(model.nu):
        if (model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                and model.actuator_trnid[a, 0] == joint_id
                and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
                and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED):
            return a
    raise InputError(f"{path}.motions", f"prescribed joint '{model.joint(joint_id).name}' has no "
                     "position actuator; add <position joint=... kp=...> to the model")


def _name_id(model, kind, name: str, path: str) -> int:
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0:
        count = {mujoco.mjtObj.mjOBJ_BODY: model.nbody, mujoco.mjtObj.mjOBJ_SITE: model.nsite,
                 mujoco.mjtObj.mjOBJ_GEOM: model.ngeom}[kind]
        names = [mujoco.mj_id2name(model, kind, k) for k in range(count)]
        raise InputError(path, f"no {kind.name[6:].lower()} named {name!r}; "
                         f"names: {[n for n in names if n]}")
    return i
