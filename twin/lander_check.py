"""Reaction checks of a twin run's lander: MuJoCo footpad contacts vs MISTRAL (eq. 2.10–2.15).

For every recorded step of a twin run whose model has footpads (geoms named ``footpad<n>_geom``,
as the lander models build them, or the ones the ``twin.lander_check`` block names):

* the ground's force on each footpad from MuJoCo's contacts (``footpad.<geom>.force_N``, normal
  and tangential: the LRF's Z and XY);
* the sampling force: the particles' wrench on the tool meshes (the soil's force on the tool,
  carried into the lander through the arm), summed about the first tool mesh's frame origin;
* MISTRAL's reactions for that instantaneous wrench on the rigid lander (equal-spring closure of
  eq. 2.12, :func:`twin.mistral_contacts.check_footpad_contacts`), with the footpad contact points
  and the centre of gravity of the lander with its arm taken from the simulated pose at that
  step, and the slide and lift margins L_xy - |R_xy| and R_z - L_z (eq. 2.13–2.15) of both.

Frame: the MuJoCo world frame is the LRF (the lander models keep the terrain in the world's XY
plane and tilt gravity for a slope, as ``twin.mistral.weight_N``). Footpad contact point D_n: the
footpad geom's centre lowered by its radius (sphere footpads touching the ground at one point,
like MISTRAL's springs). The arm's inertial forces are in MuJoCo's reactions but not in MISTRAL's
statics, so the difference measures the dynamic part (and the contact compliance).

Outputs (:meth:`LanderCheck.evaluate`): ``timeseries.npz`` keys ``margin.<pad>.slide_N``,
``margin.<pad>.lift_N`` (MuJoCo), ``margin.<pad>.slide_mistral_N``, ``margin.<pad>.lift_mistral_N``,
``mistral.<pad>.force_N`` (predicted reactions), ``lander.*`` (tool wrench and point, centre of
gravity, footpad points, violations, F_s,max and utilisation); the ``lander_check`` entry of
``results.json``; ``lander_check.png``.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import mujoco
import numpy as np

from dem.errors import InputError
from dem.schema import block, spec
from twin.mistral import LIMIT_NAMES
from twin.mistral_contacts import ContactCheck, check_footpad_contacts

FOOTPAD_NAME = re.compile(r"footpad(\d+)_geom")
"""Footpad geoms found automatically (``models/lander3``, ``models/lander4``), by number."""


@block
class LanderCheckConfig:
    """The ``twin.lander_check`` block: MISTRAL checks of the simulated footpad reactions."""

    enabled: bool = spec("check the footpad reactions of a model that has a lander",
                         default=True)
    footpad_geoms: list[str] | None = spec(
        "footpad geoms in MISTRAL's numbering (null: twin.coupling.footpad_geoms, else the "
        "model's geoms named footpad<n>_geom by n); at least 3", default=None)
    footpad_mu: float | None = spec(
        "footpad-ground friction coefficient μ of L_xy (null: the first footpad geom's sliding "
        "friction, which is the contact's in the lander models)", default=None, gt=0)
    margin_xy: float = spec("margin M_xy on the friction force, eq. 2.13 (1 = 100 %, table 2.5)",
                            default=1.0, ge=0)
    margin_z: float = spec("margin M_z on the minimum vertical reaction, eq. 2.14 (table 2.5)",
                           default=1.0, ge=0)
    kz_N: float = spec("minimum vertical reaction K_z per footpad, eq. 2.14", unit="N",
                       default=0.0, ge=0)
    sampling_wrench: str = spec(
        "the load the lander gets from the arm: 'particles' (the particles' wrench on "
        "tool_meshes, MISTRAL's F_s) or the prefix of a force/torque sensor pair "
        "(<prefix>_force, <prefix>_torque on one site, e.g. arm_base_ft): the wrench the bodies "
        "beyond that site exert there, their weight and inertia included (their mass then "
        "leaves the lander's weight)", default="particles")
    tool_meshes: list[str] | None = spec(
        "coupled meshes whose particle wrench is the sampling force (null: all coupled meshes)",
        default=None)
    start_s: float = spec("margins are judged from this time on (earlier rows are recorded)",
                          unit="s", default=0.0, ge=0)
    settle_s: float = spec(
        "MuJoCo-only settling of the lander on its footpads before t = 0, the servoed joints "
        "held at their start (the DEM does not step; its bed settles on its own)",
        unit="s", default=0.0, ge=0)
    force_max_N: float = spec("upper bound F_s2 of the F_s,max search, eq. 2.18", unit="N",
                              default=1.0e4, gt=0)


PATH = "twin.lander_check"


class LanderCheck:
    """The footpads, weight and tool meshes of one run's lander; see the module docstring.

    Use :meth:`for_run` (None when the check is off or the model has no footpads).
    """

    def __init__(self, config: LanderCheckConfig, model, footpads: list[str],
                 tool_meshes: list[str], coupled):
        self.config, self.footpads = config, footpads
        self.geom_ids = [model.geom(g).id for g in footpads]
        roots = {int(model.body_rootid[model.geom_bodyid[g]]) for g in self.geom_ids}
        if len(roots) != 1:
            raise InputError(f"{PATH}.footpad_geoms", f"footpads {footpads} are on {len(roots)} "
                             "separate bodies; they must belong to one lander")
        self.root = roots.pop()
        sphere = model.geom_type[self.geom_ids] == mujoco.mjtGeom.mjGEOM_SPHERE
        self.drop_m = np.where(sphere, model.geom_size[self.geom_ids, 0], 0.0)
        self.mu = (float(model.geom_friction[self.geom_ids[0], 0]) if config.footpad_mu is None
                   else config.footpad_mu)
        self.sensor = None if config.sampling_wrench == "particles" else _sensor_pair(
            model, config.sampling_wrench, self.root)
        self.tool_meshes = [] if self.sensor is not None else tool_meshes
        mass = model.body_subtreemass[self.root]
        if self.sensor is not None:
            mass -= model.body_subtreemass[self.sensor[3]]
        self.weight_N = mass * np.array(model.opt.gravity)
        frames = {b.mesh: b for b in coupled}
        self.tool_frames = []
        for mesh in self.tool_meshes:
            body = model.body(frames[mesh].body).id
            site = -1 if frames[mesh].site is None else model.site(frames[mesh].site).id
            self.tool_frames.append((body, site))

    @classmethod
    def for_run(cls, config, model) -> LanderCheck | None:
        """The check of a ``twin:`` block (``twin.twin_config.TwinConfig``) on `model`."""
        check = config.lander_check
        if not check.enabled:
            return None
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
                 for g in range(model.ngeom)]
        if check.footpad_geoms is not None:
            footpads, key = check.footpad_geoms, f"{PATH}.footpad_geoms"
        elif config.coupling.footpad_geoms:
            footpads, key = config.coupling.footpad_geoms, "twin.coupling.footpad_geoms"
        else:
            found = [(int(m.group(1)), n) for n in names if (m := FOOTPAD_NAME.fullmatch(n))]
            footpads, key = [n for _, n in sorted(found)], f"{PATH}.footpad_geoms"
        if not footpads:
            return None
        for k, name in enumerate(footpads):
            if name not in names:
                raise InputError(f"{key}.{k}", f"no geom named {name!r}; footpad-like geoms: "
                                 f"{[n for n in names if 'footpad' in n]}")
        if len(footpads) < 3:
            raise InputError(key, f"{len(footpads)} footpads; MISTRAL needs at least 3")
        coupled = [b.mesh for b in config.coupling.bodies]
        tools = coupled if check.tool_meshes is None else check.tool_meshes
        for k, mesh in enumerate(tools):
            if mesh not in coupled:
                raise InputError(f"{PATH}.tool_meshes.{k}", f"{mesh!r} is not a coupled mesh; "
                                 f"coupled: {coupled}")
        return cls(check, model, list(footpads), list(tools), config.coupling.bodies)

    @staticmethod
    def with_footpads(config, footpads: list[str]):
        """`config` (a TwinConfig) with ``coupling.footpad_geoms`` set, so the run records them."""
        coupling = dataclasses.replace(config.coupling, footpad_geoms=list(footpads))
        return dataclasses.replace(config, coupling=coupling)

    def settle(self, model, data, drive) -> int:
        """Step MuJoCo alone for ``settle_s`` with `drive` holding its joints at their t = 0
        targets, then set the clock back to 0. Returns the number of steps."""
        steps = int(round(self.config.settle_s / model.opt.timestep))
        for _ in range(steps):
            mujoco.mj_step1(model, data)
            if drive is not None:
                drive.apply(model, data, 0.0)
            mujoco.mj_step2(model, data)
        data.time = 0.0
        return steps

    def geometry(self, model, arrays: dict) -> dict[str, np.ndarray]:
        """Footpad points, centre of gravity and tool-frame origins of every recorded row, from
        forward kinematics of ``joint_qpos``: ``pads_m`` (T, n, 3), ``cg_m`` (T, 3) (without the
        bodies beyond a sensor site), ``tool_origin_m`` (T, k, 3), and that site's
        ``site_point_m`` (T, 3) and ``site_rotation`` (T, 3, 3). A row's qpos is the state at the
        end of the step whose contact forces it holds (one step of motion apart: micrometres)."""
        qpos = arrays["joint_qpos"]
        data = mujoco.MjData(model)
        pads = np.zeros((len(qpos), len(self.geom_ids), 3))
        cg = np.zeros((len(qpos), 3))
        origins = np.zeros((len(qpos), len(self.tool_frames), 3))
        site_point = np.zeros((len(qpos), 3))
        site_rotation = np.zeros((len(qpos), 3, 3))
        mass = model.body_subtreemass
        for row, q in enumerate(qpos):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            pads[row] = data.geom_xpos[self.geom_ids]
            cg[row] = data.subtree_com[self.root]
            for j, (body, site) in enumerate(self.tool_frames):
                origins[row, j] = data.site_xpos[site] if site >= 0 else data.xpos[body]
            if self.sensor is not None:
                site, beyond = self.sensor[2], self.sensor[3]
                cg[row] = ((mass[self.root] * cg[row] - mass[beyond] * data.subtree_com[beyond])
                           / (mass[self.root] - mass[beyond]))
                site_point[row] = data.site_xpos[site]
                site_rotation[row] = data.site_xmat[site].reshape(3, 3)
        pads[..., 2] -= self.drop_m
        return {"pads_m": pads, "cg_m": cg, "tool_origin_m": origins,
                "site_point_m": site_point, "site_rotation": site_rotation}

    def load(self, arrays: dict, geometry: dict) -> tuple[np.ndarray, ...]:
        """The arm's load on the lander per row: force (T, 3), torque about the point (T, 3),
        point (T, 3), world frame (see ``sampling_wrench``)."""
        if self.sensor is not None:
            # A MuJoCo force/torque sensor reads the parent's wrench on the child (the bodies
            # beyond the site), in the site frame: the lander gets minus that.
            rotation = geometry["site_rotation"]
            force = -np.einsum("tij,tj->ti", rotation, arrays[f"sensor.{self.sensor[0]}"])
            torque = -np.einsum("tij,tj->ti", rotation, arrays[f"sensor.{self.sensor[1]}"])
            return force, torque, geometry["site_point_m"]
        steps = len(arrays["time_s"])
        force, torque = np.zeros((steps, 3)), np.zeros((steps, 3))
        point = (geometry["tool_origin_m"][:, 0] if self.tool_meshes
                 else geometry["cg_m"])  # no tool: zero force, any point
        for j, mesh in enumerate(self.tool_meshes):
            f = arrays[f"tool.{mesh}.force_N"]
            force += f
            torque += arrays[f"tool.{mesh}.torque_Nm"] + np.cross(
                geometry["tool_origin_m"][:, j] - point, f)
        return force, torque, point

    def evaluate(self, model, arrays: dict, out_dir: str | Path | None = None) -> dict:
        """Add the check's arrays to `arrays` (a run's time series), plot it into `out_dir` and
        return the ``lander_check`` results (see :func:`summarise`)."""
        times = arrays["time_s"]
        measured = np.stack([arrays[f"footpad.{g}.force_N"] for g in self.footpads], axis=1)
        geometry = self.geometry(model, arrays)
        force, torque, point = self.load(arrays, geometry)
        c = self.config
        check = check_footpad_contacts(
            measured, force, point, geometry["pads_m"], self.weight_N, geometry["cg_m"],
            self.mu, c.margin_xy, c.margin_z, c.kz_N, time_s=times, tool_torque_Nm=torque,
            force_max_N=c.force_max_N)
        for n, pad in enumerate(self.footpads):
            arrays[f"margin.{pad}.slide_N"] = check.slide_margin_N[:, n]
            arrays[f"margin.{pad}.lift_N"] = check.lift_margin_N[:, n]
            arrays[f"margin.{pad}.slide_mistral_N"] = check.predicted_slide_margin_N[:, n]
            arrays[f"margin.{pad}.lift_mistral_N"] = check.predicted_lift_margin_N[:, n]
            arrays[f"mistral.{pad}.force_N"] = check.predicted_reactions_N[:, n]
        arrays.update({
            "lander.tool_force_N": force, "lander.tool_torque_Nm": torque,
            "lander.tool_point_m": point, "lander.cg_m": geometry["cg_m"],
            "lander.pad_point_m": geometry["pads_m"], "lander.violated": check.violated,
            "lander.reaction_error_N": check.reaction_error_N,
            "lander.fs_max_N": check.fs_max_N, "lander.utilisation": check.utilisation,
        })
        results = summarise(check, self.footpads, self.weight_N, c.start_s)
        results.update(footpad_mu=self.mu, margin_xy=c.margin_xy, margin_z=c.margin_z,
                       kz_N=c.kz_N, sampling_wrench=c.sampling_wrench,
                       tool_meshes=self.tool_meshes, settle_s=c.settle_s)
        if out_dir is not None:
            plot(check, self.footpads, Path(out_dir) / "lander_check.png", c.start_s)
        return results


def _sensor_pair(model, prefix: str, root: int) -> tuple[str, str, int, int]:
    """(force sensor, torque sensor, site id, body beyond the site) of ``<prefix>_force`` and
    ``<prefix>_torque``; InputError unless both exist on one site of the lander's subtree."""
    key = f"{PATH}.sampling_wrench"
    names = [model.sensor(i).name for i in range(model.nsensor)]
    pair = []
    for suffix, kind in (("force", mujoco.mjtSensor.mjSENS_FORCE),
                         ("torque", mujoco.mjtSensor.mjSENS_TORQUE)):
        name = f"{prefix}_{suffix}"
        if name not in names or model.sensor(name).type != kind:
            pairs = sorted({n[: -len("_force")] for n in names if n.endswith("_force")})
            raise InputError(key, f"no {suffix} sensor {name!r}; allowed: 'particles' or a "
                             f"force/torque sensor prefix {pairs}")
        pair.append(model.sensor(name))
    site = int(pair[0].objid[0])
    body = int(model.site_bodyid[site])
    if int(pair[1].objid[0]) != site or model.body_rootid[body] != root or body == root:
        raise InputError(key, f"sensors of {prefix!r} must share one site on a body carried by "
                         "the lander (not the lander's root body)")
    return pair[0].name, pair[1].name, site, body


def _intervals(times: np.ndarray, flags: np.ndarray) -> list[list[float]]:
    """[first, last] time of each run of consecutive True rows of `flags`."""
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [[float(times[a]), float(times[b])] for a, b in zip(starts, ends)]


def summarise(check: ContactCheck, footpads: list[str], weight_N, start_s: float = 0.0) -> dict:
    """The ``lander_check`` figures of a run, over the rows at or after `start_s`.

    Margins are also given as a fraction of the mean footpad load |F_p,z| / n (``fraction``),
    which makes slide and lift comparable; the binding limit is the smaller fraction.
    ``max_difference_N`` is the largest |R_MuJoCo - R_MISTRAL| (vector norm per footpad).
    """
    rows = check.time_s >= start_s
    if not rows.any():
        raise InputError(f"{PATH}.start_s", f"{start_s} s is after the last recorded row "
                         f"({float(check.time_s[-1]):.4g} s)")
    times = check.time_s[rows]
    weight_z = abs(float(np.asarray(weight_N)[2]))
    scale = weight_z / len(footpads)

    def worst(values: np.ndarray) -> dict:
        row, pad = np.unravel_index(int(np.argmin(values)), values.shape)
        return {"value": float(values[row, pad]), "fraction": float(values[row, pad]) / scale,
                "footpad": footpads[pad], "time_s": float(times[row])}

    slide = worst(check.slide_margin_N[rows])
    lift = worst(check.lift_margin_N[rows])
    limit, binding = min((("slide", slide), ("lift", lift)), key=lambda x: x[1]["fraction"])
    violated = check.violated[rows]
    difference = np.linalg.norm(check.reaction_error_N[rows], axis=-1)
    row, pad = np.unravel_index(int(np.argmax(difference)), difference.shape)
    peak = int(np.argmax(check.utilisation[rows]))
    at_peak = np.flatnonzero(rows)[peak]
    return {
        "footpads": footpads,
        "checked_from_s": float(start_s),
        "rows": int(rows.sum()),
        "weight_N": np.asarray(weight_N, float).tolist(),
        "min_slide_margin_N": slide,
        "min_lift_margin_N": lift,
        "binding": {"limit": limit, **binding},
        "violations": {
            "rows": int(violated.any(-1).sum()),
            "intervals_s": _intervals(times, violated.any(-1)),
            "per_footpad": {p: {"slide": int((check.slide_margin_N[rows][:, n] < 0).sum()),
                                "lift": int((check.lift_margin_N[rows][:, n] <= 0).sum())}
                            for n, p in enumerate(footpads)},
        },
        "max_difference_N": {"value": float(difference[row, pad]), "footpad": footpads[pad],
                             "time_s": float(times[row]),
                             "fraction_of_weight": float(difference[row, pad]) / weight_z},
        "max_vertical_difference_rel": float(check.vertical_error_rel[rows].max()),
        "final_reactions_N": {"mujoco": (check.predicted_reactions_N[-1]
                                         + check.reaction_error_N[-1]).tolist(),
                              "mistral": check.predicted_reactions_N[-1].tolist()},
        "peak_tool_force": {
            "time_s": float(check.time_s[at_peak]),
            "force_N": float(check.tool_force_magnitude_N[at_peak]),
            "fs_max_N": float(check.fs_max_N[at_peak]),
            "utilisation": float(check.utilisation[at_peak]),
            "mistral_limit": LIMIT_NAMES[int(check.fs_max_limit[at_peak])],
            "mistral_footpad": footpads[int(check.fs_max_footpad[at_peak])],
        },
    }


def plot(check: ContactCheck, footpads: list[str], png_path: str | Path,
         start_s: float = 0.0) -> Path:
    """``lander_check.png``: normal and tangential footpad loads (MuJoCo solid, MISTRAL dashed),
    slide and lift margins with the violated rows shaded, tool force against F_s,max."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = check.time_s
    measured = check.predicted_reactions_N + check.reaction_error_N
    figure, axes = plt.subplots(4, 1, sharex=True, figsize=(7.5, 10))
    panels = [
        (axes[0], measured[..., 2], check.predicted_reactions_N[..., 2], "normal load R_z [N]"),
        (axes[1], np.hypot(measured[..., 0], measured[..., 1]),
         np.hypot(check.predicted_reactions_N[..., 0], check.predicted_reactions_N[..., 1]),
         "tangential load |R_xy| [N]"),
    ]
    for axis, mujoco_values, mistral_values, label in panels:
        for n, pad in enumerate(footpads):
            line, = axis.plot(t, mujoco_values[:, n], label=f"{pad} MuJoCo")
            axis.plot(t, mistral_values[:, n], "--", color=line.get_color(),
                      label=f"{pad} MISTRAL")
        axis.set_ylabel(label)
    axes[0].legend(fontsize="x-small", ncol=2)
    for n, pad in enumerate(footpads):
        line, = axes[2].plot(t, check.slide_margin_N[:, n], label=f"{pad} slide")
        axes[2].plot(t, check.lift_margin_N[:, n], ":", color=line.get_color(),
                     label=f"{pad} lift")
    axes[2].axhline(0.0, color="k", lw=0.8)
    axes[2].set_ylabel("margin (MuJoCo) [N]")
    axes[2].legend(fontsize="x-small", ncol=2)
    bad = check.violated.any(-1) & (t >= start_s)
    for a, b in _intervals(t, bad):
        for axis in axes[:3]:
            axis.axvspan(a, b, color="red", alpha=0.15, lw=0)
    utilisation = np.minimum(check.utilisation, 10.0)
    positive = utilisation > 0
    axes[3].plot(t, np.where(positive, utilisation, np.nan), ".-", ms=2)
    axes[3].axhline(1.0, color="r", lw=0.8)
    if positive.any():  # millinewton tools against newton limits: a log axis shows both
        axes[3].set_yscale("log")
    axes[3].set_ylabel("|F_tool| / F_s,max (MISTRAL)")
    axes[3].set_xlabel("simulated time [s]")
    if start_s > 0:
        for axis in axes:
            axis.axvline(start_s, color="grey", lw=0.8, ls=":")
    axes[0].set_title("footpad reactions: MuJoCo contacts vs MISTRAL (eq. 2.10-2.15)")
    figure.tight_layout()
    png_path = Path(png_path)
    figure.savefig(png_path, dpi=100)
    plt.close(figure)
    return png_path
