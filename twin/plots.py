"""PNG plots of a DEM run's particle file: speeds and particle counts per status over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_particle_file(npz_path: str | Path, png_path: str | Path, title: str = "") -> Path:
    """Plot ``particles.npz`` (t_s[T], velocity_mps[T,N,3], status[T,N]) into `png_path`.

    Top: mean and maximum particle speed, m/s. Bottom: particles per status code
    (``dem.status.NAMES``), whose sum is the constant particle count (nothing vanishes).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dem.status import NAMES

    with np.load(npz_path) as data:
        t_ms = data["t_s"] * 1e3
        speed = np.linalg.norm(data["velocity_mps"], axis=2)
        status = data["status"] if "status" in data.files else None
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5.5))
    top.plot(t_ms, speed.mean(axis=1), label="mean")
    top.plot(t_ms, speed.max(axis=1), label="max")
    top.set_ylabel("particle speed [m/s]")
    top.legend()
    top.set_title(title or Path(npz_path).parent.name)
    if status is not None:
        for code, name in enumerate(NAMES):
            bottom.plot(t_ms, (status == code).sum(axis=1), label=name)
        bottom.legend()
    bottom.set_ylabel("particles")
    bottom.set_xlabel("simulated time [ms]")
    figure.tight_layout()
    png_path = Path(png_path)
    figure.savefig(png_path, dpi=110)
    plt.close(figure)
    return png_path


def plot_timeseries(npz_path: str | Path, png_path: str | Path, title: str = "") -> Path:
    """Plot a twin run's ``timeseries.npz``: tool force magnitudes, footpad normal loads and the
    mass in each carried volume over time (panels for the groups the file has)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with np.load(npz_path) as data:
        arrays = {k: data[k] for k in data.files}
    t = arrays["time_s"]
    groups = [
        ("tool force [N]", [(k.split(".")[1], np.linalg.norm(v, axis=1))
                            for k, v in arrays.items() if k.startswith("tool.") and
                            k.endswith(".force_N")]),
        ("footpad normal load [N]", [(k.split(".")[1], v[:, 2]) for k, v in arrays.items()
                                     if k.startswith("footpad.") and k.endswith(".force_N")]),
        ("mass in volume [g]", [(k.split(".")[1], v * 1e3) for k, v in arrays.items()
                                if k.startswith("volume.")]),
    ]
    groups = [g for g in groups if g[1]] or [("joint position", [
        (str(j), arrays["joint_qpos"][:, j]) for j in range(arrays["joint_qpos"].shape[1])])]
    figure, axes = plt.subplots(len(groups), 1, sharex=True, figsize=(7, 2.4 * len(groups)),
                                squeeze=False)
    for axis, (label, lines) in zip(axes[:, 0], groups):
        for name, values in lines:
            axis.plot(t, values, label=name)
        axis.set_ylabel(label)
        axis.legend(fontsize="small")
    axes[0, 0].set_title(title or Path(npz_path).parent.name)
    axes[-1, 0].set_xlabel("simulated time [s]")
    figure.tight_layout()
    png_path = Path(png_path)
    figure.savefig(png_path, dpi=110)
    plt.close(figure)
    return png_path
