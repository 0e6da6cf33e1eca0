"""Analysis metrics of §4.3.1.2 on synthetic flows with closed-form distributions."""

import numpy as np
import pytest
from scipy import stats

from dem import metrics
from dem.errors import InputError
from dem.schema import load

N = 200_000
# Sampling error of a p-quantile estimate from N samples: sqrt(p(1-p)/N)/f(x_p). For the
# distributions below f(x_p)·scale >= 0.2, so the standard error is <= 0.005 scale;
# 4 standard errors = 0.02 scale is the tolerance (a false failure has odds ~1e-4).
QUANTILE_TOL = 0.02


def test_isotropic_gaussian_flow_has_maxwell_speeds_and_uniform_projected_angles():
    sigma = 2.0
    rng = np.random.default_rng(0)
    velocity = rng.normal(0.0, sigma, (N, 3))
    result = metrics.flow_metrics(np.zeros((N, 3)), velocity)
    speed = result["speed_mps"]
    # |v| of an isotropic Gaussian vector is Maxwell-distributed with scale sigma.
    for p, got in ((0.25, speed.p25), (0.5, speed.p50), (0.75, speed.p75)):
        assert got == pytest.approx(stats.maxwell.ppf(p, scale=sigma), abs=QUANTILE_TOL * sigma)
    assert speed.mean == pytest.approx(2 * sigma * np.sqrt(2 / np.pi), abs=QUANTILE_TOL * sigma)
    # The 2-D projection of an isotropic vector is isotropic: both projected angles are uniform
    # on (-180, 180], quartiles -90, 0, 90 and the central 50 % band is [-90, 90].
    for key in ("elevation_deg", "azimuth_deg"):
        angle = result[key]
        assert (angle.p25, angle.p50, angle.p75) == pytest.approx(
            (-90.0, 0.0, 90.0), abs=QUANTILE_TOL * 360)
        assert angle.bands[0.5] == pytest.approx((-90.0, 90.0), abs=QUANTILE_TOL * 360)


def test_forward_jet_elevation_follows_the_arctangent_of_a_normal():
    # vx = u fixed, vz ~ N(0, s): tan(elevation) = vz/u, so the p-quantile is atan(s z_p / u).
    u, s = 3.0, 1.5
    rng = np.random.default_rng(1)
    velocity = np.zeros((N, 3))
    velocity[:, 0] = u
    velocity[:, 2] = rng.normal(0.0, s, N)
    elevation = metrics.flow_metrics(np.zeros((N, 3)), velocity)["elevation_deg"]
    for p, got in ((0.25, elevation.p25), (0.5, elevation.p50), (0.75, elevation.p75)):
        expected = np.degrees(np.arctan(s * stats.norm.ppf(p) / u))
        assert got == pytest.approx(expected, abs=QUANTILE_TOL * 90)
    azimuth = metrics.flow_metrics(np.zeros((N, 3)), velocity)["azimuth_deg"]
    assert azimuth.p25 == azimuth.p75 == 0.0  # no lateral velocity at all


def test_angles_of_known_directions_with_a_rotated_frame():
    # Flow frame: forward = +y, up = +z, so lateral = up x forward = -x.
    velocity = np.array([[0.0, 1.0, 1.0], [-1.0, 1.0, 0.0], [0.0, -1.0, 0.0], [1.0, 1.0, -1.0]])
    elevation, azimuth = metrics.dispersion_angles_deg(velocity, forward=(0, 1, 0.3), up=(0, 0, 2))
    np.testing.assert_allclose(elevation, [45.0, 0.0, 180.0, -45.0], atol=1e-12)
    np.testing.assert_allclose(azimuth, [0.0, 45.0, 180.0, -45.0], atol=1e-12)


def test_filling_bands_of_an_evenly_spaced_sample_are_exact():
    values = np.linspace(0.0, 100.0, 1001)  # linear-interpolated percentiles are exact here
    summary = metrics.summarize(values)
    assert (summary.p25, summary.p50, summary.p75, summary.mean) == pytest.approx(
        (25.0, 50.0, 75.0, 50.0), abs=1e-9)
    assert summary.bands[0.25] == pytest.approx((37.5, 62.5))
    assert summary.bands[0.75] == pytest.approx((12.5, 87.5))


def test_shortest_band_finds_the_narrow_mode_of_a_skewed_sample():
    # Exponential(1): the shortest interval with share s is [0, -ln(1 - s)], whereas the
    # central one is [-ln(1 - (1-s)/2), -ln((1-s)/2)].
    rng = np.random.default_rng(2)
    values = rng.exponential(1.0, N)
    low, high = metrics.filling_band(values, 0.5, kind="shortest")
    assert low == pytest.approx(0.0, abs=1e-3)
    assert high == pytest.approx(np.log(2.0), abs=QUANTILE_TOL)
    low, high = metrics.filling_band(values, 0.5, kind="central")
    assert (low, high) == pytest.approx((-np.log(0.75), -np.log(0.25)), abs=QUANTILE_TOL * 2)
    count = np.count_nonzero((values >= low) & (values <= high))
    assert count == pytest.approx(N / 2, abs=2)


def test_control_volumes_select_and_count_particles_and_mass():
    position = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.5], [2.0, 0.0, 0.0], [0.0, 0.0, 1.5]])
    box = load(metrics.ControlVolume, {"type": "box", "min_m": [0, 0, 0], "max_m": [1, 1, 1]})
    slab = load(metrics.ControlVolume,
                {"type": "slab", "point_m": [0, 0, 1], "normal": [0, 0, 2], "thickness_m": 1.0})
    assert metrics.inside(position, box).tolist() == [True, True, False, False]
    assert metrics.inside(position, slab).tolist() == [False, False, False, True]
    mass = np.array([1.0, 2.0, 4.0, 8.0])
    frames = np.stack([position, position + [0.0, 0.0, -1.0]])
    history = metrics.volume_history(frames, mass, {"box": box, "slab": slab})
    assert history["box"]["count"].tolist() == [2, 1]
    assert history["box"]["mass_kg"].tolist() == [3.0, 8.0]
    assert history["slab"]["mass_kg"].tolist() == [8.0, 0.0]


def test_region_and_status_history_add_up():
    status = np.array([[0, 0, 2, 2], [1, 2, 2, 3]])
    region_id = np.array([[-1, -1, 0, 1], [-1, 1, 0, -1]])
    mass = np.array([1.0, 2.0, 4.0, 8.0])
    regions = metrics.region_history(status, region_id, mass, ["cup", "guide"])  # IN_REGION = 2
    assert regions["cup"]["mass_kg"].tolist() == [4.0, 4.0]
    assert regions["guide"]["count"].tolist() == [1, 1]
    by_status = metrics.status_history(status, mass)
    assert list(by_status) == ["in_bed", "in_flight", "in_region", "out_of_domain"]
    assert by_status["out_of_domain"]["mass_kg"].tolist() == [0.0, 8.0]
    assert sum(v["count"] for v in by_status.values()).tolist() == [4, 4]
    assert sum(v["mass_kg"] for v in by_status.values()).tolist() == [15.0, 15.0]


def test_empty_volume_reports_zero_count_and_bad_input_names_the_key():
    summary = metrics.summarize(np.array([]))
    assert summary.count == 0 and np.isnan(summary.p50)
    with pytest.raises(InputError, match="share"):
        metrics.filling_band(np.ones(3), 1.5)
    with pytest.raises(InputError, match="cv.max_m"):
        load(metrics.ControlVolume, {"type": "box", "min_m": [0, 0, 0], "max_m": [1, 1]}, "cv")
    with pytest.raises(InputError, match="cv: max_m"):
        load(metrics.ControlVolume, {"type": "box", "min_m": [0, 0, 0], "max_m": [1, -1, 1]}, "cv")
    with pytest.raises(InputError, match="forward"):
        metrics.flow_frame(forward=(0, 0, 1), up=(0, 0, 1))
