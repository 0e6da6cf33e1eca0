"""Gravity-scaled arm disturbances (§4.4.1, eq. 4.31-4.32, table 4.41) measured by FFT."""

import mujoco
import numpy as np
import pytest

from dem.errors import InputError
from dem.schema import load
from tests.test_motions import XML
from twin.disturbances import DisturbanceConfig, DisturbanceModel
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
