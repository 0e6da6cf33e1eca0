"""Sim-to-real gap diagnosis: where the nominal twin disagrees, which effect explains it, and how
far the gap shrinks on held-out records.

1. Where: every observable of every training record against the nominal twin (scenario plus the
   record's conditions), as a deviance term (twin.gap.observables) with a normal-equivalent z.
   The gap is significant when the largest term's p-value is below ``ALPHA / (2 n_terms)``
   (Bonferroni) or the summed deviance's p-value below ``ALPHA / 2`` (family-wise α = 0.001);
   otherwise the verdict is "no significant gap".
2. Which effect: every library effect is fitted on the training records (deviance minimised over
   its prior: a grid, then bounded Brent in 1-D or bounded Nelder–Mead in 2-D) and ranked by the
   Bayesian information criterion ``BIC = D + k ln n`` (D: total deviance, k: parameters,
   n: data points; the nominal twin has k = 0). The best effect is accepted when its BIC beats
   the nominal one by more than 10 (very strong evidence, Kass & Raftery 1995) and its residual
   is no longer significant by the test of 1. If the best effect leaves a significant residual,
   the two best effects are fitted together; if that fails as well the verdict is
   "unexplained" with the residual shown. Fitted values carry a one-sigma uncertainty from the
   curvature of D (``σ² = 2 (∂²D)⁻¹``, D = -2 ln L). Where the records hold whole coupled
   study runs the effect acts on (twin.gap.coupled: each evaluation reruns the study over its
   seeds), the fit is coarse: :data:`COARSE_GRID` points (3 × 3 for two parameters) and one
   evaluation at the vertex of a quadratic model, whose curvature gives σ. A parameter point
   where a study run blows up (twin.gap.coupled.RunFailed) is a failed point, deviance +inf,
   listed with its seed and message; the quadratic is fitted to the finite points only (with
   too few, the best finite grid point is taken, without σ, and the fit says so), and an effect
   with no finite point is reported as could not be evaluated, never accepted. The nominal
   twin failing on a record is an error of the record's scenario (InputError naming scenario and
   seed). With no candidate effect given, the diagnosis stops after 1.
3. How far it shrinks: the deviance excess (above its noise-only mean) before and after the
   chosen effect, on held-out records not used in the fit: ``reduction = (E_before - E_after) /
   E_before`` with the excess ``E = max(D - D_null, 0)`` (1: down to the noise level), total and
   per observable.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

from dem.errors import InputError
from dem.schema import apply_override, load_yaml_file
from twin.gap import coupled, probes
from twin.gap.effect_library import LIBRARY, Effect, combined
from twin.gap.observables import Term, scalar_term, spectrum_terms, tracks_term
from twin.gap.records import Record

ALPHA = 0.001
BIC_MARGIN = 10.0
COLLECTION_SEEDS = 4
GRID_1D = 9
GRID_2D = (29, 5)
COARSE_GRID = 5
"""Grid points per parameter (3 for two or more) of a fit that runs whole coupled studies."""


def probe_kinds(record: Record) -> set[str]:
    """The probes a record's measurements need."""
    kinds = {o.probe for o in record.observables}
    if record.tracks is not None:
        kinds.add("tracks")
    if record.signals is not None:
        kinds.add("signals")
    return kinds


class Twin:
    """Predicts records with the nominal twin plus optional overrides (effects)."""

    def __init__(self):
        self._scenarios: dict[str, dict] = {}
        self._nominal: dict[str, list[Term]] = {}

    def raw(self, record: Record, overrides: list[str]) -> dict:
        """The record's scenario with its conditions, then `overrides`, applied."""
        key = str(record.scenario_path)
        if key not in self._scenarios:
            self._scenarios[key] = load_yaml_file(record.scenario_path)
        raw = copy.deepcopy(self._scenarios[key])
        for assignment in record.conditions:
            apply_override(raw, assignment)
        for assignment in overrides:
            apply_override(raw, assignment)
        return raw

    def terms(self, record: Record, effect: Effect | None = None,
              values: dict | None = None) -> list[Term]:
        """Deviance terms of `record` against the twin with `effect` at `values` (None: nominal).

        Probes the effect does not touch keep their nominal terms (see effect_library).
        """
        if record.name not in self._nominal:
            self._nominal[record.name] = self._evaluate(record, self.raw(record, []), None)
        nominal = self._nominal[record.name]
        if effect is None:
            return nominal
        kinds = probe_kinds(record) & effect.touches
        if not kinds:
            return nominal
        raw_base = self.raw(record, [])
        fresh = self._evaluate(record, self.raw(record, effect.overrides(raw_base, values)), kinds)
        by_key = {t.key: t for t in fresh}
        return [by_key.get(t.key, t) for t in nominal]

    def _evaluate(self, record: Record, raw: dict, kinds: set[str] | None) -> list[Term]:
        out = []
        chosen = [o for o in record.observables if kinds is None or o.probe in kinds]
        study = [o for o in chosen if o.probe in coupled.STUDIES]
        predicted = dict(zip(map(id, study), coupled.predict(raw, record.scenario_path.name,
                                                             study))) if study else {}
        for obs in chosen:
            value, sigma = predicted.get(id(obs)) or predict_scalar(raw, obs)
            out.append(scalar_term(record.name, obs, value, sigma))
        if record.tracks is not None and (kinds is None or "tracks" in kinds):
            replayed = probes.replay_tracks(raw, record.tracks)
            for region, indices in record.tracks.by_region().items():
                out.append(tracks_term(record.name, record.tracks.subset(indices),
                                       [replayed[k] for k in indices], region))
        if record.signals is not None and (kinds is None or "signals" in kinds):
            twin = probes.arm_signals(raw, record.phases, record.signals.t_s,
                                      list(record.signals.channels))
            out.extend(spectrum_terms(record.name, record.signals, record.phases, twin))
        return out


def predict_scalar(raw: dict, obs) -> tuple[float, float]:
    """Twin value of a scalar observable and its one-sigma twin uncertainty.

    Deterministic probes return their numerical floor (:data:`probes.TWIN_FLOOR`); the seeded
    collection probe the standard error of its mean over :data:`COLLECTION_SEEDS` seeds.
    """
    if obs.probe == "collection_ratio":
        from twin.gap.collection import collection_ratio

        runs = np.array([collection_ratio(raw, seed=s, **obs.args)
                         for s in range(COLLECTION_SEEDS)])
        return float(runs.mean()), float(runs.std(ddof=1) / math.sqrt(len(runs)))
    fn = getattr(probes, obs.probe)
    return float(fn(raw, **obs.args)), probes.TWIN_FLOOR[obs.probe]


def total(terms: list[Term]) -> tuple[float, float, int]:
    """(deviance, its noise-only mean, data points) summed over `terms`."""
    return (sum(t.deviance for t in terms), sum(t.null_mean for t in terms),
            sum(t.n_points for t in terms))


def total_p_value(terms: list[Term]) -> float:
    """p of the summed deviance: χ² with the summed degrees of freedom when every term is a χ²,
    else the normal approximation with the summed null means and variances."""
    dev, null, n = total(terms)
    if all(t.kind != "spectrum" for t in terms):
        return float(stats.chi2.sf(dev, n))
    return float(stats.norm.sf((dev - null) / math.sqrt(sum(t.null_var for t in terms))))


def significant(terms: list[Term]) -> bool:
    """Whether the gap is significant at family-wise ALPHA: the largest single term (Bonferroni
    over the terms) or the summed deviance, each tested at ALPHA / 2."""
    if not terms:
        return False
    z_crit = stats.norm.isf(0.5 * ALPHA / len(terms))
    return bool(max(t.z for t in terms) > z_crit or total_p_value(terms) < 0.5 * ALPHA)


class EffectNotEvaluated(RuntimeError):
    """No parameter point of an effect could be evaluated (every twin run blew up)."""

    def __init__(self, effect: Effect, failed: list[dict]):
        self.effect = effect
        self.failed = failed
        super().__init__(f"{effect.name}: the twin failed at every evaluated parameter point")


def nominal_terms(twin: Twin, records: list[Record]) -> list[Term]:
    """Terms of `records` against the nominal twin; a nominal run that blows up is an error of
    the record's scenario (InputError naming the record, scenario and seed)."""
    out = []
    for record in records:
        try:
            out.extend(twin.terms(record))
        except coupled.RunFailed as exc:
            raise InputError(str(record.folder / "record.yaml"),
                             f"the nominal twin of scenario {exc.scenario} with these conditions "
                             f"cannot run (bed seed {exc.seed}): {exc.message}") from None
    return out


@dataclass
class Fit:
    """An effect fitted on the training records; `failed` lists the parameter points where the
    twin could not run, `note` how the fit fell back."""

    effect: Effect
    values: dict
    sigma: dict
    deviance: float
    bic: float
    terms: list[Term] = field(default_factory=list)
    failed: list[dict] = field(default_factory=list)
    note: str | None = None

    def summary(self, nominal_deviance: float, null_mean: float, nominal_bic: float) -> dict:
        """JSON-ready summary: values ± sigma, ΔBIC, share of the excess removed."""
        excess = max(nominal_deviance - null_mean, 1e-12)
        return {
            "effect": self.effect.name,
            "parameters": {p.name: {"value": self.values[p.name], "sigma": self.sigma[p.name],
                                    "unit": p.unit, "prior": [p.low, p.high]}
                           for p in self.effect.parameters},
            "deviance": self.deviance, "bic": self.bic, "delta_bic": self.bic - nominal_bic,
            "share_removed": (nominal_deviance - self.deviance) / excess,
            "residual_significant": significant(self.terms),
            "max_residual_z": max((t.z for t in self.terms), default=0.0),
            "failed_points": self.failed, "note": self.note,
        }


def _objective(twin: Twin, records: list[Record], effect: Effect, failed: list[dict]):
    """D(u) over the training records; +inf where a study run blows up, the point appended
    once to `failed` (parameters, record, scenario, seed, error)."""
    def deviance(u) -> float:
        values = {p.name: p.from_unit(float(x))
                  for p, x in zip(effect.parameters, np.atleast_1d(u))}
        total_deviance = 0.0
        for record in records:
            try:
                total_deviance += sum(t.deviance for t in twin.terms(record, effect, values))
            except coupled.RunFailed as exc:
                point = {"parameters": {k: float(v) for k, v in values.items()},
                         "record": record.name, "scenario": exc.scenario, "seed": exc.seed,
                         "error": exc.message}
                if point not in failed:
                    failed.append(point)
                return math.inf
        return total_deviance
    return deviance


def fit_effect(twin: Twin, records: list[Record], effect: Effect, start=None) -> Fit:
    """Minimise the training deviance of `effect` over its prior (module docstring).

    Raises:
        EffectNotEvaluated: the twin failed at every parameter point of a coarse fit.
    """
    failed: list[dict] = []
    f = _objective(twin, records, effect, failed)
    k = len(effect.parameters)
    if start is None and any(o.probe in coupled.STUDIES and o.probe in effect.touches
                             for r in records for o in r.observables):
        u0, hess, note = _coarse_fit(f, k)
        if u0 is None:
            raise EffectNotEvaluated(effect, failed)
        sigma = (_sigma(hess, u0, effect) if hess is not None
                 else {p.name: None for p in effect.parameters})
        fit = _fit(twin, records, effect, u0, sigma)
        fit.failed, fit.note = failed, note
        return fit
    if start is not None:
        u0 = np.array(start, dtype=float)
    elif k == 1:
        grid = np.linspace(0.0, 1.0, GRID_1D)
        scores = [f(u) for u in grid]
        i = int(np.argmin(scores))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, GRID_1D - 1)]
        res = optimize.minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                       options={"xatol": 2e-3, "maxiter": 14})
        u0 = np.array([res.x if res.fun < scores[i] else grid[i]])
    else:
        axes = [np.linspace(0.0, 1.0, n) for n in GRID_2D[:k]] + \
            [np.linspace(0.0, 1.0, 3)] * max(0, k - 2)
        mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, k)
        scores = [f(u) for u in mesh]
        u0 = mesh[int(np.argmin(scores))]
    if k > 1 or start is not None:
        # From a grid point or the single-effect optima: a simplex of one grid step (or 0.02).
        step = 0.02 if start is not None else 1.0 / (GRID_2D[0] - 1)
        simplex = np.vstack([u0] + [u0 + step * np.eye(k)[i] * (1 if u0[i] < 0.5 else -1)
                                    for i in range(k)])
        res = optimize.minimize(f, u0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * k,
                                options={"xatol": 2e-3, "fatol": 0.05, "maxfev": 30 * k,
                                         "initial_simplex": simplex})
        u0 = res.x if res.fun <= f(u0) else u0
    fit = _fit(twin, records, effect, u0, _curvature_sigma(f, u0, effect))
    fit.failed = failed
    return fit


def _fit(twin: Twin, records: list[Record], effect: Effect, u0: np.ndarray,
         sigma: dict) -> Fit:
    values = {p.name: p.from_unit(float(x)) for p, x in zip(effect.parameters, u0)}
    terms = [t for r in records for t in twin.terms(r, effect, values)]
    dev, _, n = total(terms)
    return Fit(effect, values, sigma, dev, dev + len(u0) * math.log(max(n, 1)), terms)


def _coarse_fit(f, k: int) -> tuple[np.ndarray | None, np.ndarray | None, str | None]:
    """Minimum of D on a coarse grid (:data:`COARSE_GRID`) refined by a quadratic model (one
    more evaluation at its vertex), the model's Hessian and a note on any fallback: for fits
    that run whole coupled studies (minutes each), whose seed noise a smooth model averages.
    1-D: the parabola through the best grid point and its nearest finite neighbours; more: least
    squares over the grid. Non-finite scores (failed twin runs) are left out; with fewer finite
    points than the quadratic's coefficients the best finite grid point is returned with no
    Hessian, and with none finite (None, None, note)."""
    n = COARSE_GRID if k == 1 else 3
    axes = [np.linspace(0.0, 1.0, n)] * k
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, k)
    scores = np.array([f(u) for u in mesh], dtype=float)
    finite = np.flatnonzero(np.isfinite(scores))
    if not len(finite):
        return None, None, f"the twin failed at all {len(mesh)} grid points"
    best = int(finite[np.argmin(scores[finite])])
    pairs = [(i, j) for i in range(k) for j in range(i, k)]
    n_coef = 1 + k + len(pairs) if k > 1 else 3
    if len(finite) < n_coef:
        return mesh[best], None, (
            f"{len(finite)} of {len(mesh)} grid points finite, fewer than the quadratic "
            f"model's {n_coef}: the best finite grid point is taken, without σ")
    use = finite
    if k == 1:
        use = np.sort(finite[np.argsort(np.abs(finite - best), kind="stable")[:3]])
    u = mesh[use]
    design = np.hstack([np.ones((len(u), 1)), u] + [(u[:, i] * u[:, j])[:, None]
                                                   for i, j in pairs])
    coef, *_ = np.linalg.lstsq(design, scores[use], rcond=None)
    grad = coef[1:k + 1]
    hess = np.zeros((k, k))
    for (i, j), c in zip(pairs, coef[k + 1:]):
        hess[i, j] = hess[j, i] = c * (2.0 if i == j else 1.0)
    u0 = mesh[best]
    note = None if len(finite) == len(mesh) else \
        f"quadratic model over the {len(finite)} finite of {len(mesh)} grid points"
    if np.all(np.linalg.eigvalsh(hess) > 0):
        vertex = np.clip(np.linalg.solve(hess, -grad), 0.0, 1.0)
        if f(vertex) < scores[best]:  # False where the vertex run fails (+inf)
            u0 = vertex
    return u0, hess, note


def _curvature_sigma(f, u0: np.ndarray, effect: Effect, h: float = 0.01) -> dict:
    """One-sigma parameter uncertainty from the central-difference Hessian of D at `u0`."""
    k = len(u0)
    hess = np.zeros((k, k))
    base = f(u0)
    shifted = {}

    def at(i, si, j, sj):
        u = u0.copy()
        u[i] += si * h
        u[j] += sj * h
        key = tuple(np.round(u, 12))
        if key not in shifted:
            shifted[key] = f(u)
        return shifted[key]

    for i in range(k):
        hess[i, i] = (at(i, 1, i, 0) - 2 * base + at(i, -1, i, 0)) / h**2
        for j in range(i):
            hess[i, j] = hess[j, i] = (at(i, 1, j, 1) - at(i, 1, j, -1) - at(i, -1, j, 1) +
                                       at(i, -1, j, -1)) / (4 * h * h)
    return _sigma(hess, u0, effect)


def _sigma(hess: np.ndarray, u0: np.ndarray, effect: Effect) -> dict:
    """One-sigma parameter uncertainty from the Hessian of D in unit space (σ² = 2 H⁻¹)."""
    k = len(u0)
    out = {}
    try:
        cov = 2.0 * np.linalg.inv(hess)
    except np.linalg.LinAlgError:
        cov = np.full((k, k), np.nan)
    for i, p in enumerate(effect.parameters):
        var = cov[i, i]
        if not np.isfinite(var) or var <= 0:
            out[p.name] = None
            continue
        du = math.sqrt(var)
        value = p.from_unit(u0[i])
        slope = (value * math.log(p.high / p.low)) if p.log else (p.high - p.low)
        out[p.name] = float(abs(slope) * du)
    return out


def gap_table(terms: list[Term]) -> list[dict]:
    """Terms ranked by significance, JSON-ready."""
    rows = [{"record": t.record, "observable": t.name, "phase": t.phase or "-",
             "region": t.region or "-", "kind": t.kind, "z": t.z,
             "p_value": t.p_value, "deviance": t.deviance, "null_mean": t.null_mean,
             "n_points": t.n_points, **t.summary} for t in terms]
    return sorted(rows, key=lambda r: -r["z"])


def heldout(twin: Twin, records: list[Record], fit: Fit | None) -> dict | None:
    """Gap before and after the chosen effect on held-out records (module docstring, 3.)."""
    if not records or fit is None:
        return None
    before = nominal_terms(twin, records)
    try:
        after = [t for r in records for t in twin.terms(r, fit.effect, fit.values)]
    except coupled.RunFailed as exc:
        return {"could_not_evaluate": f"the twin with {fit.effect.name} at the fitted values "
                                      f"fails on a held-out record: {exc}"}
    d0, null, _ = total(before)
    d1, _, _ = total(after)
    rows = []
    for b, a in zip(before, after):
        rows.append({"record": b.record, "observable": b.name, "phase": b.phase or "-",
                     "region": b.region or "-", "z_before": b.z, "z_after": a.z,
                     "excess_before": b.excess, "excess_after": a.excess,
                     "reduction": (b.excess - a.excess) / b.excess if b.excess > 0 else None})
    excess0, excess1 = max(d0 - null, 0.0), max(d1 - null, 0.0)
    return {"deviance_before": d0, "deviance_after": d1, "null_mean": null,
            "reduction": (excess0 - excess1) / excess0 if excess0 > 0 else None,
            "significant_before": significant(before), "significant_after": significant(after),
            "observables": rows}


def diagnose(train: list[Record], holdout: list[Record] | None = None,
             effect_names: list[str] | None = None, twin: Twin | None = None) -> dict:
    """Run the three steps of the module docstring; returns a JSON-ready result."""
    twin = twin or Twin()
    holdout = holdout or []
    names = list(LIBRARY) if effect_names is None else list(effect_names)
    nominal = nominal_terms(twin, train)
    d0, null, n = total(nominal)
    result = {
        "records": [r.name for r in train], "holdout_records": [r.name for r in holdout],
        "criterion": "BIC = D + k ln n (D = -2 ln L of the training records); accepted when "
                     f"ΔBIC < -{BIC_MARGIN:g} and the residual is not significant at "
                     f"family-wise α = {ALPHA:g}",
        "seed_scatter": "drop, pair, rolling, track and signal probes hold given particle "
                        "states and do not depend on the seed: their twin sigma is the "
                        "numerical floor; the collection probe is run over "
                        f"{COLLECTION_SEEDS} seeds; coupled study observables over "
                        f"{coupled.SEEDS} bed seeds (or the regress baseline's seeds where the "
                        "conditions equal its ci study)",
        "nominal": {"deviance": d0, "null_mean": null, "n_points": n,
                    "total_p_value": total_p_value(nominal),
                    "significant": significant(nominal)},
        "where": gap_table(nominal), "effects": [], "unavailable_effects": [],
        "untestable_effects": [], "unevaluated_effects": [],
    }
    if not significant(nominal):
        result.update(verdict="no significant gap", effect="none", heldout=None,
                      confidence=_confidence(nominal))
        return result
    if not names:
        result.update(verdict="significant gap (no effect fitted)", effect="not fitted",
                      heldout=None, confidence=_confidence(nominal))
        return result
    fits = []
    measured = set().union(*(probe_kinds(r) for r in train))
    for name in names:
        effect = LIBRARY[name]
        if not effect.available:
            result["unavailable_effects"].append(name)
        elif not effect.touches & measured:
            result["untestable_effects"].append(name)
        else:
            try:
                fits.append(fit_effect(twin, train, effect))
            except EffectNotEvaluated as exc:
                result["unevaluated_effects"].append({
                    "effect": name, "reason": "could not be evaluated: the twin failed at "
                    f"every parameter point tried ({len(exc.failed)})",
                    "failed_points": exc.failed})
    fits.sort(key=lambda fit: fit.bic)
    result["effects"] = [fit.summary(d0, null, d0) for fit in fits]
    chosen = None
    if fits and fits[0].bic < d0 - BIC_MARGIN:
        if not significant(fits[0].terms):
            chosen = fits[0]
        elif len(fits) > 1 and fits[1].bic < d0 - BIC_MARGIN:
            pair = combined(fits[0].effect, fits[1].effect)
            start = [p.to_unit(v) for f in fits[:2] for p, v in
                     zip(f.effect.parameters, f.values.values())]
            try:
                both = fit_effect(twin, train, pair, start=start)
            except coupled.RunFailed as exc:  # the pair's optimum itself fails
                result["unevaluated_effects"].append({
                    "effect": pair.name, "reason": f"could not be evaluated: {exc}",
                    "failed_points": []})
                both = None
            if both is not None:
                result["effects"].insert(0, both.summary(d0, null, d0))
                if both.bic < fits[0].bic - BIC_MARGIN and not significant(both.terms):
                    chosen = both
    if chosen is None:
        best = fits[0] if fits else None
        result.update(verdict="unexplained", effect="unexplained",
                      residual=gap_table(best.terms) if best else result["where"],
                      best_partial=best.summary(d0, null, d0) if best else None,
                      heldout=heldout(twin, holdout, best) if best and best.bic < d0 else None,
                      confidence=None)
        return result
    result.update(verdict=f"explained by {chosen.effect.name}", effect=chosen.effect.name,
                  fit=chosen.summary(d0, null, d0), residual=gap_table(chosen.terms),
                  heldout=heldout(twin, holdout, chosen),
                  confidence=_confidence(nominal, fits, chosen))
    return result


def _confidence(nominal: list[Term], fits: list[Fit] | None = None,
                chosen: Fit | None = None) -> dict:
    """How sure the verdict is: the largest nominal z, and the BIC gap to the runner-up."""
    out = {"max_nominal_z": max((t.z for t in nominal), default=0.0)}
    if fits and chosen is not None:
        others = [f.bic for f in fits if f.effect.name != chosen.effect.name]
        out["bic_margin_to_runner_up"] = (min(others) - chosen.bic) if others else None
    return out
