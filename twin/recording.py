"""Rerun recordings of a run: MuJoCo body tree, particles, force arrows, time series and phase.

Everything is logged on the ``sim_time`` timeline (a duration, s) into an ``.rrd`` file:

* ``world/<body>/<child>/...``: one entity per MuJoCo body, mirroring the MJCF body tree, with a
  transform relative to its parent body every :meth:`Recorder.log_bodies` call; each geom is a
  static child entity (``world/<body>/<geom>``) holding its mesh or primitive shape;
* ``world/particles``: points with radii, coloured by speed (or status), decimated: every
  `particle_every`-th call is logged and at most `max_particles` (a fixed random subsample);
* ``world/forces/<name>``: arrows (tool wrench, footpad reactions);
* ``plots/<group>/<series>``: scalar time series (``rr.Scalars``); the blueprint opens one plot per
  group of :data:`DEFAULT_PLOT_GROUPS` beside the 3-D view;
* ``phase``: the sample-chain phase as a text log entry whenever it changes.

Recordings are not byte-reproducible; :func:`summarise` reads one back (entities and frames).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

TIMELINE = "sim_time"

#: Plot groups the blueprint shows (entity ``plots/<group>``), in this order.
DEFAULT_PLOT_GROUPS = (
    "wrist_ft", "base_ft", "footpad_loads", "margins", "particles_per_region", "volume_mass"
)

#: Status colours (RGB) indexed by the integer status code of ``dem.status``.
STATUS_COLOURS = np.array(
    [[200, 170, 120], [230, 80, 40], [40, 160, 230], [120, 120, 120], [160, 60, 200]], np.uint8
)

_GREY = (170, 170, 180)

#: Chunks cut by size only, not by wall-clock ticks (Rerun's default flushes every 0.2 s, so a
#: loaded machine gave 173 to 493 chunks and 2.5-3.5 MB for the same content).
FILE_BATCHER = rr.ChunkBatcherConfig(flush_tick=3600.0, flush_num_bytes=8 * 2**20)


def _xyzw(quaternion_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo's (w, x, y, z) quaternion as Rerun's (x, y, z, w)."""
    q = np.asarray(quaternion_wxyz, dtype=np.float64)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def body_paths(model) -> list[str]:
    """Entity path of every body of `model`: ``world/<root>/<child>/...`` by MJCF body name.

    Unnamed bodies are called ``body<id>``; body 0 (MuJoCo's world body) is ``world``.
    """
    import mujoco

    paths = ["world"]
    for body in range(1, model.nbody):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"
        paths.append(f"{paths[model.body_parentid[body]]}/{rr.escape_entity_path_part(name)}")
    return paths


def speed_colours(speed_mps: np.ndarray, vmax_mps: float) -> np.ndarray:
    """RGB colours (viridis) for speeds from 0 to `vmax_mps` (clipped), shape [n, 3] uint8."""
    from matplotlib import colormaps

    fraction = np.clip(np.asarray(speed_mps) / vmax_mps, 0.0, 1.0)
    return (colormaps["viridis"](fraction)[:, :3] * 255).astype(np.uint8)


class Recorder:
    """Writes a run's Rerun recording to `path` (an ``.rrd`` file).

    Args:
        path: The ``.rrd`` file to write.
        model: The MuJoCo model whose body tree and geoms are logged (None: particles only).
        application_id: Rerun application id (one per scenario, e.g. ``twin-<scenario name>``;
            letters, digits, '-' and '_').
        particle_every: Log particles on every k-th :meth:`log_particles` call only.
        max_particles: At most this many particles per frame (a fixed random subsample).
        speed_max_mps: Speed shown at the top of the colour scale, m/s.
        plot_groups: Plot groups of the default blueprint (entities ``plots/<group>``).
        seed: Seed of the particle subsample.
    """

    def __init__(
        self,
        path: str | Path,
        model=None,
        *,
        application_id: str = "enceladus_twin",
        particle_every: int = 1,
        max_particles: int = 5000,
        speed_max_mps: float = 2.0,
        plot_groups: tuple[str, ...] = DEFAULT_PLOT_GROUPS,
        seed: int = 0,
    ):
        if particle_every < 1 or max_particles < 1:
            raise ValueError("particle_every and max_particles must be at least 1")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.model = model
        self.particle_every = particle_every
        self.max_particles = max_particles
        self.speed_max_mps = speed_max_mps
        self.particle_frames = 0
        self._particle_calls = 0
        self._subsample: np.ndarray | None = None
        self._subsample_n = 0
        self._rng = np.random.default_rng(seed)
        self._phase: str | None = None
        self._series_named: set[str] = set()
        self.rec = rr.RecordingStream(application_id, batcher_config=FILE_BATCHER)
        self.rec.save(self.path, default_blueprint=self._blueprint(plot_groups))
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.paths = body_paths(model) if model is not None else ["world"]
        if model is not None:
            self._log_geoms()

    @staticmethod
    def _blueprint(plot_groups: tuple[str, ...]) -> rrb.Blueprint:
        plots = [rrb.TimeSeriesView(origin=f"plots/{g}", name=g) for g in plot_groups]
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="world", name="3-D"),
                rrb.Vertical(*plots, rrb.TextLogView(origin="phase", name="phase")),
                column_shares=[2, 1],
            ),
            collapse_panels=True,
        )

    def _time(self, time_s: float) -> None:
        self.rec.set_time(TIMELINE, duration=float(time_s))

    def _log_geoms(self) -> None:
        """Each geom once (static): its pose in the body frame and its mesh or primitive."""
        import mujoco

        m = self.model
        for geom in range(m.ngeom):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, geom) or f"geom{geom}"
            entity = f"{self.paths[m.geom_bodyid[geom]]}/{rr.escape_entity_path_part(name)}"
            shape = self._geom_shape(geom)
            if shape is None:
                continue
            self.rec.log(
                entity,
                rr.Transform3D(translation=m.geom_pos[geom], quaternion=_xyzw(m.geom_quat[geom])),
                static=True,
            )
            self.rec.log(entity, shape, static=True)

    def _geom_shape(self, geom: int):
        import mujoco

        m = self.model
        kind = m.geom_type[geom]
        size = m.geom_size[geom]
        rgba = m.geom_rgba[geom]
        colour = (rgba[:3] * 255).astype(np.uint8) if rgba[3] > 0 else np.array(_GREY, np.uint8)
        types = mujoco.mjtGeom
        if kind == types.mjGEOM_MESH:
            mesh = m.geom_dataid[geom]
            v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
            f0, nf = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
            return rr.Mesh3D(
                vertex_positions=m.mesh_vert[v0 : v0 + nv],
                triangle_indices=m.mesh_face[f0 : f0 + nf],
                albedo_factor=colour,
            )
        if kind == types.mjGEOM_BOX:
            return rr.Boxes3D(half_sizes=[size], colors=[colour], fill_mode="solid")
        if kind == types.mjGEOM_SPHERE:
            return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[colour], fill_mode="solid")
        if kind == types.mjGEOM_ELLIPSOID:
            return rr.Ellipsoids3D(half_sizes=[size], colors=[colour], fill_mode="solid")
        if kind == types.mjGEOM_CYLINDER:
            return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[colour],
                                  fill_mode="solid")
        if kind == types.mjGEOM_CAPSULE:
            return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]],
                                 translations=[[0, 0, -size[1]]], colors=[colour])
        if kind == types.mjGEOM_PLANE:
            half = [size[0] or 0.5, size[1] or 0.5, 0.0]
            return rr.Boxes3D(half_sizes=[half], colors=[colour])
        return None

    def log_bodies(self, time_s: float, data) -> None:
        """Transforms of every body relative to its parent, from `data` (after mj_kinematics)."""
        self._time(time_s)
        m = self.model
        for body in range(1, m.nbody):
            parent = m.body_parentid[body]
            rot_parent = data.xmat[parent].reshape(3, 3)
            rot_local = rot_parent.T @ data.xmat[body].reshape(3, 3)
            translation = rot_parent.T @ (data.xpos[body] - data.xpos[parent])
            self.rec.log(self.paths[body],
                         rr.Transform3D(translation=translation, mat3x3=rot_local))

    def log_particles(
        self,
        time_s: float,
        position_m: np.ndarray,
        radius_m: np.ndarray,
        velocity_mps: np.ndarray | None = None,
        status: np.ndarray | None = None,
    ) -> bool:
        """Particles as points: `position_m` [n, 3], `radius_m` [n], optional `velocity_mps` [n, 3]
        (colour by speed) or `status` [n] int (colour by status). Returns whether it was logged."""
        call = self._particle_calls
        self._particle_calls += 1
        if call % self.particle_every:
            return False
        n = len(position_m)
        if n > self.max_particles:
            if self._subsample_n != n:
                pick = self._rng.choice(n, self.max_particles, replace=False)
                self._subsample, self._subsample_n = np.sort(pick), n
            pick = self._subsample
        else:
            pick = slice(None)
        if velocity_mps is not None:
            colours = speed_colours(np.linalg.norm(velocity_mps[pick], axis=1), self.speed_max_mps)
        elif status is not None:
            colours = STATUS_COLOURS[np.asarray(status[pick], dtype=np.int64) % len(STATUS_COLOURS)]
        else:
            colours = None
        self._time(time_s)
        self.rec.log(
            "world/particles",
            rr.Points3D(position_m[pick], radii=radius_m[pick], colors=colours),
        )
        self.particle_frames += 1
        return True

    def log_force(
        self, time_s: float, name: str, point_m: np.ndarray, force_N: np.ndarray,
        scale_m_per_N: float,
    ) -> None:
        """An arrow ``world/forces/<name>`` from `point_m` along `force_N` x `scale_m_per_N`."""
        self._time(time_s)
        self.rec.log(
            f"world/forces/{name}",
            rr.Arrows3D(origins=np.atleast_2d(point_m),
                        vectors=np.atleast_2d(force_N) * scale_m_per_N),
        )

    def log_scalars(self, time_s: float, values: Mapping[str, float | np.ndarray],
                    series: Mapping[str, list[str]] | None = None) -> None:
        """Scalar time series: ``values["wrist_ft/force_N"] = [fx, fy, fz]`` is logged at
        ``plots/wrist_ft/force_N``.

        `series` names the components of a multi-valued entry once (``["x", "y", "z"]``).
        """
        self._time(time_s)
        for key, value in values.items():
            entity = f"plots/{key}"
            if entity not in self._series_named and series and key in series:
                self.rec.log(entity, rr.SeriesLines(names=series[key]), static=True)
                self._series_named.add(entity)
            self.rec.log(entity, rr.Scalars(np.atleast_1d(np.asarray(value, dtype=np.float64))))

    def log_phase(self, time_s: float, phase: str) -> None:
        """The sample-chain phase as a text entry at ``phase``, only when it changes."""
        if phase == self._phase:
            return
        self._phase = phase
        self._time(time_s)
        self.rec.log("phase", rr.TextLog(phase))

    def close(self) -> None:
        """Flush everything to the file and close it."""
        if self.rec is not None:
            self.rec.flush()
            self.rec.disconnect()
            self.rec = None

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def log_particle_file(rec: Recorder, npz_path: str | Path, max_frames: int = 200) -> int:
    """Log a ``particles.npz`` (t_s[T], position_m[T,N,3], optional velocity_mps[T,N,3] and
    radius_m[N], else 0.5 mm) into `rec`, at most `max_frames` frames (on top of the recorder's
    `particle_every`). Returns the number of particle frames logged."""
    with np.load(npz_path) as data:
        times = data["t_s"]
        stride = max(1, int(np.ceil(len(times) / max_frames)))
        position = data["position_m"]
        velocity = data["velocity_mps"] if "velocity_mps" in data.files else None
        radius = data["radius_m"] if "radius_m" in data.files else np.full(position.shape[1], 5e-4)
        before = rec.particle_frames
        for frame in range(0, len(times), stride):
            rec.log_particles(times[frame], position[frame], radius,
                              None if velocity is None else velocity[frame])
    return rec.particle_frames - before


def record_particle_file(
    npz_path: str | Path,
    rrd_path: str | Path,
    application_id: str,
    particle_every: int = 1,
    max_particles: int = 5000,
    max_frames: int = 200,
) -> int:
    """A recording of a DEM run's ``particles.npz`` alone (see :func:`log_particle_file`)."""
    with Recorder(rrd_path, None, application_id=application_id,
                  particle_every=particle_every, max_particles=max_particles) as rec:
        return log_particle_file(rec, npz_path, max_frames)


def summarise(path: str | Path) -> dict[str, dict]:
    """What a recording holds: entity -> ``{"static": bool, "frames": n, "components": [...]}``.

    `frames` counts the distinct ``sim_time`` values at which the entity was logged.
    """
    from rerun.chunk import RrdReader

    entities: dict[str, dict] = {}
    times: dict[str, set] = {}
    for chunk in RrdReader(path).stream():
        entity = str(chunk.entity_path).lstrip("/")
        batch = chunk.to_record_batch()
        info = entities.setdefault(entity, {"static": True, "frames": 0, "components": set()})
        info["components"].update(n for n in batch.schema.names if ":" in n)
        if TIMELINE in batch.schema.names:
            info["static"] = False
            times.setdefault(entity, set()).update(batch.column(TIMELINE).to_pylist())
    for entity, info in entities.items():
        info["frames"] = len(times.get(entity, ()))
        info["components"] = sorted(info["components"])
    return entities


def blueprint_views(path: str | Path) -> list[tuple[str, str, str]]:
    """The views of a recording's saved blueprint: (kind, origin, name), e.g.
    ``("3D", "/world", "3-D")`` or ``("TimeSeries", "/plots/margins", "margins")``."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    views = []
    for store in reader.blueprints():
        for chunk in reader.stream(store=store):
            batch = chunk.to_record_batch()
            if "ViewBlueprint:class_identifier" not in batch.schema.names:
                continue
            columns = [batch.column(f"ViewBlueprint:{c}").to_pylist()
                       for c in ("class_identifier", "space_origin", "display_name")]
            for kind, origin, name in zip(*columns):
                views.append((kind[0], origin[0], name[0]))
    return views


def _plot_key(name: str) -> str:
    """``wrist_ft_force`` -> ``wrist_ft/force`` (sensor names are ``<site>_<quantity>``)."""
    group, _, quantity = name.rpartition("_")
    return f"{group}/{quantity}" if group else name


def timeseries_plots(arrays: Mapping[str, np.ndarray]) -> dict[str, tuple[str, list[str] | None]]:
    """Plot entity (below ``plots/``) and component names of each time-series key (see
    :func:`record_timeseries`); keys that are not plotted are left out."""
    xyz = ["x", "y", "z"]
    plots: dict[str, tuple[str, list[str] | None]] = {}
    for key in arrays:
        kind, _, rest = key.partition(".")
        if kind == "sensor":
            plots[key] = (_plot_key(rest), None)
        elif kind == "tool":
            mesh, _, quantity = rest.rpartition(".")
            plots[key] = (f"tool_wrench/{mesh}/{quantity}", xyz)
        elif kind == "footpad":
            plots[key] = (f"footpad_loads/{rest.rpartition('.')[0]}", xyz)
        elif kind == "mistral" and rest.endswith(".force_N"):
            plots[key] = (f"footpad_loads/{rest.rpartition('.')[0]}_mistral", xyz)
        elif kind == "margin":
            plots[key] = (f"margins/{rest.replace('.', '/')}", None)
        elif key == "lander.utilisation":
            plots[key] = ("margins/utilisation", None)
        elif key == "lander.tool_force_N":
            plots[key] = ("tool_wrench/sampling_force_N", xyz)
        elif kind in ("region", "status") and rest.endswith(".count"):
            plots[key] = (f"particles_per_region/{kind}_{rest[: -len('.count')]}", None)
        elif kind == "volume" and rest.endswith(".mass_kg"):
            plots[key] = (f"volume_mass/{rest[: -len('.mass_kg')]}", None)
    return plots


def key_plot_groups(arrays: Mapping[str, np.ndarray]) -> tuple[str, ...]:
    """The plot groups a twin run's blueprint opens: force-torque sensors (``*_ft``) first, then
    tool wrenches, footpad loads, margins, particles per region and the mass in each named
    volume."""
    groups = [entity.split("/")[0] for entity, _ in timeseries_plots(arrays).values()]
    sensors = [g for g in dict.fromkeys(groups) if g.endswith("_ft")]
    fixed = ["tool_wrench", "footpad_loads", "margins", "particles_per_region", "volume_mass"]
    return tuple(sensors + [g for g in fixed if g in groups])


#: Length of the largest arrow of each family when force scales are automatic, m.
ARROW_LENGTH_M = {"reactions": 0.5, "tool": 0.1}


def force_arrows(model, arrays: Mapping[str, np.ndarray],
                 tool_bodies: Mapping[str, str] | None = None) -> dict[str, tuple[str, str, int]]:
    """Arrows a twin run's time series gives: entity name below ``world/forces`` ->
    (force key, family, anchor), family ``reactions`` or ``tool``. Anchor: a geom id (footpads,
    at the geom centre), a body id + ``model.ngeom`` (tools, at the body frame) or -1 (the
    sampling force, at ``lander.tool_point_m``)."""
    import mujoco

    arrows: dict[str, tuple[str, str, int]] = {}
    for key in arrays:
        kind, _, rest = key.partition(".")
        if kind in ("footpad", "mistral") and rest.endswith(".force_N"):
            geom = rest[: -len(".force_N")]
            gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
            if gid >= 0:
                arrows[geom if kind == "footpad" else f"{geom}_mistral"] = (key, "reactions", gid)
    for mesh, body in (tool_bodies or {}).items():
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if bid >= 0 and f"tool.{mesh}.force_N" in arrays:
            arrows[f"tool_{mesh}"] = (f"tool.{mesh}.force_N", "tool", model.ngeom + bid)
    if "lander.tool_force_N" in arrays and "lander.tool_point_m" in arrays:
        arrows["sampling_force"] = ("lander.tool_force_N", "tool", -1)
    return arrows


def record_timeseries(
    rec: Recorder,
    arrays: Mapping[str, np.ndarray],
    phases: Mapping[str, tuple[float, float]] | None = None,
    force_scale_m_per_N: float | None = None,
    max_frames: int = 2000,
    tool_bodies: Mapping[str, str] | None = None,
) -> int:
    """Log a twin run's ``timeseries.npz`` arrays into `rec` (its model must be the run's).

    Keys read (those present): ``time_s[T]``, ``joint_qpos[T, nq]`` (body tree by forward
    kinematics), ``sensor.<site>_<quantity>`` (-> ``plots/<site>/<quantity>``, e.g. wrist and
    base F/T), ``tool.<mesh>.force_N``/``torque_Nm`` (-> ``plots/tool_wrench/<mesh>/...``),
    ``footpad.<geom>.force_N`` (-> ``plots/footpad_loads/<geom>`` and an arrow at the footpad),
    ``mistral.<geom>.force_N`` (MISTRAL's reaction: ``plots/footpad_loads/<geom>_mistral``, arrow
    ``<geom>_mistral``), ``lander.tool_force_N`` at ``lander.tool_point_m`` (the sampling force:
    ``plots/tool_wrench/sampling_force_N``, arrow ``sampling_force``), ``margin.<...>`` and
    ``lander.utilisation`` (-> ``plots/margins/...``), ``region.<name>.count`` and
    ``status.<name>.count`` (-> ``plots/particles_per_region/...``), ``volume.<name>.mass_kg``
    (-> ``plots/volume_mass/<name>``). `phases` (name -> [start, end] s) gives the phase text;
    `tool_bodies` (mesh -> MuJoCo body) draws each tool force as an arrow at its body.
    Arrows are ``force_scale_m_per_N`` long per newton; None scales each family (footpad
    reactions, tool forces) so its largest arrow is :data:`ARROW_LENGTH_M` long (tool forces are
    millinewtons, reactions tens of newtons); the scales are logged as ``world/forces`` text.
    Rows are decimated to at most `max_frames`. Returns the number of frames logged.
    """
    import mujoco

    times = np.asarray(arrays["time_s"])
    stride = max(1, int(np.ceil(len(times) / max_frames)))
    model = rec.model
    data = mujoco.MjData(model) if model is not None and "joint_qpos" in arrays else None
    plots = timeseries_plots(arrays)
    series = {entity: names for entity, names in plots.values() if names}
    arrows = force_arrows(model, arrays, tool_bodies) if data is not None else {}
    scales = {}
    for family, length in ARROW_LENGTH_M.items():
        peak = max((float(np.linalg.norm(arrays[key], axis=-1).max(initial=0.0))
                    for key, fam, _ in arrows.values() if fam == family), default=0.0)
        scales[family] = (force_scale_m_per_N if force_scale_m_per_N is not None
                          else length / peak if peak > 0 else 1.0)
    if arrows:
        rec.rec.log("world/forces", rr.TextDocument("arrow scales [m/N]: " + ", ".join(
            f"{family} {scale:.4g}" for family, scale in scales.items())), static=True)
    frames = 0
    for row in range(0, len(times), stride):
        t = float(times[row])
        if data is not None:
            data.qpos[:] = arrays["joint_qpos"][row]
            mujoco.mj_kinematics(model, data)
            rec.log_bodies(t, data)
            for name, (key, family, anchor) in arrows.items():
                if anchor < 0:
                    point = arrays["lander.tool_point_m"][row]
                elif anchor < model.ngeom:
                    point = data.geom_xpos[anchor]
                else:
                    point = data.xpos[anchor - model.ngeom]
                rec.log_force(t, name, point, arrays[key][row], scales[family])
        rec.log_scalars(t, {entity: arrays[key][row] for key, (entity, _) in plots.items()},
                        series=series)
        if phases:
            active = [name for name, (start, end) in phases.items() if start <= t < end]
            rec.log_phase(t, "+".join(active) or "idle")
        frames += 1
    return frames
