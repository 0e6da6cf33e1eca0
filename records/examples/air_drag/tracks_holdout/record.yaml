scenario: ../../../scenarios/gap_probe_ysz_dem.yaml
conditions: {}
provenance: 'synthetic (twin.gap.selftest): twin with a hidden effect plus noise'
tracks:
  file: tracks.csv
  position_sigma_m: 1.0e-05
