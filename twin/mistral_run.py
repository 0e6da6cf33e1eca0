"""Entry point behind ``twin mistral SCENARIO.yaml [--set k=v ...] [--json]``."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np

from dem.schema import apply_override
from twin.mistral import LIMIT_NAMES, analyse, fs_max_closed_form
from twin.mistral_config import load_scenario, to_inputs
from twin.mistral_envelope import compute_envelope, point_checks, write_envelope


def run_mistral(
    raw_scenario: dict, overrides: list[str], out_dir: Path | None, as_json: bool
) -> dict:
    """Analyse the scenario's design point and, if it has a sweep and out_dir, write its envelope.

    Args:
        raw_scenario: the YAML mapping (not modified).
        overrides: ``dotted.key=value`` strings applied before validation.
        out_dir: where envelope CSV/JSON/PNG go (None: no files).
        as_json: print the result as JSON instead of text.

    Returns:
        Dict with fs_max_N, limit ("slide" | "lift" | "none"), footpad (1-based), footpads_tied,
        violated_at_zero, reactions_N (n x 3 at F_s,max), reactions_zero_N, sampling_force_N
        (vector at F_s,max), weight_N and, with a sweep, envelope (points, files).

    Raises:
        InputError: bad scenario or override, naming the key.
    """
    raw = copy.deepcopy(raw_scenario)
    for assignment in overrides:
        apply_override(raw, assignment)
    scenario = load_scenario(raw)
    result = analyse(to_inputs(scenario))
    fs = float(result.fs_max_N)
    reactions = result.reactions_at(fs)
    margins = _pad_limit_forces(result, scenario, fs)
    tied = [n + 1 for n, f in enumerate(margins) if f <= fs * (1 + 1e-9) + 1e-12]
    report = {
        "name": scenario.name,
        "legs": scenario.lander.legs,
        "fs_max_N": fs,
        "limit": LIMIT_NAMES[int(result.limit)],
        "footpad": int(result.footpad) + 1,
        "footpads_tied": tied if result.limit else [],
        "violated_at_zero": bool(result.violated_at_zero),
        "reactions_N": reactions.tolist(),
        "reactions_zero_N": result.reactions_zero_N.tolist(),
        "sampling_force_N": (fs * result.sampling_force_N).tolist(),
        "weight_N": result.weight_N.tolist(),
        "footpads_m": result.pads_m.tolist(),
    }
    if scenario.sweep is not None:
        envelope = compute_envelope(scenario)
        report["envelope"] = {
            "x_key": envelope.x_key,
            "min_fs_max_N": float(envelope.envelope_fs_N.min()),
            "points": point_checks(scenario, envelope),
            "files": [str(p) for p in write_envelope(scenario, envelope, out_dir)]
            if out_dir
            else [],
        }
    print(json.dumps(report, indent=1) if as_json else _text(report))
    return report


def _pad_limit_forces(result, scenario, fs: float) -> list[float]:
    """Per-footpad F_s,max (closed form for one pad), to list ties such as pads 1 and 2."""
    m = scenario.margins
    out = []
    for n in range(result.pads_m.shape[-2]):
        f, *_ = fs_max_closed_form(
            result.reactions_zero_N[n : n + 1],
            result.reactions_per_N[n : n + 1],
            scenario.lander.footpad_mu,
            m.xy,
            m.z,
            m.kz_N,
            scenario.sampling.force_bounds_N[1],
        )
        out.append(float(f))
    return out


def _text(report: dict) -> str:
    lines = [f"{report['name']}: {report['legs']}-legged lander"]
    if report["limit"] == "none":
        lines.append(
            f"  F_s,max >= {report['fs_max_N']:.4g} N (no limit reached in the search bounds)"
        )
    else:
        pads = ", ".join(map(str, report["footpads_tied"]))
        lines.append(
            f"  F_s,max = {report['fs_max_N']:.4g} N, limit: {report['limit']} "
            f"(footpad{'s' if len(report['footpads_tied']) > 1 else ''} {pads})"
        )
    if report["violated_at_zero"]:
        lines.append("  WARNING: a limit is already exceeded without any sampling force")
    reactions = np.asarray(report["reactions_N"])
    reactions[np.abs(reactions) < 1e-12 * np.abs(reactions).max()] = 0.0  # round-off noise
    for n, r in enumerate(reactions, start=1):
        lines.append(f"  footpad {n}: R = [{r[0]:+.4g}, {r[1]:+.4g}, {r[2]:+.4g}] N at F_s,max")
    if "envelope" in report:
        env = report["envelope"]
        lines.append(f"  envelope over {env['x_key']}: lowest F_s,max {env['min_fs_max_N']:.4g} N")
        for p in env["points"]:
            where = "inside" if p["inside"] else "OUTSIDE"
            against = p["compared_with"]
            against = against if isinstance(against, str) else f"line {against}"
            lines.append(
                f"  point {p['name']}: {p['force_N']:.4g} N vs {against} "
                f"{p['fs_max_N']:.4g} N at {p['x']:g} -> {where}"
            )
        lines.extend(f"  wrote {f}" for f in env["files"])
    return "\n".join(lines)
