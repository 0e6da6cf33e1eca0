"""MISTRAL design envelopes: vectorised sweeps, CSV/JSON data, PNG plots (figs 2.17, 2.21–2.23)."""

from __future__ import annotations

import csv
import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.mistral import LIMIT_NAMES, analyse, footpad_positions_m
from twin.mistral_config import SWEEPABLE_KEYS, Axis, MistralScenario, spot_grid, to_inputs


@dataclass(frozen=True)
class Envelope:
    """Max-F_s lines and their lowest line (the design envelope, DE, of §2.1.3).

    Attributes:
        x_key, x_values: swept x parameter and its values, (nx,).
        line_keys: parameters that give one line per combination.
        line_values: their values per line, (n_lines, len(line_keys)).
        lines_fs_N: F_s,max per line (worst over worst_over axes and workspace), (n_lines, nx).
        envelope_fs_N: lowest line, (nx,).
        envelope_limit: binding limit name per x, (nx,).
        envelope_footpad: binding footpad (1-based) per x, (nx,).
        envelope_line: index of the lowest line per x, (nx,).
    """

    x_key: str
    x_values: np.ndarray
    line_keys: list[str]
    line_values: np.ndarray
    lines_fs_N: np.ndarray
    envelope_fs_N: np.ndarray
    envelope_limit: np.ndarray
    envelope_footpad: np.ndarray
    envelope_line: np.ndarray


def _values(axis: Axis) -> np.ndarray:
    return np.linspace(axis.start, axis.stop, axis.num)


def compute_envelope(scenario: MistralScenario) -> Envelope:
    """Evaluate the scenario's sweep on its full grid in one vectorised call.

    Grid dimensions: (x, *lines, *worst_over, spot); the minimum over worst_over and spot gives a
    line, the minimum over lines the envelope.
    """
    sweep = scenario.sweep
    axes = [sweep.x, *sweep.lines, *sweep.worst_over]
    ndim = len(axes) + 1
    arrays = {}
    for dim, axis in enumerate(axes):
        shape = [1] * ndim
        shape[dim] = axis.num
        arrays[SWEEPABLE_KEYS[axis.key]] = _values(axis).reshape(shape)
    spot_x, spot_y = spot_grid(scenario)
    if sweep.workspace is not None:
        arrays["spot_x_m"] = spot_x.reshape([1] * (ndim - 1) + [-1])
        arrays["spot_y_m"] = spot_y.reshape([1] * (ndim - 1) + [-1])
    result = analyse(to_inputs(scenario).replace(**arrays))
    shape = (sweep.x.num, *(a.num for a in sweep.lines), -1)
    fs = np.broadcast_to(result.fs_max_N, result.fs_max_N.shape).reshape(shape)
    limit = np.broadcast_to(result.limit, result.fs_max_N.shape).reshape(shape)
    footpad = np.broadcast_to(result.footpad, result.fs_max_N.shape).reshape(shape)
    worst = fs.argmin(axis=-1)
    lines = np.take_along_axis(fs, worst[..., None], -1)[..., 0].reshape(sweep.x.num, -1).T
    lim = np.take_along_axis(limit, worst[..., None], -1)[..., 0].reshape(sweep.x.num, -1).T
    pad = np.take_along_axis(footpad, worst[..., None], -1)[..., 0].reshape(sweep.x.num, -1).T
    lowest = lines.argmin(axis=0)
    columns = np.arange(sweep.x.num)
    combos = list(itertools.product(*(_values(a) for a in sweep.lines)))
    return Envelope(
        x_key=sweep.x.key,
        x_values=_values(sweep.x),
        line_keys=[a.key for a in sweep.lines],
        line_values=np.array(combos, float).reshape(len(combos), len(sweep.lines)),
        lines_fs_N=lines,
        envelope_fs_N=lines[lowest, columns],
        envelope_limit=np.array([LIMIT_NAMES[i] for i in lim[lowest, columns]]),
        envelope_footpad=pad[lowest, columns] + 1,
        envelope_line=lowest,
    )


def point_force_N(scenario: MistralScenario, index: int) -> float:
    """Total force magnitude of data point `index` (F_s,n = F_s,o / sin β for normal forces)."""
    point = scenario.sweep.points[index]
    if point.force_N is not None:
        return point.force_N
    return point.normal_force_N / np.sin(np.deg2rad(scenario.sampling.beta_deg))


def nearest_line(envelope: Envelope, on_line: dict[str, float]) -> int:
    """Index of the line whose parameter values are nearest `on_line` (keys of sweep.lines)."""
    columns = [envelope.line_keys.index(k) for k in on_line]
    wanted = np.array(list(on_line.values()))
    return int(np.abs(envelope.line_values[:, columns] - wanted).sum(axis=1).argmin())


def envelope_at(envelope: Envelope, x, on_line: dict[str, float] | None = None) -> float:
    """F_s,max at x (linear interpolation) on the envelope, or on the line nearest `on_line`."""
    curve = envelope.envelope_fs_N
    if on_line:
        curve = envelope.lines_fs_N[nearest_line(envelope, on_line)]
    order = np.argsort(envelope.x_values)
    return float(np.interp(x, envelope.x_values[order], curve[order]))


def point_checks(scenario: MistralScenario, envelope: Envelope) -> list[dict]:
    """Each data point's force against the envelope (or its `on_line` line) at its x."""
    checks = []
    for i, point in enumerate(scenario.sweep.points):
        force = float(point_force_N(scenario, i))
        limit = envelope_at(envelope, point.x, point.on_line)
        checks.append(
            {
                "name": point.name,
                "x": point.x,
                "force_N": force,
                "compared_with": point.on_line or "envelope",
                "fs_max_N": limit,
                "inside": force <= limit,
            }
        )
    return checks


def _line_label(keys: list[str], values: np.ndarray, scenario: MistralScenario) -> str:
    labels = {a.key: a.label or a.key for a in scenario.sweep.lines}
    return ", ".join(f"{labels[k]} = {v:.3g}" for k, v in zip(keys, values))


def write_envelope(scenario: MistralScenario, envelope: Envelope, out_dir: Path) -> list[Path]:
    """Write <name>_envelope.csv (a column per line), <name>_envelope.json and <name>_envelope.png."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = f"{scenario.name}_envelope"
    labels = [_line_label(envelope.line_keys, v, scenario) for v in envelope.line_values]
    csv_path = out_dir / f"{stem}.csv"
    with csv_path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([envelope.x_key, "envelope_fs_max_N", "limit", "footpad"] + labels)
        for j, x in enumerate(envelope.x_values):
            writer.writerow(
                [
                    f"{x:.6g}",
                    f"{envelope.envelope_fs_N[j]:.6g}",
                    envelope.envelope_limit[j],
                    int(envelope.envelope_footpad[j]),
                ]
                + [f"{f:.6g}" for f in envelope.lines_fs_N[:, j]]
            )
    points = point_checks(scenario, envelope)
    json_path = out_dir / f"{stem}.json"
    json_path.write_text(
        json.dumps(
            {
                "x_key": envelope.x_key,
                "x": envelope.x_values.tolist(),
                "envelope_fs_max_N": envelope.envelope_fs_N.tolist(),
                "envelope_limit": envelope.envelope_limit.tolist(),
                "envelope_footpad": envelope.envelope_footpad.tolist(),
                "lines": [
                    {
                        "label": lab,
                        "values": dict(zip(envelope.line_keys, v.tolist())),
                        "fs_max_N": f.tolist(),
                    }
                    for lab, v, f in zip(labels, envelope.line_values, envelope.lines_fs_N)
                ],
                "points": points,
            },
            indent=1,
        )
    )
    png_path = out_dir / f"{stem}.png"
    plot_envelope(scenario, envelope, png_path)
    return [csv_path, json_path, png_path]


def plot_envelope(scenario: MistralScenario, envelope: Envelope, path: Path) -> None:
    """Max-F_s lines, shaded envelope (lowest line) and data points, as in fig. 2.17 / 2.21."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sweep = scenario.sweep
    x = np.abs(envelope.x_values) if sweep.abs_x else envelope.x_values
    fig, ax = plt.subplots(figsize=(7.0, 4.5), dpi=120)
    many = len(envelope.lines_fs_N) > 12
    for values, fs in zip(envelope.line_values, envelope.lines_fs_N):
        label = None if many else _line_label(envelope.line_keys, values, scenario) or "max-F_s"
        ax.plot(x, fs, lw=0.8 if many else 1.4, color="0.6" if many else None, label=label)
    ax.fill_between(
        x,
        0.0,
        envelope.envelope_fs_N,
        color="lightblue",
        alpha=0.7,
        label="design envelope (lowest max-F_s line)",
    )
    for i, point in enumerate(sweep.points):
        px = abs(point.x) if sweep.abs_x else point.x
        (marker,) = ax.plot(px, point_force_N(scenario, i), "o", ms=7, label=point.name)
        if point.on_line:  # the line the point is compared with, as in fig. 2.23
            line = nearest_line(envelope, point.on_line)
            label = _line_label(envelope.line_keys, envelope.line_values[line], scenario)
            ax.plot(x, envelope.lines_fs_N[line], lw=1.6, color=marker.get_color(), label=label)
    ax.set_xlabel(("|%s|" if sweep.abs_x else "%s") % (sweep.x.label or sweep.x.key))
    ax.set_ylabel("maximum sampling force F_s,max [N]")
    ax.set_title(scenario.name)
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_footpad_layout(path: Path, body_side_m=1.0, leg_projection_m=0.5, footpad_diameter_m=0.3):
    """Top view of the assumed footpad numbering for 3 and 4 legs (LRF, X to the sampling spot)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(8.0, 4.0), dpi=120)
    for ax, legs in zip(axes, (3, 4)):
        pads = footpad_positions_m(legs, body_side_m, leg_projection_m, footpad_diameter_m)
        ring = np.vstack([pads, pads[:1]])
        ax.plot(ring[:, 0], ring[:, 1], "k--", lw=0.8)
        for n, (px, py, _) in enumerate(pads, start=1):
            ax.plot([0, px], [0, py], "k-", lw=1.5)
            ax.plot(px, py, "o", ms=12, color="tab:orange")
            ax.annotate(str(n), (px, py), ha="center", va="center", fontsize=9)
        ax.annotate("", xy=(2.0, 0.0), xytext=(0.0, 0.0), arrowprops={"arrowstyle": "->"})
        ax.plot(2.0, 0.0, "x", color="tab:red")
        ax.text(2.0, 0.12, "spot P", ha="center", color="tab:red")
        ax.set_title(f"{legs} legs (LRF top view)")
        ax.set_xlabel("X [m]")
        ax.set_ylabel("Y [m]")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
