"""Run a ``kind: twin`` scenario: build the model, motions and DEM, step them coupled, record.

Outputs in the run directory: ``particles.npz`` (``particle_frames`` snapshots: t_s[T],
position_m[T,N,3], velocity_mps[T,N,3], status[T,N], radius_m[N]), ``timeseries.npz`` (every
``record_every`` MuJoCo steps: joint states, sensor readings by name, tool wrenches per mesh,
footpad contact forces, particle counts per status and per DEM region, mass in each carried
volume) and the results dict returned to the CLI (collected mass and efficiency, mass lost per
phase, peak tool forces, wall time). A model with footpads also gets the MISTRAL reaction check
of ``twin.lander_check`` (margins and predictions in ``timeseries.npz``, ``lander_check`` in the
results, ``lander_check.png``).

Collection efficiency = collected mass / mobilised mass, where a particle is mobilised once its
centre has risen more than a diameter above the initial top of the particles (:meth:`TwinRun.
thrown`, checked every MuJoCo step: the excavated sample; the studies' thrown grains); the mass
of the particles more than a diameter away from where they started at the end, the disturbed
bed included, is ``displaced_mass_kg``. The collected mass is
taken at the end: where the collection volume belongs to a coupled ``collection_cup``, the mass
the cup retains (``twin.cup_retention``: in the cavity with too little energy
in the cup's frame to rise over the lowest inlet-rim point, the studies' rule), otherwise the
mass inside the volume's box; the mass inside the box is always reported too
(``in_<volume>_box_mass_kg``: for a cup it includes the grains passing through), and
``collected_rule`` names the rule used.
"""

from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np

from dem.errors import InputError
from dem.schema import load
from dem.status import IN_REGION, NAMES as STATUS_NAMES
from twin import model_builders
from twin.coupling import Coupler, ServoDrive
from twin.cup_retention import retained_mass_kg
from twin.disturbances import DisturbanceModel
from twin.lander_check import LanderCheck
from twin.motions import MotionPlan
from twin.twin_config import TwinConfig

MJ_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
"""MuJoCo state saved in checkpoints: everything mj_step reads (incl. warm start, xfrc)."""

REPO_DIR = Path(__file__).resolve().parents[1]
"""Relative model files are also looked up here (``models/...``)."""


def build_model(config, path: str = "twin.model", bodies=()) -> mujoco.MjModel:
    """The MuJoCo model of a ``model:`` block (builder function or MJCF file).

    An MJCF file's meshes of the coupled `bodies` (``twin.coupling.bodies``) take those bodies'
    shape parameters (``model_builders.reshape_coupled_meshes``): one shape for MuJoCo and DEM.
    """
    if (config.builder is None) == (config.file is None):
        raise InputError(path, "give exactly one of builder, file")
    if config.file is not None:
        file = Path(config.file)
        if not file.is_absolute() and not file.is_file():
            file = REPO_DIR / file
        if not file.is_file():
            raise InputError(f"{path}.file", f"{config.file}: no such MJCF file (relative paths: "
                             f"from the working directory or {REPO_DIR})")
        spec = mujoco.MjSpec.from_file(str(file))
        model_builders.reshape_coupled_meshes(spec, file, bodies)
        return spec.compile()
    builder = getattr(model_builders, config.builder, None)
    if not callable(builder):
        names = [n for n in dir(model_builders) if not n.startswith("_")
                 and callable(getattr(model_builders, n))]
        raise InputError(f"{path}.builder", f"unknown builder {config.builder!r}; known: {names}")
    built = builder(**config.params)
    if isinstance(built, mujoco.MjSpec):
        return built.compile()
    if isinstance(built, str):
        return mujoco.MjModel.from_xml_string(built)
    return built


class TwinRun:
    """A coupled twin assembled from a scenario's ``twin:`` and ``dem:`` blocks.

    Args:
        config: the loaded ``twin:`` block.
        raw_dem: the ``dem:`` mapping, or None for a MuJoCo-only run.
        seed: DEM seed.
    """

    def __init__(self, config: TwinConfig, raw_dem: dict | None, seed: int = 0):
        self.config = config
        self.model = build_model(config.model, bodies=config.coupling.bodies)
        self.data = mujoco.MjData(self.model)
        if config.model.keyframe is not None:
            key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, config.model.keyframe)
            if key < 0 and config.model.keyframe != "home":
                raise InputError("twin.model.keyframe", f"no keyframe {config.model.keyframe!r}")
            if key >= 0:
                mujoco.mj_resetDataKeyframe(self.model, self.data, key)
        self.lander = LanderCheck.for_run(config, self.model)
        if self.lander is not None:
            config = self.config = LanderCheck.with_footpads(config, self.lander.footpads)
        self.sim = None
        if raw_dem is not None:
            from dem.simulation import Simulation

            self.sim = Simulation.from_dict(raw_dem, seed=seed)
        self._set_gravity()
        self.plan = MotionPlan(self.model, config.motions, "twin.motions", self.data.qpos)
        disturbance = None
        dcfg = config.effects.disturbances
        if dcfg.enabled:
            gravity = float(np.linalg.norm(self.model.opt.gravity))
            disturbance = DisturbanceModel(dcfg, self.plan.windows, gravity)
        self.disturbance = disturbance
        coupling = config.coupling
        self.drive = ServoDrive(self.model, self.data, self.plan, coupling, disturbance, dcfg.site,
                                dcfg.joints, config.hold_joints)
        if self.sim is not None:
            self._add_meshes()
            self.sim.check_awake_meshes()
        self.coupler = Coupler(self.model, self.data, coupling, self.drive, self.sim)
        if self.lander is not None:
            self.lander.settle(self.model, self.data, self.drive)
        self.duration_s = self.plan.end_s if config.duration_s is None else config.duration_s
        for name, volume in config.volumes.items():
            if volume.mesh not in self.coupler.mesh_names:
                raise InputError(f"twin.volumes.{name}.mesh", f"{volume.mesh!r} is not a coupled "
                                 f"mesh; coupled: {self.coupler.mesh_names}")
        if config.collection_volume is not None and config.collection_volume not in config.volumes:
            raise InputError("twin.collection_volume", f"no volume {config.collection_volume!r}; "
                             f"volumes: {sorted(config.volumes)}")

    def _set_gravity(self) -> None:
        wanted = self.config.gravity_mps2
        if self.sim is not None:
            dem_gravity = tuple(self.sim.config.gravity_mps2)
            if wanted is not None and not np.allclose(wanted, dem_gravity):
                raise InputError("twin.gravity_mps2", f"{wanted} differs from dem.gravity_mps2 "
                                 f"{dem_gravity}; one gravity acts on the arm and the particles")
            wanted = dem_gravity
        if wanted is not None:
            self.model.opt.gravity[:] = wanted

    def _add_meshes(self) -> None:
        from dem import geometry

        for i, body in enumerate(self.config.coupling.bodies):
            if body.part is None:
                continue
            here = f"twin.coupling.bodies.{i}"
            if body.mesh in self.sim.mesh_names:
                raise InputError(f"{here}.mesh", f"mesh {body.mesh!r} is defined in the dem block "
                                 "too; give the part in one place")
            mesh = geometry.build(body.part, body.params, f"{here}.params")
            self.sim.add_mesh(body.mesh, mesh.vertices, mesh.faces, body.material, f"{here}")

    def run(self, out_dir: str | Path | None = None, progress=None, checkpointer=None) -> dict:
        """Step to ``duration_s``; write the outputs into `out_dir`; return the results.

        With a ``twin.checkpoint.Checkpointer`` the run resumes from its last checkpoint (bit
        for bit: MuJoCo integration state, DEM checkpoint, recorded rows) and polls it every step.
        """
        if out_dir is not None:  # made before stepping, so a long run cannot fail at its end
            Path(out_dir).mkdir(parents=True, exist_ok=True)
        m, d = self.model, self.data
        n_steps = int(round(self.duration_s / m.opt.timestep))
        every = self.config.coupling.record_every
        series = _Series(self, n_steps // every + 1)
        frames = self._frames(n_steps)
        snapshots: list[tuple] = []
        self.peak_force_N = np.zeros(len(self.coupler.mesh_names))
        self.start_position = None if self.sim is None else self.sim.state.position_m.copy()
        self.max_z_m = None if self.sim is None else self.start_position[:, 2].copy()
        first = 0
        saved = checkpointer.load() if checkpointer is not None else None
        if saved is not None:
            first = int(saved.meta["step"])
            snapshots = self._restore(saved.arrays, series)
        wall = time.perf_counter()
        phase = ""
        for step in range(first, n_steps):
            time_s = d.time
            self.coupler.step()
            self.track_heights()
            np.maximum(self.peak_force_N, np.linalg.norm(self.coupler.wrench[:, :3], axis=1),
                       out=self.peak_force_N)
            if step % every == 0:
                series.add(d.time)
            if step in frames:
                s = self.sim.state
                snapshots.append((d.time, s.position_m.copy(), s.velocity_mps.copy(),
                                  s.status.copy()))
            if progress is not None and (step % 100 == 0 or step == n_steps - 1):
                current = self._phase_at(time_s)
                if current != phase and hasattr(progress, "set_phase"):
                    progress.set_phase(current)
                phase = current
                progress(d.time, step + 1, 0 if self.sim is None else self.sim.n_particles)
            if checkpointer is not None:
                checkpointer.poll(d.time, step + 1,
                                  lambda: (self._checkpoint(series, snapshots), {}))
        wall = time.perf_counter() - wall
        arrays = series.arrays()
        lander = None if self.lander is None else self.lander.evaluate(self.model, arrays, out_dir)
        if out_dir is not None:
            np.savez_compressed(Path(out_dir) / "timeseries.npz", **arrays)
            if snapshots:
                t, position, velocity, status = (np.array(x) for x in zip(*snapshots))
                np.savez_compressed(Path(out_dir) / "particles.npz", t_s=t, position_m=position,
                                    velocity_mps=velocity, status=status,
                                    radius_m=self.sim.state.radius_m)
        results = self._results(arrays, series, self.start_position, n_steps, wall)
        return results if lander is None else {**results, "lander_check": lander}

    def _checkpoint(self, series: "_Series", snapshots: list) -> dict[str, np.ndarray]:
        """Everything a resumed run needs, as named arrays."""
        state = np.zeros(mujoco.mj_stateSize(self.model, MJ_STATE))
        mujoco.mj_getState(self.model, self.data, state, MJ_STATE)
        out = {"mujoco_state": state, "peak_force_N": self.peak_force_N,
               "applied_impulse_Ns": self.coupler.applied_impulse_Ns,
               "wrench": self.coupler.wrench}
        out.update({f"series.{k}": v for k, v in series.state().items()})
        if self.sim is not None:
            out.update({f"dem.{k}": v for k, v in self.sim.checkpoint().items()})
            out["start_position_m"] = self.start_position
            out["max_z_m"] = self.max_z_m
            for i, key in enumerate(("t_s", "position_m", "velocity_mps", "status")):
                out[f"snapshot.{key}"] = np.array([x[i] for x in snapshots])
        return out

    def _restore(self, arrays: dict, series: "_Series") -> list[tuple]:
        """Return to a :meth:`_checkpoint`; gives the particle snapshots taken so far."""
        mujoco.mj_setState(self.model, self.data, arrays["mujoco_state"], MJ_STATE)
        self.peak_force_N[:] = arrays["peak_force_N"]
        self.coupler.applied_impulse_Ns[:] = arrays["applied_impulse_Ns"]
        self.coupler.wrench[:] = arrays["wrench"]
        series.restore({k[len("series."):]: v for k, v in arrays.items()
                        if k.startswith("series.")})
        if self.sim is None:
            return []
        self.sim.restore({k[len("dem."):]: v for k, v in arrays.items() if k.startswith("dem.")})
        self.start_position = arrays["start_position_m"]
        self.max_z_m = arrays["max_z_m"].copy()
        keys = ("t_s", "position_m", "velocity_mps", "status")
        return [tuple(arrays[f"snapshot.{k}"][j] for k in keys)
                for j in range(len(arrays["snapshot.t_s"]))]

    def track_heights(self) -> None:
        """Raise each particle's highest centre so far (``max_z_m``) to its current height
        (every MuJoCo step; idempotent, so a tracker may call it at its own checks too)."""
        if self.sim is not None:
            np.maximum(self.max_z_m, self.sim.state.position_m[:, 2], out=self.max_z_m)

    def thrown(self) -> np.ndarray:
        """Mask ``[n]`` of the mobilised particles: the centre rose more than a diameter above
        the initial top of the particles (the highest initial centre) at some MuJoCo step;
        grains slumping or stirred in the bed are not."""
        radius_m = self.sim.state.radius_m
        return self.max_z_m > self.start_position[:, 2].max() + 2 * radius_m

    def _frames(self, n_steps: int) -> set[int]:
        """MuJoCo step indices after which a particle snapshot is kept (last step included)."""
        count = self.config.particle_frames
        if self.sim is None or count == 0 or n_steps == 0:
            return set()
        return {int(round(k)) for k in np.linspace(0, n_steps - 1, min(count, n_steps))}

    def _phase_at(self, time_s: float) -> str:
        active = [w.name for w in self.plan.windows if w.start_s <= time_s < w.end_s]
        return "+".join(active)

    def _results(self, arrays: dict, series: "_Series", start_position, n_steps: int,
                 wall_s: float) -> dict:
        results = {
            "mujoco_steps": n_steps,
            "dem_substeps_per_step": self.coupler.substeps,
            "simulated_time_s": n_steps * self.model.opt.timestep,
            "coupling_wall_time_s": wall_s,
            "phases": {w.name: [w.start_s, w.end_s] for w in self.plan.windows},
        }
        if self.disturbance is not None:
            results["disturbance"] = {
                "stiffness_ratio": self.disturbance.stiffness_ratio,
                "natural_frequency_hz": self.disturbance.natural_frequency_hz,
                "frequency_hz": {n: self.disturbance.frequency_hz(n)
                                 for n in self.disturbance.names},
                "peak_position_m": {n: self.disturbance.peak_position_m(n)
                                    for n in self.disturbance.names},
            }
        results["peak_tool_force_N"] = dict(zip(self.coupler.mesh_names,
                                                self.peak_force_N.tolist()))
        if self.sim is None:
            return results
        state = self.sim.state
        results["n_particles"] = int(state.n)
        results["applied_impulse_Ns"] = self.coupler.applied_impulse_Ns.tolist()
        moved = np.linalg.norm(state.position_m - start_position, axis=1) > 2 * state.radius_m
        results["displaced_mass_kg"] = float(state.mass_kg[moved].sum())
        mobilised = float(state.mass_kg[self.thrown()].sum())
        results["mobilised_mass_kg"] = mobilised
        times = arrays["time_s"]
        loss = {}
        for name in self.config.volumes:
            mass = arrays[f"volume.{name}.mass_kg"]
            loss[name] = {}
            for w in self.plan.windows:
                start = float(np.interp(w.start_s, times, mass))
                end = float(np.interp(w.end_s, times, mass))
                loss[name][w.name] = {"start_mass_kg": start, "end_mass_kg": end,
                                      "loss_fraction": (start - end) / start if start > 0 else 0.0}
        results["loss_per_phase"] = loss
        name = self.config.collection_volume
        if name is not None:
            in_box = float(series.volume_masses_kg()[series.volume_names.index(name)])
            retained = retained_mass_kg(self, self.config.volumes[name].mesh)
            collected = in_box if retained is None else retained
            results[f"in_{name}_box_mass_kg"] = in_box
            results["collected_mass_kg"] = collected
            results["collected_rule"] = ("in the volume" if retained is None else
                                         "retained by the cup (cannot_leave)")
            results["collection_efficiency"] = collected / mobilised if mobilised > 0 else 0.0
        return results


class _Series:
    """Preallocated time series of one run (see the module docstring)."""

    def __init__(self, run: TwinRun, capacity: int):
        self.run, self.n = run, 0
        m, sim, coupler = run.model, run.sim, run.coupler
        self.time_s = np.zeros(capacity)
        self.qpos = np.zeros((capacity, m.nq))
        self.qvel = np.zeros((capacity, m.nv))
        self.sensors = np.zeros((capacity, m.nsensordata))
        self.wrench = np.zeros((capacity, len(coupler.mesh_names), 6))
        self.footpads = np.zeros((capacity, len(coupler.footpads), 3))
        self.region_names = [] if sim is None else list(sim.config.regions)
        self.regions = np.zeros((capacity, len(self.region_names)), dtype=np.int64)
        self.status = np.zeros((capacity, len(STATUS_NAMES)), dtype=np.int64)
        volumes = run.config.volumes
        self.volume_names = list(volumes)
        self.volume_mesh = [coupler.mesh_names.index(v.mesh) for v in volumes.values()]
        self.volume_box = [(np.array(v.min_m), np.array(v.max_m)) for v in volumes.values()]
        self.volumes = np.zeros((capacity, len(volumes)))

    def add(self, time_s: float) -> None:
        """Record the step just taken: state at its end (`time_s`), its loads and sensors."""
        run, k = self.run, self.n
        d = run.data
        self.time_s[k] = time_s
        self.qpos[k], self.qvel[k] = d.qpos, d.qvel
        self.sensors[k] = d.sensordata
        self.wrench[k] = run.coupler.wrench
        self.footpads[k] = run.coupler.footpad_forces()
        sim = run.sim
        if sim is not None:
            s = sim.state
            self.status[k] = np.bincount(s.status, minlength=len(STATUS_NAMES))[: len(STATUS_NAMES)]
            if self.region_names:
                inside = s.region_id[s.status == IN_REGION]
                self.regions[k] = np.bincount(inside, minlength=len(self.region_names))
            if self.volume_names:
                self.volumes[k] = self.volume_masses_kg()
        self.n += 1

    def volume_masses_kg(self) -> np.ndarray:
        """Particle mass (kg) inside each carried volume's box now ``[n_volumes]``."""
        s = self.run.sim.state
        out = np.zeros(len(self.volume_names))
        for j, (mesh, (lo, hi)) in enumerate(zip(self.volume_mesh, self.volume_box)):
            inside = self.run.coupler.mesh_frame(mesh).in_box(s.position_m, lo, hi)
            out[j] = s.mass_kg[inside].sum()
        return out

    BUFFERS = ("time_s", "qpos", "qvel", "sensors", "wrench", "footpads", "regions", "status",
               "volumes")

    def state(self) -> dict[str, np.ndarray]:
        """The rows recorded so far, per buffer (for checkpoints)."""
        return {k: getattr(self, k)[: self.n] for k in self.BUFFERS}

    def restore(self, rows: dict[str, np.ndarray]) -> None:
        """Refill the buffers from :meth:`state`."""
        self.n = len(rows["time_s"])
        for k in self.BUFFERS:
            getattr(self, k)[: self.n] = rows[k]

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded rows by name (npz keys)."""
        m, n, run = self.run.model, self.n, self.run
        out = {"time_s": self.time_s[:n], "joint_qpos": self.qpos[:n], "joint_qvel": self.qvel[:n]}
        for j in range(m.njnt):
            out[f"joint.{m.joint(j).name}.qpos"] = self.qpos[:n, m.jnt_qposadr[j]]
        for i in range(m.nsensor):
            adr, dim = m.sensor_adr[i], m.sensor_dim[i]
            out[f"sensor.{m.sensor(i).name}"] = self.sensors[:n, adr:adr + dim]
        for i, name in enumerate(run.coupler.mesh_names):
            out[f"tool.{name}.force_N"] = self.wrench[:n, i, :3]
            out[f"tool.{name}.torque_Nm"] = self.wrench[:n, i, 3:]
        for i, name in enumerate(run.config.coupling.footpad_geoms):
            out[f"footpad.{name}.force_N"] = self.footpads[:n, i]
        for i, name in enumerate(STATUS_NAMES):
            out[f"status.{name}.count"] = self.status[:n, i]
        for i, name in enumerate(self.region_names):
            out[f"region.{name}.count"] = self.regions[:n, i]
        for i, name in enumerate(self.volume_names):
            out[f"volume.{name}.mass_kg"] = self.volumes[:n, i]
        return out


def run_twin_scenario(raw_scenario: dict, out_dir, seed: int = 0, progress=None,
                      checkpointer=None) -> dict:
    """Entry point of ``twin run`` for ``kind: twin``: validate, run (resuming from
    `checkpointer`'s last checkpoint if it has one), return the results dict."""
    config = load(TwinConfig, raw_scenario.get("twin"), "twin")
    run = TwinRun(config, raw_scenario.get("dem"), seed=seed)
    started = time.perf_counter()
    results = run.run(out_dir, progress, checkpointer)
    results["wall_time_s"] = time.perf_counter() - started
    return results
