"""Collection-ratio probe for the ambient campaign of table 4.36: grain transport to the guide.

The vacuum twin flies every grain size alike, so two materials cut by the same Dual-Rasp reach
the guide in the same share; measured at 1 atm, Minex 3 (10 µm) collects about 20 % and BLC 110
(100 µm) about 45 % (§4.3.2, table 4.36). The probe compares the share of grains of two sizes
that travel ``distance_m`` from the cutter tip (the guide) in free flight through the DEM
(:func:`twin.gap.probes.fly`, with the scenario's gravity and gas effects):

* ejection speed uniform in [0.5, 1] × the tooth-tip speed (10000 RPM on the 6.5 mm tip radius of
  table 4.30: 6.8 m/s), elevation 30° ± 10° (the cutting heads' 30° inclination, table 4.30),
  azimuth ± 15° (normal spread), drawn from the seed; the same draws for both sizes;
* a grain reaches the guide when its distance from the tip attains ``distance_m`` (50 mm,
  assumed: the guide of table 4.33 sits a few centimetres from the tip) within three times the
  flight time at half the tip speed.

The observable is the ratio of the two shares (the unknown geometric share of grains the guide
redirects into the cup cancels): 1 in vacuum. It does not model impacts on the guide or the
cup, nor agglomerates; this is what it can and cannot tell.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from twin.gap.probes import TRACK_DT_S, _materials, dem_block, fly

GRAINS = 48


def transport_share(raw: dict, seed: int, diameter_m: float, density_kgm3: float,
                    distance_m: float, tip_speed_mps: float) -> float:
    """Share of ejected grains that reach `distance_m` from the tip (module docstring)."""
    rng = np.random.default_rng(seed)
    speed = tip_speed_mps * rng.uniform(0.5, 1.0, GRAINS)
    elev = np.radians(rng.normal(30.0, 10.0, GRAINS))
    azim = np.radians(rng.normal(0.0, 15.0, GRAINS))
    v0 = np.stack([speed * np.cos(elev) * np.cos(azim), speed * np.cos(elev) * np.sin(azim),
                   speed * np.sin(elev)], axis=1)
    raw = copy.deepcopy(raw)
    block = dem_block(raw)
    particle, _ = _materials(block)
    block["materials"][particle]["density_kgm3"] = density_kgm3
    flight = 3.0 * distance_m / (0.5 * tip_speed_mps)
    times = np.arange(0.0, flight + TRACK_DT_S / 2, 10 * TRACK_DT_S)
    paths = fly(raw, [np.zeros(3)] * GRAINS, list(v0), [times] * GRAINS,
                np.full(GRAINS, diameter_m))
    reached = [np.linalg.norm(p, axis=1).max() >= distance_m for p in paths]
    return float(np.mean(reached))


def collection_ratio(raw: dict, seed: int, diameter_m: float, reference_diameter_m: float,
                     density_kgm3: float = 2650.0, reference_density_kgm3: float = 2650.0,
                     distance_m: float = 0.05, tip_speed_mps: float = 6.8) -> float:
    """Transport share of the grains over that of the reference grains (1 in vacuum)."""
    ref = transport_share(raw, seed, reference_diameter_m, reference_density_kgm3, distance_m,
                          tip_speed_mps)
    share = transport_share(raw, seed, diameter_m, density_kgm3, distance_m, tip_speed_mps)
    return share / ref if ref > 0 else math.nan
