"""Render the last frame of a twin run (MuJoCo bodies + DEM particles coloured by speed) to PNG.

Usage: python docs/make_picture.py RUN_DIR OUT.png [--focus-site rasp_focus_site]
Makes the README picture from the main job's run directory (offscreen, MUJOCO_GL=egl).
"""

import argparse
import json
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import matplotlib
import mujoco
import numpy as np
from PIL import Image


def render(run_dir: Path, out_png: Path, focus_site: str, distance_m: float) -> None:
    resolved = json.loads((run_dir / "resolved.json").read_text())
    model = mujoco.MjModel.from_xml_path(resolved["twin"]["model"]["file"])
    data = mujoco.MjData(model)
    series = np.load(run_dir / "timeseries.npz")
    data.qpos[:] = series["joint_qpos"][-1]
    mujoco.mj_forward(model, data)
    particles = np.load(run_dir / "particles.npz")
    position_m = particles["position_m"][-1]
    speed_mps = np.linalg.norm(particles["velocity_mps"][-1], axis=1)
    colours = matplotlib.colormaps["viridis"](speed_mps / max(speed_mps.max(), 1e-12))

    renderer = mujoco.Renderer(model, 480, 640)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = data.site(focus_site).xpos
    camera.distance, camera.azimuth, camera.elevation = distance_m, 120.0, -30.0
    renderer.update_scene(data, camera)
    scene = renderer.scene
    for x, r, rgba in zip(position_m, particles["radius_m"], colours):
        if scene.ngeom >= scene.maxgeom:
            break
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE,
                            np.array([r, r, r]), x, np.eye(3).ravel(), rgba.astype(np.float32))
        scene.ngeom += 1
    Image.fromarray(renderer.render()).save(out_png)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("out_png", type=Path)
    parser.add_argument("--focus-site", default="rasp_focus_site")
    parser.add_argument("--distance-m", type=float, default=0.12)
    args = parser.parse_args()
    render(args.run_dir, args.out_png, args.focus_site, args.distance_m)


if __name__ == "__main__":
    main()
