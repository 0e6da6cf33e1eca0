"""Virtual measurements of §4.3.1.5: drop test (eq. 4.30), inclined plane (eq. 4.28), eq. 4.29."""

import math

import numpy as np
import pytest

from dem import experiments



@pytest.mark.parametrize("material", ["ysz", "alumina"])
@pytest.mark.parametrize("drop_height_m", [0.150, 0.300, 0.450])
def test_drop_test_recovers_table_4_29_cor(material, drop_height_m):
    # Exact restitution mode: the damping is calibrated so a binary impact rebounds with the
    # input e; the virtual camera (last sample before / first after the contact, dt = t_c/100)
    # adds < 0.1 % (gravity over the contact: g t_c / v ~ 2e-4). Target of issue 3: 1 %.
    cor = experiments.TABLE_4_29[material][1][drop_height_m]
    result = experiments.drop_test(cor, drop_height_m, material,
                                   experiments.TABLE_4_29[material][0])
    assert result.restitution == pytest.approx(cor, rel=0.01)
    assert result.speed_in_mps == pytest.approx(math.sqrt(2 * 9.81 * drop_height_m), rel=1e-3)


def test_drop_test_at_the_liggghts_step_stays_near_the_input():
    # At the LIGGGHTS deck's dt = 5e-6 s the 1 mm, 0.1 GPa sphere's contact lasts only ~7 steps,
    # where a single impact's COR depends on where the steps fall (dem.materials). Measured over
    # the six drops of table 4.29: exact -0.75..+1.09 %, tsuji (eq. 4.9, as LIGGGHTS) -5.9..+4.7 %.
    # Bars: 1.5 % for each exact drop, and exact at least 3x closer than tsuji on average.
    exact, tsuji = [], []
    for material, (mu, table, _) in experiments.TABLE_4_29.items():
        for height, cor in table.items():
            for mode, errors in (("exact", exact), ("tsuji", tsuji)):
                result = experiments.drop_test(cor, height, material, mu, dt_s=5e-6,
                                               restitution_mode=mode)
                errors.append(abs(result.restitution / cor - 1))
    assert max(exact) < 0.015
    assert 3 * np.mean(exact) < np.mean(tsuji)


def test_rebound_restitution_of_a_sampled_bounce():
    z = np.array([1.2, 1.1, 0.9, 0.8, 0.95, 1.05, 1.2])
    vz = np.array([-2.0, -2.0, -1.0, 0.0, 1.0, 1.5, 1.4])
    assert experiments.rebound_restitution(z, vz, 1.0) == (0.75, 2.0, 1.5)
    with pytest.raises(ValueError):
        experiments.rebound_restitution(z[:4], vz[:4], 1.0)


@pytest.mark.parametrize("material", ["ysz", "alumina"])
def test_inclined_plane_recovers_table_4_29_friction(material):
    # Bisection down to a 0.05 degree bracket: μs = tan θ is then known to
    # 0.05° x sec²θ x π/180 ≈ 8e-4 (0.5 % of 0.154). The true critical angle atan(μs) must lie
    # in the final bracket (the sticking angle below, the sliding one above).
    mu = experiments.TABLE_4_29[material][0]
    result = experiments.inclined_plane_test(mu, material, tolerance_deg=0.05)
    assert result.resolution < 1e-3
    assert result.angle_lo_deg <= math.degrees(math.atan(mu)) <= result.angle_hi_deg
    assert result.static_friction == pytest.approx(mu, abs=result.resolution)


def test_sample_size_eq_4_29_matches_the_dissertation():
    # §4.3.1.5: Z = 1.96, E_r = 0.01. Friction pilot σ 0.0088 (YSZ) and 0.0066 (alumina) give
    # n0 = 3 and 2. The COR pilots' n0 are printed as 50, 71, 32 (YSZ) and 47, 36, 51 (alumina);
    # (Zσ/E_r)² from the printed σ is 50.3, 70.4, 31.6, 46.5, 36.4, 50.6, so the text rounds
    # some up and some to nearest: the unrounded value must be within 1 of each printed figure,
    # and the function (which rounds up, the conservative rule) within 1 as well.
    assert experiments.sample_size(0.0088, 0.01) == 3
    assert experiments.sample_size(0.0066, 0.01) == 2
    printed = {0.0362: 50, 0.0428: 71, 0.0287: 32, 0.0348: 47, 0.0308: 36, 0.0363: 51}
    for sigma, n0 in printed.items():
        assert abs((1.96 * sigma / 0.01) ** 2 - n0) < 1
        assert 0 <= experiments.sample_size(sigma, 0.01) - n0 <= 1
