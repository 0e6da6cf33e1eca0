"""Candidate unmodelled effects: a physical model each, with parameters and prior ranges.

An effect is applied to the nominal twin as dotted overrides of the record's scenario (the same
keys as ``--set``), so a fitted effect is a scenario change a user can make:

* ``gas_drag``: ``dem.effects.gas_drag`` (Schiller–Naumann with Cunningham slip, dem/effects.py)
  with the gas and temperature of the record's conditions; the fitted parameter is the gas
  density ρ_g, set through the pressure ``p = ρ_g R T / M`` (ideal gas).
* ``cohesion``: ``dem.effects.cohesion`` (simplified JKR, particle–particle), work of
  adhesion W.
* ``rolling_resistance``: non-spherical grains roll harder; modelled as in Wensrich & Katterfeld
  (2012) by raising the EPSD2 rolling friction of every pair (eq. 4.16) by a shape parameter
  Δμ_r (≈ the eccentricity of the contact force over the radius).
* ``arm_compliance``: the gravity-scaled arm disturbances of §4.4.1 (eq. 4.31-4.32,
  twin/disturbances.py): natural frequency f_n at 1 g and stiffness scaling exponent n in
  k ∝ g^n.
* ``velocity_dependent_restitution``: viscoelastic damping (Brilliantov et al. 1996,
  /work/team/vdr_contract.md): one dissipative constant A for every contact, COR falling with
  impact speed. Available once ``dem.effects`` has the block.

``touches`` lists the probes an effect can change at all (cohesion acts only between particles,
contact effects not in free flight, the arm not in the DEM probes); the others keep their
nominal prediction. This is exact, not an approximation: the effect's force is zero there.
Whole coupled study runs (twin.gap.coupled) feel every DEM effect; the arm's only in the scoop
chain (the Dual-Rasp arm of the collection studies holds its joints, no disturbance).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable

from dem import effects as dem_effects

COUPLED = frozenset({"scoop_chain", "dual_rasp_collection"})
"""Whole coupled study runs (twin.gap.coupled): every DEM effect acts in them."""
DEM_PROBES = frozenset({"drop_restitution", "pair_restitution", "rolling_distance", "tracks",
                        "collection_ratio"}) | COUPLED


@dataclass(frozen=True)
class Parameter:
    """A fitted parameter with its prior range (uniform in log when `log`)."""

    name: str
    unit: str
    low: float
    high: float
    log: bool = True

    def from_unit(self, u: float) -> float:
        """Map u in [0, 1] onto the prior range."""
        u = min(max(u, 0.0), 1.0)
        if self.log:
            return self.low * (self.high / self.low) ** u
        return self.low + u * (self.high - self.low)

    def to_unit(self, value: float) -> float:
        """Inverse of :meth:`from_unit`."""
        if self.log:
            return math.log(value / self.low) / math.log(self.high / self.low)
        return (value - self.low) / (self.high - self.low)


@dataclass(frozen=True)
class Effect:
    """One candidate effect: parameters, the probes it touches, and its scenario overrides."""

    name: str
    doc: str
    parameters: tuple[Parameter, ...]
    touches: frozenset
    overrides: Callable[[dict, dict], list[str]]

    @property
    def available(self) -> bool:
        """Whether the twin implements the keys this effect sets."""
        if self.name == "velocity_dependent_restitution":
            names = {f.name for f in dataclasses.fields(dem_effects.EffectsConfig)}
            return "velocity_dependent_restitution" in names
        return True


def _gas_drag(raw: dict, values: dict) -> list[str]:
    current = ((raw.get("dem") or {}).get("effects") or {}).get("gas_drag") or {}
    gas = current.get("gas", "air")
    temperature = float(current.get("temperature_K", 293.15))
    pressure = (values["gas_density_kgm3"] * dem_effects.GAS_CONSTANT_JmolK * temperature /
                dem_effects.GASES[gas].molar_mass_kgmol)
    return ["dem.effects.gas_drag.enabled=true", f"dem.effects.gas_drag.pressure_Pa={pressure!r}"]


def _cohesion(raw: dict, values: dict) -> list[str]:
    return ["dem.effects.cohesion.enabled=true",
            f"dem.effects.cohesion.work_of_adhesion_Jm2={values['work_of_adhesion_Jm2']!r}"]


def _rolling(raw: dict, values: dict) -> list[str]:
    pairs = (raw.get("dem") or {}).get("pairs") or []
    return [f"dem.pairs.{i}.rolling_friction="
            f"{float(p['rolling_friction']) + values['shape_rolling_friction']!r}"
            for i, p in enumerate(pairs)]


def _arm(raw: dict, values: dict) -> list[str]:
    key = "twin.effects.disturbances"
    return [f"{key}.enabled=true", f"{key}.natural_frequency_hz={values['natural_frequency_hz']!r}",
            f"{key}.stiffness_scaling_exponent={values['stiffness_scaling_exponent']!r}"]


def _vdr(raw: dict, values: dict) -> list[str]:
    key = "dem.effects.velocity_dependent_restitution"
    return [f"{key}.enabled=true",
            f"{key}.dissipative_constant_s={values['dissipative_constant_s']!r}"]


LIBRARY = {
    e.name: e for e in (
        Effect("gas_drag", "drag of the test gas on flying grains (dem.effects.gas_drag)",
               (Parameter("gas_density_kgm3", "kg/m^3", 0.2, 2.0),), DEM_PROBES, _gas_drag),
        Effect("cohesion", "JKR adhesion between grains (dem.effects.cohesion)",
               (Parameter("work_of_adhesion_Jm2", "J/m^2", 0.02, 1.0),),
               frozenset({"pair_restitution"}) | COUPLED, _cohesion),
        Effect("rolling_resistance", "grain shape as added EPSD2 rolling friction",
               (Parameter("shape_rolling_friction", "-", 0.01, 0.1),),
               frozenset({"rolling_distance"}) | COUPLED, _rolling),
        Effect("arm_compliance", "gravity-scaled arm vibration (§4.4.1, eq. 4.31-4.32)",
               (Parameter("natural_frequency_hz", "Hz", 2.0, 7.0),
                Parameter("stiffness_scaling_exponent", "-", 0.5, 1.5, log=False)),
               frozenset({"signals", "scoop_chain"}), _arm),
        Effect("velocity_dependent_restitution",
               "viscoelastic damping: COR falls with impact speed",
               (Parameter("dissipative_constant_s", "s", 1e-6, 1e-5),),
               frozenset({"drop_restitution", "pair_restitution", "rolling_distance"}) | COUPLED,
               _vdr),
    )
}
"""The effect library, by name."""

PRIMARY = {"gas_drag": "gas_density_kgm3", "cohesion": "work_of_adhesion_Jm2",
           "rolling_resistance": "shape_rolling_friction",
           "arm_compliance": "natural_frequency_hz",
           "velocity_dependent_restitution": "dissipative_constant_s"}
"""The parameter whose recovery the selftest scores, per effect."""


def combined(a: Effect, b: Effect) -> Effect:
    """Two effects at once (parameters concatenated, overrides applied in turn)."""
    def overrides(raw: dict, values: dict) -> list[str]:
        return a.overrides(raw, values) + b.overrides(raw, values)
    return Effect(f"{a.name}+{b.name}", f"{a.doc}; {b.doc}", a.parameters + b.parameters,
                  a.touches | b.touches, overrides)
