"""Discrepancy terms between a record and a twin prediction, each a deviance (-2 log likelihood).

* Scalars: ``((twin - value) / σ)²`` with σ² = σ_meas² + σ_twin² (seed scatter or probe floor);
  χ² with 1 degree of freedom.
* Tracks: per track and axis the velocity change along the track, ``Δv = v(t_end) - v(t_0)``,
  from the same cubic least-squares fit of the record's and of the twin's positions; its
  variance from the fit's covariance ``σ_pos² cᵀ(XᵀX)⁻¹c`` (c: derivative of the cubic basis at
  t_end minus at t_0); χ² with 3 N_tracks degrees of freedom. For the "where" report the
  distributions of the speed ratio |v_end|/|v_0| and of the final elevation and azimuth angles
  (the dispersion angles of §4.3.1.2) are compared with the 1-Wasserstein distance and a
  bootstrap over tracks.
* Signals: per phase window and channel, the Hann-windowed periodogram P_k of the record
  against the twin's ``S_k = |FFT(w a_twin)|²_k + σ_n² Σw²`` (noise floor), Whittle deviance
  ``2 Σ (P/S - ln(P/S) - 1)`` over every other bin of the band (adjacent Hann bins correlate).
  For P/S ~ Exp(1) (noise-only bins) each bin has mean 2γ = 1.1544 and variance
  4 (π²/6 - 1); bins holding a line the twin reproduces sit below that, so the test is
  conservative.

Every term also carries a normal-equivalent z from its p-value, so terms of different kinds
rank together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

EULER_GAMMA = 0.5772156649015329
WHITTLE_MEAN = 2.0 * EULER_GAMMA
WHITTLE_VAR = 4.0 * (math.pi**2 / 6.0 - 1.0)
Z_CAP = 40.0


@dataclass
class Term:
    """One observable's discrepancy: deviance, its null mean/variance and a summary."""

    record: str
    name: str
    kind: str            # scalar | tracks | spectrum
    deviance: float
    null_mean: float
    null_var: float
    n_points: int
    summary: dict = field(default_factory=dict)
    phase: str = ""
    region: str = ""

    @property
    def key(self) -> tuple[str, str, str]:
        """(observable, phase, region): one row of the "where" table."""
        return self.name, self.phase, self.region

    @property
    def p_value(self) -> float:
        """p of the deviance under "twin consistent with the record"."""
        if self.kind == "spectrum":
            return float(stats.norm.sf((self.deviance - self.null_mean) / math.sqrt(self.null_var)))
        return float(stats.chi2.sf(self.deviance, self.n_points))

    @property
    def z(self) -> float:
        """Normal-equivalent significance of the discrepancy, within ±40 (a perfect match,
        p = 1, is -40)."""
        if self.kind == "spectrum":
            z = (self.deviance - self.null_mean) / math.sqrt(self.null_var)
        else:
            p = self.p_value
            z = Z_CAP if p <= 0 else stats.norm.isf(p)
        return float(min(max(z, -Z_CAP), Z_CAP))

    @property
    def excess(self) -> float:
        """Deviance above what noise alone gives on average (>= 0: the gap's size)."""
        return max(self.deviance - self.null_mean, 0.0)


def scalar_term(record: str, obs, twin_value: float, twin_sigma: float) -> Term:
    """χ² term of a scalar observable."""
    sigma = math.hypot(obs.sigma, twin_sigma)
    r = (twin_value - obs.value) / sigma
    return Term(record, obs.name, "scalar", r * r, 1.0, 2.0, 1,
                {"record_value": obs.value, "twin_value": twin_value, "sigma": sigma,
                 "twin_sigma": twin_sigma, "standardised": r, "probe": obs.probe, **obs.args},
                obs.phase, obs.region)


def _cubic(tau: np.ndarray):
    return np.vander(tau, 4, increasing=True)


def velocity_change(t_s: np.ndarray, position_m: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                      np.ndarray, float]:
    """(v_0, v_end, Δv, var factor) of a track from a cubic fit per axis; Var(Δv) = factor σ²."""
    tau = t_s - t_s[0]
    x = _cubic(tau)
    coef, *_ = np.linalg.lstsq(x, position_m, rcond=None)
    end = tau[-1]
    d0 = np.array([0.0, 1.0, 0.0, 0.0])
    d1 = np.array([0.0, 1.0, 2 * end, 3 * end**2])
    c = d1 - d0
    factor = float(c @ np.linalg.solve(x.T @ x, c))
    v0, v1 = d0 @ coef, d1 @ coef
    return v0, v1, v1 - v0, factor


def wasserstein_bootstrap(a: np.ndarray, b: np.ndarray, rng, n_boot: int = 200):
    """1-Wasserstein distance between samples a and b, and its bootstrap standard deviation
    (pairs resampled together: a and b are paired by track)."""
    w = float(stats.wasserstein_distance(a, b))
    idx = rng.integers(0, len(a), size=(n_boot, len(a)))
    boot = [stats.wasserstein_distance(a[i], b[i]) for i in idx]
    return w, float(np.std(boot))


def tracks_term(record: str, tracks, twin_positions: list[np.ndarray], region: str = "") -> Term:
    """χ² of the velocity changes along the tracks (of one region), with speed-ratio
    distributions."""
    chi2 = 0.0
    ratio_rec, ratio_twin, residual, elev_rec, elev_twin = [], [], [], [], []
    for t, p_rec, p_twin in zip(tracks.t_s, tracks.position_m, twin_positions):
        v0r, v1r, dvr, factor = velocity_change(t, p_rec)
        v0t, v1t, dvt, _ = velocity_change(t, p_twin)
        var = factor * tracks.position_sigma_m**2
        chi2 += float(np.sum((dvr - dvt) ** 2) / var)
        residual.append(dvr - dvt)
        ratio_rec.append(np.linalg.norm(v1r) / np.linalg.norm(v0r))
        ratio_twin.append(np.linalg.norm(v1t) / np.linalg.norm(v0t))
        elev_rec.append(_elevation_azimuth_deg(v1r))
        elev_twin.append(_elevation_azimuth_deg(v1t))
    n = 3 * len(tracks.t_s)
    ratio_rec, ratio_twin = np.array(ratio_rec), np.array(ratio_twin)
    w, w_sd = wasserstein_bootstrap(ratio_rec, ratio_twin, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    angles = {}
    for k, name in enumerate(("elevation", "azimuth")):
        a = np.array([e[k] for e in elev_rec])
        b = np.array([e[k] for e in elev_twin])
        angles[f"{name}_end_wasserstein_deg"], angles[f"{name}_end_bootstrap_sd_deg"] = \
            wasserstein_bootstrap(a, b, rng)
    residual = np.array(residual)
    return Term(record, "tracks.velocity_change", "tracks", chi2, float(n), 2.0 * n, n,
                {"tracks": len(tracks.t_s),
                 "mean_residual_dv_mps": residual.mean(axis=0).tolist(),
                 "speed_ratio_record_median": float(np.median(ratio_rec)),
                 "speed_ratio_twin_median": float(np.median(ratio_twin)),
                 "speed_ratio_wasserstein": w, "speed_ratio_wasserstein_bootstrap_sd": w_sd,
                 **angles}, region=region)


def _elevation_azimuth_deg(v: np.ndarray) -> tuple[float, float]:
    """Elevation above the horizontal and azimuth about z of a velocity, degrees (§4.3.1.2)."""
    horizontal = math.hypot(v[0], v[1])
    return math.degrees(math.atan2(v[2], horizontal)), math.degrees(math.atan2(v[1], v[0]))


def _windowed_power(x: np.ndarray) -> tuple[np.ndarray, float]:
    w = np.hanning(x.size)
    return np.abs(np.fft.rfft(w * x)) ** 2, float(np.sum(w * w))


def spectrum_terms(record: str, signals, phases: dict, twin: dict[str, np.ndarray]) -> list[Term]:
    """Whittle terms per phase window and channel (module docstring)."""
    out = []
    dt = float(signals.t_s[1] - signals.t_s[0])
    lo, hi = signals.band_hz
    for phase, (start, end) in phases.items():
        inside = (signals.t_s >= start) & (signals.t_s < end)
        if inside.sum() < 16:
            continue
        freq = np.fft.rfftfreq(int(inside.sum()), dt)
        bins = np.flatnonzero((freq >= lo) & (freq <= hi))[::2]
        for channel, values in signals.channels.items():
            p_rec, wsum = _windowed_power(values[inside])
            p_twin, _ = _windowed_power(twin[channel][inside])
            s = p_twin[bins] + signals.noise_sigma[channel] ** 2 * wsum
            ratio = p_rec[bins] / s
            dev = float(2.0 * np.sum(ratio - np.log(ratio) - 1.0))
            k = len(bins)
            peak_rec = float(freq[bins][np.argmax(p_rec[bins])])
            peak_twin = float(freq[bins][np.argmax(p_twin[bins])]) if p_twin[bins].max() > 0 \
                else None
            out.append(Term(record, f"spectrum.{phase}.{channel}", "spectrum", dev,
                            WHITTLE_MEAN * k, WHITTLE_VAR * k, k,
                            {"phase": phase, "channel": channel, "bins": k,
                             "peak_hz_record": peak_rec, "peak_hz_twin": peak_twin,
                             "resolution_hz": float(freq[1])}, phase))
    return out
