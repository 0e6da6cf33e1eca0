# The same synthetic test as scoop_0p1g_soft_arm (same run), weighed per region at the end:
# the scoop, the instrument chamber, the spill around it. Sigma: weighing 0.01 g (assumed).
# The nominal twin has no regress baseline of these masses: diagnosing it runs the chain 3 times.
scenario: scoop_sample_chain_0p1g
observables:
  mass_in_region_g:
    scoop: {value: 0.0, sigma: 0.01}
    chamber: {value: 0.260576, sigma: 0.01}
    spilled: {value: 0.238862, sigma: 0.01}
provenance: "synthetic: twin.gap.coupled.run_figures of scenarios/scoop_sample_chain_0p1g.yaml,
  working pose scoop_work, bed seed 3, 2026-12-14 18:08 UTC (runs/gap/make_records2.py): 0
  grains in the scoop, 12 in the chamber, 11 spilled, of 21.7 mg each"
