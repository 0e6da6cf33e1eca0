"""The collection cup's cavity and its retention rule (twin.cup_retention, §4.3.2, table 4.34)."""

import math

import numpy as np
import pytest

from twin.cup_retention import CupCavity


def test_cup_cavity_is_the_semi_ellipse_of_table_4_34():
    # Cup frame: x across the 95 mm width, y from the flat wall to the 61 mm apex, z up to the
    # 37 mm inlet; 1 mm walls.
    points = np.array([
        [0.0, 0.030, 0.020],     # middle of the cavity: inside
        [0.0, 0.0595, 0.020],    # 0.5 mm short of the inner apex: inside
        [0.0, 0.0605, 0.020],    # in the apex wall: outside
        [0.046, 0.0015, 0.020],  # corner by the flat wall: inside
        [0.046, 0.030, 0.020],   # beyond the arc at mid length: outside
        [0.0, 0.030, 0.0375],    # above the inlet: outside
        [0.0, 0.030, 0.0005],    # in the floor: outside
    ])
    assert CupCavity().contains(points).tolist() == [True, True, False, True, False, False, False]


def test_a_grain_is_retained_below_the_energy_that_lifts_it_over_the_inlet_rim():
    # The cup of the model: inlet inclined 40° (table 4.33), its flat wall down, so "up" in the
    # cup frame is (0, sin 40°, cos 40°) and the lowest rim points are the corners (±46.5, 1,
    # 37) mm: h_rim = 1 mm sin 40° + 37 mm cos 40° = 28.99 mm. A grain of r = 0.6 mm in the
    # lowest corner of the cavity, (0, 1.6, 1.6) mm, lies Δh = h_rim - 1.6 mm (sin + cos) below
    # it; it cannot leave while ½ v² + ⅕ r² ω² < g Δh.
    up = np.array([0.0, math.sin(math.radians(40.0)), math.cos(math.radians(40.0))])
    h_rim = 0.001 * up[1] + 0.037 * up[2]
    assert float((CupCavity().inlet_rim_m @ up).min()) == pytest.approx(h_rim, abs=1e-9)
    r = 0.0006
    corner = np.array([0.0, 0.0016, 0.0016])
    rise = h_rim - corner @ up
    high = np.array([0.0, 0.055, 0.030])  # near the apex, 29 mm above the lowest rim point
    for g in (9.81, 0.113):  # the same rule at both gravities, velocities scaled by sqrt(g)
        lift = math.sqrt(2.0 * g * rise)
        spin = math.sqrt(g * rise / 0.2) / r  # spin energy ⅕ r² ω² = g Δh
        v = np.zeros((7, 3))
        w = np.zeros((7, 3))
        v[1, 0], v[2, 2], v[3, 1] = 0.99 * lift, 1.01 * lift, -1.01 * lift  # any direction
        w[4, 0], w[5, 2] = 0.99 * spin, 1.01 * spin
        # both halves of the energy: each alone holds, together they exceed g Δh (0.6 + 0.6)
        v[6, 0], w[6, 1] = math.sqrt(0.6) * lift, math.sqrt(0.6) * spin
        local = np.tile(corner, (7, 1))
        kept = CupCavity().cannot_leave(local, v, w, np.full(7, r), up, g)
        assert kept.tolist() == [True, True, False, False, True, False, False], g
        # above the lowest rim point nothing holds a grain, even at rest; at zero g nothing does
        rest, radius = np.zeros((1, 3)), np.array([r])
        assert not CupCavity().cannot_leave(high[None], rest, rest, radius, up, g)[0]
        assert not CupCavity().cannot_leave(corner[None], rest, rest, radius, up, 0.0)[0]


def test_the_cavity_follows_the_cup_part_parameters():
    # A cup built 20 % longer has its apex 20 % further: the point 0.5 mm beyond the table
    # 4.34 cavity's inner apex is inside it; unknown builder keys (retention, mesh size) do not
    # change the cavity.
    point = np.array([[0.0, 0.0605, 0.020]])
    assert not CupCavity().contains(point)[0]
    longer = CupCavity.of_part({"length_m": 0.061 * 1.2, "retention": "grid",
                                "element_size_m": 0.004})
    assert longer.contains(point)[0]
    assert (longer.width_m, longer.height_m) == (CupCavity().width_m, CupCavity().height_m)


def test_the_sampled_inlet_rim_finds_the_lowest_point_within_its_stated_bound():
    # Any "up" direction (a cup turned any way): the lowest of the 721 rim points lies above
    # the true lowest arc point by at most R (1 - cos 0.125°), R <= the 59 mm inner semi-axis
    # (0.14 µm); the true one from 200001 arc points (error ~ 59 mm (π/400000)² / 8, 4e-13 m).
    cup = CupCavity()
    t, a_in, b_in = cup.semi_axes_m()
    angle = np.linspace(0.0, math.pi, 200001)
    dense = np.stack([a_in * np.cos(angle), t + b_in * np.sin(angle),
                      np.full(angle.size, cup.height_m)], axis=1)
    bound = max(a_in, b_in) * (1.0 - math.cos(math.radians(0.125)))
    rng = np.random.default_rng(0)
    for up in rng.normal(size=(50, 3)):
        up /= np.linalg.norm(up)
        gap = float((cup.inlet_rim_m @ up).min() - (dense @ up).min())
        assert -1e-12 <= gap <= bound + 1e-12
