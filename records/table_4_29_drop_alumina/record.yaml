# Dissertation §4.3.1.5, table 4.29: COR of alumina on Al 6061-T6 from three drop heights.
# sigma: standard error of the mean; eq. 4.29 sized each campaign for a 1 % margin at 95 %
# (n = (1.96 s / 0.01)^2 with the single-drop s of figures 4.30-4.32), so s / sqrt(n) = 0.0051.
scenario: ../scenarios/gap_probe_ysz_dem.yaml
conditions: {dem.pairs.0.restitution: 0.6137, dem.pairs.0.static_friction: 0.2226}
observables:
  cor_drop_150mm: {probe: drop_restitution, drop_height_m: 0.150, value: 0.6248, sigma: 0.0051}
  cor_drop_300mm: {probe: drop_restitution, drop_height_m: 0.300, value: 0.6043, sigma: 0.0051}
  cor_drop_450mm: {probe: drop_restitution, drop_height_m: 0.450, value: 0.6120, sigma: 0.0051}
provenance: "dissertation table 4.29 (alumina), figures 4.30-4.32; nominal twin e = 0.6137 (the average), mu_s 0.2226"
