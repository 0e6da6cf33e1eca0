# Synthetic test of the ci scoop sample chain at 0.1 g by the nominal twin itself, on a bed the
# regress baseline has not seen (seed 3): the diagnosis should find no significant gap.
# Values are the run's grain counts; the sigmas are assumed: shares 0.02, weighing 0.01 g.
scenario: scoop_sample_chain_0p1g
observables:
  collection_efficiency: {value: 0.368854, sigma: 0.02}
  collected_mass_g: {value: 0.499438, sigma: 0.01}
  loss_by_phase:
    ascend: {value: 0.0, sigma: 0.02}
    move_to_lander: {value: 0.0, sigma: 0.02}
    deposit: {value: 0.0, sigma: 0.02}
provenance: "synthetic: twin.gap.coupled.run_figures of scenarios/scoop_sample_chain_0p1g.yaml
  (nominal, working pose scoop_work, deploy at 0.669 deg/s), bed seed 3, 2026-12-14 18:07 UTC
  (runs/lead/seed_check.py, the same call as runs/gap/make_records2.py; 107 CPU-s): 23 sample
  grains, all delivered"
