"""Blind check of the diagnosis on synthetic records whose effect is withheld.

Each trial draws a hidden truth in turn from: no effect, each library effect at a parameter
drawn from its prior (log-uniform where the prior is), and an effect outside the library (a
constant horizontal force of 0.3-1 m/s² per unit mass on flying grains, written as a tilted
gravity in the DEM: drag cannot produce it, it acts across the velocity), and two effects at
once (gas drag and cohesion). The twin runs with
that truth to write a campaign of record folders, measurement noise is added, and the diagnosis
runs blind with the nominal twin on the training records, then on the held-out ones. The truth
is computed with twice finer time steps than the diagnosis uses, so the fit does not meet its
own discretisation in the data.

The campaign (records/scenarios/gap_probe_ysz_dem.yaml for the grain, scoop_sample_chain_1g for
the arm), noise one-sigma in brackets:

* training: drops from 150/300/450 mm (table 4.29 heights) and pair impacts at 0.05 and 0.5 m/s
  (COR ± 0.005, the standard error of ~50 drops with the single-drop σ ≈ 0.035 of §4.3.1.5);
  a 0.1 m/s roll over 50 ms (± 10 µm); 16 tracks of 1 mm grains at 1.5-3 m/s over 40 ms
  sampled at 1 kHz (± 10 µm); scoop accelerometer at 1 g and 0.1 g (± 0.01 m/s², 100 Hz).
* held out: drops from 225 and 600 mm, pair impacts at 0.1 and 1 m/s, a 0.15 m/s roll, 16 new
  tracks, the accelerometer at 0.01 g (a gravity the fit never saw).

The arm's nominal is the twin's own IBARM model (3.5 Hz, n = 1); a hidden arm effect is drawn at
least 20 % away from 3.5 Hz in natural frequency (closer, it is the nominal arm).
"""

from __future__ import annotations

import math
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
import yaml

from dem.schema import apply_override, load_yaml_file
from twin.gap import probes
from twin.gap.diagnose import Twin, diagnose
from twin.gap.effect_library import LIBRARY, PRIMARY, combined
from twin.gap.records import load_record
from twin.scenario import resolve_path

ROOT = Path(__file__).resolve().parents[2]
GRAIN_SCENARIO = ROOT / "records" / "scenarios" / "gap_probe_ysz_dem.yaml"
ARM_SCENARIO = "scoop_sample_chain_1g"
ARM_PHASES = {"deploy": [0.0, 2.2], "scooping": [2.2, 9.5], "ascend": [9.5, 14.003],
              "move_to_lander": [14.003, 18.506], "deposit": [18.506, 27.006]}
"""Phase windows of scoop_sample_chain_1g's motion plan (``MotionPlan.windows``, to 1 ms), s."""
OUTSIDE = "outside_library"
TWO = "gas_drag+cohesion"
COR_SIGMA = 0.005
ROLL_SIGMA_M = 1e-5
TRACK_SIGMA_M = 1e-5
SIGNAL_SIGMA_MPS2 = 0.01
SIGNAL_DT_S = 0.01
TRUTH_REFINEMENT = 2.0
"""The synthetic truth runs the probes with this many times finer time steps than the fit."""


def campaign(holdout: bool) -> list[dict]:
    """Record specifications of the training or the held-out half of a campaign."""
    heights = (0.225, 0.6) if holdout else (0.15, 0.30, 0.45)
    speeds = (0.1, 1.0) if holdout else (0.05, 0.5)
    obs = {f"cor_drop_{round(h * 1000)}mm": {"probe": "drop_restitution", "drop_height_m": h}
           for h in heights}
    obs.update({f"cor_pair_{s:g}mps".replace(".", "p"): {"probe": "pair_restitution",
                                                         "speed_mps": s} for s in speeds})
    roll = 0.15 if holdout else 0.1
    tag = "holdout" if holdout else "train"
    gravities = (0.01,) if holdout else (1.0, 0.1)
    specs = [
        {"name": f"impacts_{tag}", "scenario": GRAIN_SCENARIO, "observables": obs},
        {"name": f"rolling_{tag}", "scenario": GRAIN_SCENARIO, "observables": {
            "roll_distance": {"probe": "rolling_distance", "speed_mps": roll,
                              "duration_s": 0.05}}},
        {"name": f"tracks_{tag}", "scenario": GRAIN_SCENARIO, "tracks": 16},
    ]
    for g in gravities:
        specs.append({"name": f"arm_{g:g}g_{tag}".replace(".", "p"), "scenario": ARM_SCENARIO,
                      "conditions": {"twin.gravity_mps2": [0.0, 0.0, -9.81 * g]},
                      "signals": True})
    return specs


def draw_truth(kind: str, rng) -> tuple[dict, list[str]]:
    """Hidden parameters and the overrides that realise them."""
    if kind == "none":
        return {}, []
    if kind == OUTSIDE:
        accel = float(rng.uniform(0.3, 1.0) * rng.choice([-1.0, 1.0]))
        return {"lateral_acceleration_mps2": accel}, [f"dem.gravity_mps2=[0.0, {accel!r}, -9.81]"]
    effect = _effect(kind)
    values = {}
    for p in effect.parameters:
        while True:
            value = p.from_unit(float(rng.uniform()))
            if not (p.name == "natural_frequency_hz" and abs(value / 3.5 - 1) < 0.2):
                break
        values[p.name] = value
    return values, None


def _effect(kind: str):
    """The library effect, or two combined (``a+b``), that a hidden truth names."""
    names = kind.split("+")
    effect = LIBRARY[names[0]]
    for name in names[1:]:
        effect = combined(effect, LIBRARY[name])
    return effect


def _truth_raw(scenario, conditions: dict, kind: str, values: dict, overrides) -> dict:
    raw = load_yaml_file(resolve_path(scenario))
    for key, value in conditions.items():
        apply_override(raw, f"{key}={yaml.safe_dump(value, default_flow_style=True).strip()}")
    if overrides is None:
        overrides = _effect(kind).overrides(raw, values)
    for assignment in overrides:
        apply_override(raw, assignment)
    return raw


def write_record(folder: Path, spec: dict, raw: dict, rng) -> Path:
    """Run the truth `raw` for `spec`, add noise, write the record folder."""
    folder.mkdir(parents=True, exist_ok=True)
    doc = {"scenario": str(spec["scenario"]), "conditions": spec.get("conditions", {}),
           "provenance": "synthetic (twin.gap.selftest): twin with a hidden effect plus noise"}
    if "observables" in spec:
        doc["observables"] = {}
        for name, o in spec["observables"].items():
            args = {k: v for k, v in o.items() if k != "probe"}
            sigma = ROLL_SIGMA_M if o["probe"] == "rolling_distance" else COR_SIGMA
            value = getattr(probes, o["probe"])(raw, **args) + rng.normal(0.0, sigma)
            doc["observables"][name] = {**o, "value": float(value), "sigma": sigma}
    if spec.get("tracks"):
        n = spec["tracks"]
        speed = rng.uniform(1.5, 3.0, n)
        elev = np.radians(rng.uniform(20, 70, n))
        azim = rng.uniform(0, 2 * math.pi, n)
        v0 = np.stack([speed * np.cos(elev) * np.cos(azim), speed * np.cos(elev) * np.sin(azim),
                       speed * np.sin(elev)], axis=1)
        x0 = np.column_stack([rng.normal(0, 1e-3, n), rng.normal(0, 1e-3, n),
                              0.02 + rng.normal(0, 1e-3, n)])
        times = [np.arange(41) * 1e-3 for _ in range(n)]
        paths = probes.fly(raw, list(x0), list(v0), times, np.full(n, 1e-3))
        lines = ["track_id,t_s,x_m,y_m,z_m,diameter_m"]
        for k, (t, p) in enumerate(zip(times, paths)):
            noisy = p + rng.normal(0.0, TRACK_SIGMA_M, p.shape)
            lines += [f"t{k},{tt:.6f},{x:.8e},{y:.8e},{z:.8e},1e-3"
                      for tt, (x, y, z) in zip(t, noisy)]
        (folder / "tracks.csv").write_text("\n".join(lines) + "\n")
        doc["tracks"] = {"file": "tracks.csv", "position_sigma_m": TRACK_SIGMA_M}
    if spec.get("signals"):
        t = np.arange(0.0, ARM_PHASES["deposit"][1] + 1.0, SIGNAL_DT_S)
        channels = ["scoop_acc_x_mps2", "scoop_acc_z_mps2"]
        sig = probes.arm_signals(raw, ARM_PHASES, t, channels)
        lines = ["t_s," + ",".join(channels)]
        noisy = {c: sig[c] + rng.normal(0.0, SIGNAL_SIGMA_MPS2, t.size) for c in channels}
        lines += [f"{tt:.4f}," + ",".join(f"{noisy[c][i]:.6e}" for c in channels)
                  for i, tt in enumerate(t)]
        (folder / "signals.csv").write_text("\n".join(lines) + "\n")
        doc["signals"] = {"file": "signals.csv", "band_hz": [0.2, 30.0],
                          "noise_sigma": {c: SIGNAL_SIGMA_MPS2 for c in channels}}
        doc["phases"] = ARM_PHASES
    (folder / "record.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return folder


def kinds() -> list[str]:
    """The hidden truths cycled through: none, each available library effect, outside the
    library, two effects at once."""
    return ["none"] + [n for n, e in LIBRARY.items() if e.available] + [OUTSIDE, TWO]


def run_trial(kind: str, seed: int, workdir: Path) -> dict:
    """One blind trial: write the campaign with the hidden truth, diagnose, score."""
    rng = np.random.default_rng(seed)
    values, overrides = draw_truth(kind, rng)
    folders = {}
    with probes.refined(TRUTH_REFINEMENT):
        for holdout in (False, True):
            for spec in campaign(holdout):
                raw = _truth_raw(spec["scenario"], spec.get("conditions", {}), kind, values,
                                 overrides)
                folders.setdefault(holdout, []).append(
                    write_record(workdir / f"trial{seed}" / spec["name"], spec, raw, rng))
    train = [load_record(f) for f in folders[False]]
    held = [load_record(f) for f in folders[True]]
    result = diagnose(train, held, twin=Twin())
    expected = "unexplained" if kind == OUTSIDE else kind
    correct = set(result["effect"].split("+")) == set(expected.split("+"))
    out = {"hidden": kind, "hidden_parameters": values, "diagnosed": result["effect"],
           "correct": correct, "verdict": result["verdict"]}
    if correct and kind not in ("none", OUTSIDE):
        names = [PRIMARY[k] for k in kind.split("+")]
        fitted = {n: result["fit"]["parameters"][n] for n in names}
        out["fitted"] = {n: f["value"] for n, f in fitted.items()}
        out["fitted_sigma"] = {n: f["sigma"] for n, f in fitted.items()}
        out["parameter_error"] = max(abs(fitted[n]["value"] - values[n]) / values[n]
                                     for n in names)
        if all(fitted[n]["sigma"] for n in names):
            out["parameter_pull"] = [(fitted[n]["value"] - values[n]) / fitted[n]["sigma"]
                                     for n in names]
    held_out = result.get("heldout")
    out["heldout_gap_reduction"] = held_out["reduction"] if held_out else None
    return out


def selftest(trials: int = 7, seed: int = 0) -> dict:
    """Run `trials` blind trials (truths cycled, see :func:`kinds`); returns the figures."""
    cycle = kinds()
    rows = []
    with tempfile.TemporaryDirectory(prefix="gap_selftest_") as tmp:
        for i in range(trials):
            rows.append(run_trial(cycle[i % len(cycle)], seed * 100003 + i, Path(tmp)))
    library_rows = [r for r in rows if r["hidden"] in LIBRARY]
    two_rows = [r for r in rows if "+" in r["hidden"]]
    none_rows = [r for r in rows if r["hidden"] == "none"]
    outside_rows = [r for r in rows if r["hidden"] == OUTSIDE]
    errors = [r["parameter_error"] for r in library_rows if "parameter_error" in r]
    pulls = [p for r in library_rows for p in r.get("parameter_pull", [])]
    reductions = [r["heldout_gap_reduction"] for r in library_rows
                  if r["correct"] and r["heldout_gap_reduction"] is not None]
    confusion = Counter((r["hidden"], r["diagnosed"]) for r in rows)

    def share(items):
        return sum(r["correct"] for r in items) / len(items) if items else None

    return {
        "trials": len(rows),
        "effect_accuracy": share(library_rows),
        "none_accuracy": share(none_rows),
        "unexplained_accuracy": share(outside_rows),
        "two_effect_accuracy": share(two_rows),
        "median_parameter_error": float(np.median(errors)) if errors else None,
        "max_parameter_error": float(np.max(errors)) if errors else None,
        "two_effect_max_parameter_error": max(
            (r["parameter_error"] for r in two_rows if "parameter_error" in r), default=None),
        "rms_parameter_pull": float(np.sqrt(np.mean(np.square(pulls)))) if pulls else None,
        "median_heldout_gap_reduction": float(np.median(reductions)) if reductions else None,
        "min_heldout_gap_reduction": float(np.min(reductions)) if reductions else None,
        "confusion": [{"hidden": h, "diagnosed": d, "count": c}
                      for (h, d), c in sorted(confusion.items())],
        "unavailable_effects": [n for n, e in LIBRARY.items() if not e.available],
        "rows": rows,
    }
