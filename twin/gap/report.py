"""Write a diagnosis as report.md, diagnosis.json and gap.png in an output folder."""

from __future__ import annotations

import json
import math
from pathlib import Path


def _fmt(value, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return f"{value:.{digits}g}"
    return str(value)


def _where_rows(rows: list[dict], limit: int = 15) -> list[str]:
    lines = ["| record | observable | phase | region | z | record value | twin value | detail |",
             "|---|---|---|---|---:|---:|---:|---|"]
    for r in rows[:limit]:
        if r["kind"] == "scalar":
            rec, twin = _fmt(r["record_value"]), _fmt(r["twin_value"])
            detail = f"σ = {_fmt(r['sigma'], 3)} (twin {_fmt(r['twin_sigma'], 3)})"
        elif r["kind"] == "tracks":
            rec = _fmt(r["speed_ratio_record_median"])
            twin = _fmt(r["speed_ratio_twin_median"])
            detail = (f"median speed ratio; W1 = {_fmt(r['speed_ratio_wasserstein'], 3)} ± "
                      f"{_fmt(r['speed_ratio_wasserstein_bootstrap_sd'], 2)} (bootstrap); final "
                      f"elevation W1 = {_fmt(r['elevation_end_wasserstein_deg'], 3)} ± "
                      f"{_fmt(r['elevation_end_bootstrap_sd_deg'], 2)} deg, azimuth "
                      f"{_fmt(r['azimuth_end_wasserstein_deg'], 3)} ± "
                      f"{_fmt(r['azimuth_end_bootstrap_sd_deg'], 2)} deg")
        else:
            rec, twin = _fmt(r["peak_hz_record"]), _fmt(r["peak_hz_twin"])
            detail = f"peak Hz, Whittle over {r['bins']} bins"
        lines.append(f"| {r['record']} | {r['observable']} | {r['phase']} | {r['region']} | "
                     f"{_fmt(r['z'], 3)} | {rec} | {twin} | {detail} |")
    if len(rows) > limit:
        lines.append(f"| ... | {len(rows) - limit} more in diagnosis.json | | | | | | |")
    return lines


def markdown(result: dict) -> str:
    """The report as markdown."""
    out = ["# Sim-to-real gap diagnosis", "",
           f"Training records: {', '.join(result['records'])}  ",
           f"Held-out records: {', '.join(result['holdout_records']) or 'none'}", "",
           f"**Verdict: {result['verdict']}.**", "",
           f"Criterion: {result['criterion']}. {result['seed_scatter']}.", "",
           "## 1. Where (nominal twin against the records)", "",
           f"Total deviance {_fmt(result['nominal']['deviance'])} against "
           f"{_fmt(result['nominal']['null_mean'])} expected from noise alone "
           f"({result['nominal']['n_points']} data points).", ""]
    out += _where_rows(result["where"])
    out += ["", "## 2. Which effect", ""]
    if result["effect"] == "none":
        out.append("No significant gap: no effect is fitted.")
    elif result["effect"] == "not fitted":
        out.append("No candidate effect was given (`--effects` with none): where the gap lies "
                   "only.")
    else:
        out += ["| effect | parameters (± 1σ) | ΔBIC | share of excess removed | residual |",
                "|---|---|---:|---:|---|"]
        for e in result["effects"]:
            params = ", ".join(f"{k} = {_fmt(v['value'])} ± {_fmt(v['sigma'], 2)} {v['unit']}"
                               for k, v in e["parameters"].items())
            residual = "significant" if e["residual_significant"] else "consistent"
            out.append(f"| {e['effect']} | {params} | {_fmt(e['delta_bic'], 4)} | "
                       f"{_fmt(e['share_removed'], 3)} | {residual} |")
        if result["untestable_effects"]:
            out.append(f"\nNo probe of these records responds to: "
                       f"{', '.join(result['untestable_effects'])} (not fitted).")
        if result["unavailable_effects"]:
            out.append(f"\nNot available in this twin: {', '.join(result['unavailable_effects'])}.")
        out += _failed_lines(result)
        if result["effect"] == "unexplained":
            out += ["", "No library effect removes the gap. Residual after the best candidate:",
                    ""]
        else:
            out += ["", f"Residual after {result['effect']}:", ""]
        out += _where_rows(result.get("residual") or [], limit=8)
    out += ["", "## 3. How far it shrinks (held-out records)", ""]
    held = result.get("heldout")
    if held and "could_not_evaluate" in held:
        out.append(f"Not measured: {held['could_not_evaluate']}.")
    elif not held:
        out.append("No held-out records were given (or there is no gap to shrink).")
    else:
        out.append(f"Deviance {_fmt(held['deviance_before'])} -> {_fmt(held['deviance_after'])}"
                   f" (noise-only mean {_fmt(held['null_mean'])}): gap reduction "
                   f"{_fmt(held['reduction'], 3)}.")
        out += ["", "| record | observable | phase | region | z before | z after | reduction |",
                "|---|---|---|---|---:|---:|---:|"]
        for r in held["observables"]:
            out.append(f"| {r['record']} | {r['observable']} | {r['phase']} | {r['region']} | "
                       f"{_fmt(r['z_before'], 3)} | {_fmt(r['z_after'], 3)} | "
                       f"{_fmt(r['reduction'], 3)} |")
    return "\n".join(out) + "\n"


def _failed_lines(result: dict) -> list[str]:
    """Effects that could not be evaluated, and every effect's failed parameter points."""
    out = []
    for e in result.get("unevaluated_effects") or []:
        out.append(f"\n**{e['effect']}: {e['reason']}** (not fitted, never accepted).")
    rows = [(e["effect"], point) for e in [*result["effects"],
                                           *(result.get("unevaluated_effects") or [])]
            for point in e.get("failed_points") or []]
    notes = [f"{e['effect']}: {e['note']}" for e in result["effects"] if e.get("note")]
    if rows:
        out += ["", "Failed twin evaluations (deviance +inf; the fit uses the other points):", "",
                "| effect | parameters | record | scenario | seed | error |",
                "|---|---|---|---|---:|---|"]
        for name, point in rows:
            params = ", ".join(f"{k} = {_fmt(v)}" for k, v in point["parameters"].items())
            out.append(f"| {name} | {params} | {point['record']} | {point['scenario']} | "
                       f"{point['seed']} | {point['error']} |")
    if notes:
        out += [""] + [f"Fit note, {n}." for n in notes]
    return out


def plot(result: dict, file: Path) -> None:
    """Bar chart of the nominal z per observable, and after the chosen effect."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["where"][:20]
    after = {_row_key(r): r["z"] for r in result.get("residual") or []}
    labels = [f"{r['record']}\n" + " ".join(v for v in (r["observable"], r["phase"], r["region"])
                                           if v != "-") for r in rows]
    fig, ax = plt.subplots(figsize=(9, 0.35 * len(rows) + 1.5))
    y = range(len(rows))
    ax.barh([v + 0.2 for v in y], [r["z"] for r in rows], height=0.4, label="nominal twin")
    if after:
        best = (result.get("fit") or result.get("best_partial") or {}).get("effect", "")
        label = f"with {best}" if result["effect"] != "unexplained" else \
            f"with the best candidate, {best} (not accepted)"
        ax.barh([v - 0.2 for v in y], [after.get(_row_key(r), 0.0) for r in rows], height=0.4,
                label=label)
    ax.set_yticks(list(y), labels, fontsize=6)
    ax.invert_yaxis()
    ax.set_xlabel("normal-equivalent z of the discrepancy (capped at 40)")
    ax.set_title(result["verdict"])
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)


def _row_key(row: dict) -> tuple:
    return row["record"], row["observable"], row["phase"], row["region"]


def write(result: dict, out: Path) -> Path:
    """Write report.md, diagnosis.json and gap.png into `out`; returns the markdown path."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "diagnosis.json").write_text(json.dumps(result, indent=1, default=float))
    md = out / "report.md"
    md.write_text(markdown(result))
    plot(result, out / "gap.png")
    return md
