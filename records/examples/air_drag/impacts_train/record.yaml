scenario: ../../../scenarios/gap_probe_ysz_dem.yaml
conditions: {}
provenance: 'synthetic (twin.gap.selftest): twin with a hidden effect plus noise'
observables:
  cor_drop_150mm:
    probe: drop_restitution
    drop_height_m: 0.15
    value: 0.6439567025943124
    sigma: 0.005
  cor_drop_300mm:
    probe: drop_restitution
    drop_height_m: 0.3
    value: 0.6372340899442883
    sigma: 0.005
  cor_drop_450mm:
    probe: drop_restitution
    drop_height_m: 0.45
    value: 0.6461938675923101
    sigma: 0.005
  cor_pair_0p05mps:
    probe: pair_restitution
    speed_mps: 0.05
    value: 0.5047943539110847
    sigma: 0.005
  cor_pair_0p5mps:
    probe: pair_restitution
    speed_mps: 0.5
    value: 0.4903302306603136
    sigma: 0.005
