# Dissertation §4.3.2, table 4.36: YSZ (1 mm spheres, ~6000 kg/m^3) collected 1-4 % against
# 45 % for BLC 110 (100 um silica), at 1 g and 1 atm: ratio 0.056 +- 0.034 (0.025 +- 0.015
# over 0.45 +- 0.05). The dissertation blames YSZ's high restitution (chaotic flow).
scenario: ../scenarios/gap_probe_ysz_dem.yaml
conditions:
  dem.effects.gas_drag.gas: air
  dem.effects.gas_drag.pressure_Pa: 101325.0
  dem.effects.gas_drag.temperature_K: 293.15
observables:
  collection_ratio_ysz_blc110:
    probe: collection_ratio
    diameter_m: 1.0e-3
    reference_diameter_m: 1.0e-4
    density_kgm3: 6000.0
    reference_density_kgm3: 2650.0
    value: 0.056
    sigma: 0.034
provenance: "dissertation table 4.36 (1-4 % vs 45 %), table 4.35 (grain sizes), table 4.28 (YSZ density)"
