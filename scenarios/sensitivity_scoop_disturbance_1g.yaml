kind: sweep
name: sensitivity_scoop_disturbance_1g
description: >
  What the dissertation leaves open in the arm disturbance of eq. 4.31 (§4.4.1), on the 1 g ci
  scoop chain, one at a time: the phase φ of every line (the twin: π on all four) and the ramp of
  the trapezoidal envelopes (the twin: 0.5 s). 6 unique points, each a whole chain (about
  2 CPU-min); figures the chain's loss shares (twin regress's figures). The bed seed is
  sweep.seed (`--set sweep.seed=1`). Results: docs/studies.md, "What the disturbance leaves open".
reference: "dissertation §4.4.1-4.4.2, eq. 4.31, tables 4.37-4.41 (case study 1, total loss < 5 %)"
sweep:
  base: scoop_sample_chain_1g_ci.yaml
  runner: scoop_chain                # twin.studies.run_scoop_chain: the bed seeded by sweep.seed
  seed: 0
  one_at_a_time:
    - code: PH
      label: "Phase of every disturbance line (phi) [rad]"
      set:
        twin.effects.disturbances.phases.scooping.phase_rad: "x"
        twin.effects.disturbances.phases.ascend.phase_rad: "x"
        twin.effects.disturbances.phases.move_to_lander.phase_rad: "x"
        twin.effects.disturbances.phases.deposit.phase_rad: "x"
      values: [0.0, 1.5707963267948966, 3.141592653589793, 4.71238898038469]
      baseline: 3.141592653589793    # the twin's phase
    - code: RA
      label: "Envelope ramp [s]"
      field: twin.effects.disturbances.envelope_ramp_s
      values: [0.05, 0.5, 2.0]
      baseline: 0.5                  # the twin's ramp
  metrics:                           # from each point's results (twin.studies.regression_figures)
    - name: loss
      kind: other
      statistics: {total: total_loss_pct, ascend: loss_ascend_pct, move_to_lander: loss_move_to_lander_pct, deposit: loss_deposit_pct}
    - name: sample
      kind: other
      statistics: {grains: sample_particles, delivered: delivered_pct}
  scoring:
    global_statistic: total
