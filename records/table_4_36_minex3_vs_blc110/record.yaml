# Dissertation §4.3.2, tables 4.35-4.36: ambient (1 g, 1 atm air) collection campaign.
# Minex 3 (silica, 10 um) collected about 20 %, BLC 110 (silica, 100 um) about 45 %; "about":
# +-0.05 on each is assumed, so the ratio is 0.44 +- 0.12. The twin is the vacuum nominal
# (gas drag off); the conditions give the gas the test ran in, for the gas_drag effect to use.
scenario: ../scenarios/gap_probe_ysz_dem.yaml
conditions:
  dem.effects.gas_drag.gas: air
  dem.effects.gas_drag.pressure_Pa: 101325.0
  dem.effects.gas_drag.temperature_K: 293.15
observables:
  collection_ratio_minex3_blc110:
    probe: collection_ratio
    diameter_m: 1.0e-5
    reference_diameter_m: 1.0e-4
    density_kgm3: 2650.0
    reference_density_kgm3: 2650.0
    value: 0.444
    sigma: 0.12
provenance: "dissertation table 4.36 (collection efficiency 20 % vs 45 %), table 4.35 (grain sizes), §4.3.2 text"
