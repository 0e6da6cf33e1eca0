"""Coupling overhead of a Dual-Rasp twin step: all outside ``Simulation.step``, as % of a step.

A 20,000-particle lattice bed (1 mm spheres, table 4.31 materials) under two counter-rotating
Dual-Rasp cutters (tables 4.3, 4.30; 2000 RPM, plunging 2 mm/s) on a plunge carriage; particles
the cutters would overlap at the start are removed. The MuJoCo model here is a minimal rig (the
benchmark measures the coupling, not the arm). Run briefly:

    /work/venv/bin/python benchmarks/bench_coupling.py --steps 10 --particles 20000
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from dem import geometry
from dem.schema import load
from dem.simulation import Simulation
from twin.coupling import Coupler, CouplingConfig, ServoDrive
from twin.motions import MotionPlan, Phase

RADIUS_M = 0.0005
CUTTER_OFFSET_M = 0.0075  # half the axis distance: 13 mm tip diameter + 2 mm gap (table 4.30)
CUTTER_Z_M = 0.0135  # axes 6.5 mm above a 10 mm bed top minus 3 mm of tooth engagement

RIG_XML = f"""
<mujoco>
  <compiler angle="radian"/>
  <option integrator="implicitfast" timestep="1e-4"/>
  <worldbody>
    <body name="carriage_link" pos="0 0 0">
      <joint name="plunge_joint" type="slide" axis="0 0 -1"/>
      <geom name="carriage" type="box" pos="0 0 0.04" size="0.02 0.02 0.005" mass="0.2"/>
      <body name="cutter_left_link" pos="{-CUTTER_OFFSET_M} -0.015 {CUTTER_Z_M}"
            quat="0.70710678 -0.70710678 0 0">
        <joint name="cutter_left_joint" axis="0 0 1"/>
        <geom name="cutter_left" type="cylinder" pos="0 0 0.015" size="0.0035 0.015" mass="0.01"/>
      </body>
      <body name="cutter_right_link" pos="{CUTTER_OFFSET_M} -0.015 {CUTTER_Z_M}"
            quat="0.70710678 -0.70710678 0 0">
        <joint name="cutter_right_joint" axis="0 0 1"/>
        <geom name="cutter_right" type="cylinder" pos="0 0 0.015" size="0.0035 0.015" mass="0.01"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="plunge" joint="plunge_joint" kp="1"/>
    <position name="cutter_left" joint="cutter_left_joint" kp="1"/>
    <position name="cutter_right" joint="cutter_right_joint" kp="1"/>
  </actuator>
</mujoco>
"""

PHASES = [
    {"type": "spin", "name": "spin", "joint": "cutter_left", "counter_joint": "cutter_right",
     "speed_rpm": 2000, "duration_s": 6.0, "ramp_s": 0.0, "start_s": 0.0},
    {"type": "translate", "name": "plunge", "joint": "plunge", "distance_m": 0.010,
     "speed_mps": 0.002, "ramp_s": 0.0, "start_s": 0.0},
]


def lattice_bed(n_particles: int) -> np.ndarray:
    """`n_particles` simple-cubic lattice centres (10 layers) nearest the cutters, without those
    the cutters' core or teeth (at their start angle) would overlap: the turning teeth then cut
    into the lattice from the first sub-steps."""
    spacing = 2 * RADIUS_M * 1.0005
    layers = 10
    side = int(np.ceil(np.sqrt(1.5 * n_particles / layers)))
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side), np.arange(layers),
                                indexing="ij"), axis=-1).reshape(-1, 3)
    position = (grid - [(side - 1) / 2, (side - 1) / 2, 0]) * spacing
    margin = 1.02 * RADIUS_M
    keep = np.ones(len(position), dtype=bool)
    for x in (-CUTTER_OFFSET_M, CUTTER_OFFSET_M):
        # Cross-section coordinates of the cutter frame (its y is world -z, tooth 0 along x).
        u, v = position[:, 0] - x, CUTTER_Z_M - position[:, 2]
        rho, theta = np.hypot(u, v), np.arctan2(v, u)
        off = (theta + np.pi / 6) % (np.pi / 3) - np.pi / 6  # angle to the nearest tooth
        in_tooth = ((rho * np.cos(off) < 0.0065 + margin)
                    & (rho * np.abs(np.sin(off)) < 0.0005 + margin))
        keep &= (rho > 0.0035 + margin) & ~in_tooth
    position = position[keep]
    nearest = np.argsort(np.abs(position[:, 0]) + np.abs(position[:, 1]), kind="stable")
    return position[np.sort(nearest[:n_particles])]


def dem_block(particle_file: str) -> dict:
    return {
        "gravity_mps2": [0.0, 0.0, -0.113], "dt_s": 2e-6,
        "materials": {
            "ysz": {"youngs_modulus_Pa": 1e8, "poisson_ratio": 0.35, "density_kgm3": 3000},
            "al6061": {"youngs_modulus_Pa": 6.89e10, "poisson_ratio": 0.33, "density_kgm3": 2700}},
        "pairs": [
            {"materials": ["ysz", "ysz"], "restitution": 0.5, "static_friction": 0.5,
             "rolling_friction": 0.005},
            {"materials": ["ysz", "al6061"], "restitution": 0.6424, "static_friction": 0.154,
             "rolling_friction": 0.005}],
        "particles": {"file": particle_file},
        "walls": [{"type": "plane", "point_m": [0, 0, -RADIUS_M], "normal": [0, 0, 1],
                   "material": "al6061", "name": "floor"}],
    }


class TimedSim:
    """Wraps a Simulation and accumulates the wall time spent inside ``step``."""

    def __init__(self, sim):
        self.sim, self.step_s = sim, 0.0

    def __getattr__(self, name):
        return getattr(self.sim, name)

    def step(self, n_steps=1):
        started = time.perf_counter()
        self.sim.step(n_steps)
        self.step_s += time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=20000)
    parser.add_argument("--steps", type=int, default=10, help="MuJoCo steps to time")
    args = parser.parse_args()
    position = lattice_bed(args.particles)
    with tempfile.TemporaryDirectory() as tmp:
        file = Path(tmp) / "bed.npz"
        np.savez(file, position_m=position, radius_m=np.full(len(position), RADIUS_M),
                 material=np.array(["ysz"]))
        sim = Simulation.from_dict(dem_block(str(file)))
    cutter = geometry.dual_rasp_cutter()
    for name in ("cutter_left", "cutter_right"):
        sim.add_mesh(name, cutter.vertices, cutter.faces, "al6061")
    model = mujoco.MjModel.from_xml_string(RIG_XML)
    data = mujoco.MjData(model)
    cfg = load(CouplingConfig, {"bodies": [{"mesh": n, "body": f"{n}_link"}
                                           for n in ("cutter_left", "cutter_right")]})
    plan = MotionPlan(model, load(list[Phase], PHASES, "phases"))
    timed = TimedSim(sim)
    coupler = Coupler(model, data, cfg, ServoDrive(model, data, plan, cfg), timed)
    coupler.step()  # compile the kernels outside the timing
    timed.step_s = 0.0
    started = time.perf_counter()
    for _ in range(args.steps):
        coupler.step()
    total = time.perf_counter() - started
    overhead = total - timed.step_s
    force = np.linalg.norm(coupler.wrench[:, :3], axis=1)
    print(f"particles {sim.n_particles}, DEM dt {sim.dt_s:.3g} s, {coupler.substeps} sub-steps "
          f"per MuJoCo step of {model.opt.timestep:.3g} s, {args.steps} steps timed")
    print(f"step {1e3 * total / args.steps:.3f} ms: DEM {1e3 * timed.step_s / args.steps:.3f} ms, "
          f"coupling overhead {1e6 * overhead / args.steps:.1f} us = "
          f"{100 * overhead / total:.3f} %")
    speed = float(np.linalg.norm(sim.state.velocity_mps, axis=1).max())
    print(f"cutter forces at the last step: {force.round(6).tolist()} N; fastest particle "
          f"{speed:.3g} m/s")


if __name__ == "__main__":
    main()
