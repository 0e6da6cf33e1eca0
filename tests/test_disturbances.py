"""Gravity-scaled arm disturbances (§4.4.1, eq. 4.31-4.32, table 4.41) measured by FFT."""

import mujoco
import numpy as np
import pytest

from dem.errors import InputError
from dem.schema import load
from tests.test_motions import XML
from twin.disturbances import TABLE_4_41, DisturbanceConfig, DisturbanceModel
from twin.motions import MotionPlan, Phase

RAMP_S = 0.5
CHAIN = [  # table 4.38 steps on the test model's joints (the joints only set the timing here)
    {"type": "rotate", "name": "scooping", "joint": "wrist", "angle_deg": 17, "rate_degps": 2.5},
    {"type": "translate", "name": "ascend", "joint": "plunge_joint", "distance_m": 0.004,
     "speed_mps": 0.001},
    {"type": "translate", "name": "move_to_lander", "joint": "plunge_joint", "distance_m": 0.004,
     "speed_mps": 0.001},
    {"type": "rotate", "name": "deposit", "joint": "wrist", "angle_deg": 40, "rate_degps": 5},
]
DT_S = 1e-3


@pytest.fixture(scope="module")
def plan():
    model = mujoco.MjModel.from_xml_string(XML)
    return MotionPlan(model, load(list[Phase], CHAIN, "twin.motions"))


def spectrum_peak(signal: np.ndarray, dt: float) -> tuple[float, float]:
    """(frequency Hz, amplitude) of the largest spectral line: Hann window, 64x zero padding."""
    x = signal - signal.mean()
    window = np.hanning(x.size)
    n = 64 * x.size
    spectrum = np.abs(np.fft.rfft(x * window, n))
    k = spectrum.argmax()
    return np.fft.rfftfreq(n, dt)[k], 2 * spectrum[k] / window.sum()


def measure(plan, gravity_mps2, phase="deposit", axis=2, **cfg):
    model = DisturbanceModel(load(DisturbanceConfig, {"enabled": True, **cfg}), plan.windows,
                             gravity_mps2)
    t = np.arange(0.0, plan.end_s + 1.0, DT_S)
    p, _, _ = model.evaluate(t)
    w = plan.window(phase)
    plateau = (t > w.start_s + RAMP_S) & (t < w.end_s - RAMP_S)
    return spectrum_peak(p[plateau, axis], DT_S)


@pytest.mark.parametrize("g_fraction, peak_mm, freq_ratio", [
    (1.0, 0.30, 1.0), (0.1, 3.0, 0.316), (0.01, 30.0, 0.1)])
def test_deposit_peak_and_frequency_scale_with_gravity(plan, g_fraction, peak_mm, freq_ratio):
    f1, _ = measure(plan, 9.81)
    f, amplitude = measure(plan, 9.81 * g_fraction)
    # §4.4.1 numbers are quoted to 2 digits (0.30 / 3.0 / 30 mm, 31.6 %); the Hann-windowed,
    # zero-padded FFT of >= 2.6 cycles reads the line within 0.2 %: 2 % bounds both.
    assert amplitude * 1e3 == pytest.approx(peak_mm, rel=0.02)
    assert f / f1 == pytest.approx(freq_ratio, rel=0.01)
    assert f1 == pytest.approx(3.5, rel=0.01)
    # Deposit is an X/Y disturbance: the horizontal axis sees the same line.
    assert measure(plan, 9.81 * g_fraction, axis=0)[1] == pytest.approx(amplitude, rel=1e-9)


def test_ascend_peak_about_0_2_mm_at_1g(plan):
    f, amplitude = measure(plan, 9.81, phase="ascend")
    # 0.009 g / (2π 3.5 Hz)² = 0.18 mm; the text says "about 0.2 mm".
    assert amplitude == pytest.approx(0.18e-3, rel=0.02)
    assert f == pytest.approx(3.5, rel=0.01)


def test_natural_frequency_and_exponent_are_effective(plan):
    f_ref, a_ref = measure(plan, 0.981)
    f, a = measure(plan, 0.981, natural_frequency_hz=7.0)
    assert f / f_ref == pytest.approx(2.0, rel=0.01)
    assert a / a_ref == pytest.approx(0.25, rel=0.02)
    f0, a0 = measure(plan, 0.981, stiffness_scaling_exponent=0.0)
    f1g, a1g = measure(plan, 9.81)
    assert f0 == pytest.approx(f1g, rel=1e-6) and a0 == pytest.approx(a1g, rel=1e-6)


def test_stiffness_gravity_sets_the_case_study_stiffness(plan):
    # §4.4.2 case study 3: Enceladus' 0.113 m/s² with 1 % stiffness gives the 1 % figures
    # (30 mm deposit peak, 10 % frequency), the scenario's own g would give 1.15 % (26.4 mm).
    f1, _ = measure(plan, 9.81)
    f, amplitude = measure(plan, 0.113, stiffness_gravity_mps2=0.0981)
    assert amplitude * 1e3 == pytest.approx(30.0, rel=0.02)  # 2 %: as in the test above
    assert f / f1 == pytest.approx(0.1, rel=0.01)
    _, own = measure(plan, 0.113)
    assert own * 1e3 == pytest.approx(30.0 * 0.0981 / 0.113, rel=0.02)


def test_eq_4_31_is_the_second_derivative_of_eq_4_32(plan):
    model = DisturbanceModel(load(DisturbanceConfig, {"enabled": True}), plan.windows, 0.981)
    w = plan.window("deposit")
    t = np.arange(w.start_s + RAMP_S + 0.01, w.end_s - RAMP_S - 0.01, 1e-4)
    p, v, a = model.evaluate(t)
    # Central differences, h = 1e-4 s, ω ≈ 7 rad/s: truncation (ωh)²/12 ~ 4e-8 relative.
    fd2 = (p[2:] - 2 * p[1:-1] + p[:-2]) / 1e-8
    assert np.abs(fd2 - a[1:-1]).max() < 1e-5 * np.abs(a).max()
    fd1 = (p[2:] - p[:-2]) / 2e-4
    assert np.abs(fd1 - v[1:-1]).max() < 1e-6 * np.abs(v).max() + 1e-12
    # Acceleration amplitude is the measured 0.015 g (table 4.41), not scaled with gravity.
    assert np.abs(a[:, 2]).max() == pytest.approx(0.015 * 9.81, rel=1e-3)


def test_envelope_is_zero_outside_phases_and_continuous(plan):
    model = DisturbanceModel(load(DisturbanceConfig, {"enabled": True}), plan.windows, 0.0981)
    t = np.arange(-1.0, plan.end_s + 2.0, 1e-4)
    p, _, _ = model.evaluate(t)
    assert np.all(p[t <= 0] == 0) and np.all(p[t >= plan.end_s] == 0)
    # Continuous position: steps bounded by the peak velocity A/(2πf) times dt plus envelope slope.
    assert np.abs(np.diff(p, axis=0)).max() < 0.02 * 9.81 / (2 * np.pi * 0.35) * 1e-4 * 3


def test_unknown_phase_is_refused(plan):
    cfg = load(DisturbanceConfig, {"enabled": True, "phases": {"digging": {
        "acceleration_amplitude_g": 0.01, "frequency_hz": 3.0, "axes": ["z"]}}})
    with pytest.raises(InputError) as err:
        DisturbanceModel(cfg, plan.windows, 9.81)
    assert err.value.path == "twin.effects.disturbances.phases.digging"
    assert "scooping" in err.value.message


# The ci scoop chains of docs/studies.md's envelope table ("what the disturbance leaves open"):
# (library file, envelope ramp s), MuJoCo only (no DEM).
CI_CHAIN_RAMPS = [("scoop_sample_chain_1g_ci", 0.5), ("scoop_sample_chain_1g_ci", 0.05),
                  ("scoop_sample_chain_0p1g", 0.5), ("scoop_sample_chain_0p1g", 0.05),
                  ("scoop_sample_chain_0p01g", 0.5), ("scoop_sample_chain_0p01g", 0.05),
                  ("scoop_sample_chain_0p01g", 2.0)]
_CHAINS = {}


def ci_chain(file: str, ramp_s: float):
    """(TwinRun without DEM, its line_peaks()) of a ci scoop chain with envelope ramps `ramp_s`."""
    from twin.scenario import load_raw
    from twin.twin_config import TwinConfig
    from twin.twin_run import TwinRun

    if (file, ramp_s) not in _CHAINS:
        raw = load_raw(file, [f"twin.effects.disturbances.envelope_ramp_s={ramp_s}"])
        run = TwinRun(load(TwinConfig, raw["twin"], "twin"), None)
        _CHAINS[file, ramp_s] = run, run.disturbance.line_peaks()
    return _CHAINS[file, ramp_s]


def line_constants(run, name):
    """(A |axes|, ω, φ, τ, phase length) of phase `name`'s line, from the public API."""
    d = run.disturbance
    phase = run.config.effects.disturbances.phase_table()[name]
    w = run.plan.window(name)
    length = w.end_s - w.start_s
    omega = 2 * np.pi * d.frequency_hz(name)
    ramp = min(run.config.effects.disturbances.envelope_ramp_s, 0.5 * length)
    return d.line_acceleration_mps2(name), omega, phase.phase_rad, ramp, length


@pytest.mark.parametrize("file, ramp_s", CI_CHAIN_RAMPS)
def test_line_amplitude_is_table_4_41_kept_at_every_gravity(file, ramp_s):
    run, peaks = ci_chain(file, ramp_s)
    # §4.4.1 keeps the measured acceleration; the deposit acts in phase on x and z: √2 A.
    for name, row in TABLE_4_41.items():
        expected = row["acceleration_amplitude_g"] * 9.81 * np.sqrt(len(row["axes"]))
        assert peaks[name].line_acceleration_mps2 == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("file, ramp_s", CI_CHAIN_RAMPS)
def test_ramp_corners_step_the_velocity_by_p0_over_tau(file, ramp_s):
    run, peaks = ci_chain(file, ramp_s)
    for name in TABLE_4_41:
        line, omega, phi, ramp, length = line_constants(run, name)
        # A linear ramp of duration τ switches ė between 0 and ±1/τ at its corners, so v = ė p₀
        # + e ṗ₀ steps by |p₀(corner)|/τ there, p₀ = -A/ω² sin(ωt + φ) (eq. 4.32).
        corners = np.array([0.0, ramp, length - ramp, length])
        expected = (line / omega**2 * np.abs(np.sin(omega * corners + phi))).max() / ramp
        # The steps are one-sided limits 1 ns either side of a corner: the smooth part moves by
        # at most peak |a| · 2 ns < 1e-8 m/s (peaks < 4 m/s² here), far below 1e-7 m/s.
        assert peaks[name].velocity_step_mps == pytest.approx(expected, rel=1e-9, abs=1e-7)


@pytest.mark.parametrize("file, ramp_s", CI_CHAIN_RAMPS)
def test_envelope_acceleration_within_its_closed_form_bounds(file, ramp_s):
    run, peaks = ci_chain(file, ramp_s)
    for name in TABLE_4_41:
        line, omega, phi, ramp, _ = line_constants(run, name)
        peak, extra = peaks[name].peak_acceleration_mps2, 2 / (omega * ramp)
        # On a ramp a = A (e sin + 2 ė/ω · ω cos) with e ≤ 1, |ė| = 1/τ: |a| ≤ A √(1 + (2/(ωτ))²)
        # (so below the doc's A (1 + 2/(ωτ))); rounding only: 1e-12.
        assert peak <= line * np.sqrt(1 + extra**2) * (1 + 1e-12)
        # Just after the start (e = 0) a = 2 A cos φ / (ωτ): the sample 1 ns in moves it by
        # ~(ω · 1 ns)², so 1e-9 relative.
        assert peak >= line * extra * abs(np.cos(phi)) * (1 - 1e-9)


def test_doc_envelope_figures_follow_from_the_ramp():
    # docs/studies.md: the twin's 0.5 s ramps keep the deposit peak at the line at 1 g and 0.1 g
    # (0.021 and 0.212 g; the bound above would allow 1.6 % and 15 % more), and 2.0 s ramps at
    # 0.01 g. The plateau holds crests of the line, sampled every 0.1 ms: (ω·0.1 ms)²/2 < 3e-6
    # below the crest, so 1e-5 bounds it.
    for file, ramp_s in (("scoop_sample_chain_1g_ci", 0.5), ("scoop_sample_chain_0p1g", 0.5),
                         ("scoop_sample_chain_0p01g", 2.0)):
        deposit = ci_chain(file, ramp_s)[1]["deposit"]
        assert deposit.peak_acceleration_mps2 == pytest.approx(deposit.line_acceleration_mps2,
                                                               rel=1e-5)
    # With φ = π the peak of the 0.1 g, 0.05 s deposit and of the 0.01 g, 0.5 s deposit is the
    # start corner's 2 A/(ωτ): 5.75 and 1.82 times the line (the doc's 5.8-fold, 1.220 vs 0.212
    # g, and 1.8-fold); 1e-9 as in the bounds test.
    for file, ramp_s, fold in (("scoop_sample_chain_0p1g", 0.05, 5.75),
                               ("scoop_sample_chain_0p01g", 0.5, 1.82)):
        run, peaks = ci_chain(file, ramp_s)
        line, omega, _, ramp, _ = line_constants(run, "deposit")
        ratio = peaks["deposit"].peak_acceleration_mps2 / line
        assert ratio == pytest.approx(2 / (omega * ramp), rel=1e-9)
        assert ratio == pytest.approx(fold, abs=0.005)  # the doc's figure to its 3 digits
    # The doc's 68.8 mm/s corner step of the 0.1 g, 0.05 s deposit (quoted to 0.1 mm/s).
    step = ci_chain("scoop_sample_chain_0p1g", 0.05)[1]["deposit"].velocity_step_mps
    assert step * 1e3 == pytest.approx(68.8, abs=0.05)


def test_line_peaks_command_and_bad_input(capsys):
    from twin.disturbances import main

    assert main(["scoop_sample_chain_0p1g", "--set",
                 "twin.effects.disturbances.envelope_ramp_s=0.05"]) == 0
    rows = {line.split()[0]: line.split()[1:] for line in capsys.readouterr().out.splitlines()}
    deposit = ci_chain("scoop_sample_chain_0p1g", 0.05)[1]["deposit"]
    # Accelerations in units of the scenario's |g| (0.981 m/s², from the dem block), 3 decimals.
    assert float(rows["deposit"][1]) == pytest.approx(deposit.peak_acceleration_mps2 / 0.981,
                                                      abs=5e-4)
    assert main(["scoop_sample_chain_0p1g", "--set",
                 "twin.effects.disturbances.enabled=false"]) == 2
    assert "twin.effects.disturbances.enabled" in capsys.readouterr().err
    with pytest.raises(InputError) as err:
        ci_chain("scoop_sample_chain_0p1g", 0.5)[0].disturbance.line_peaks(sample_s=0.0)
    assert err.value.path == "sample_s"
