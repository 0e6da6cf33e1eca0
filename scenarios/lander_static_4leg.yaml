kind: twin
name: lander_static_4leg
description: >
  Static reaction check (issue 5): the 4-legged Enceladus lander alone (twin.model_builders
  lander_model: 500 kg, D = 1 m, L_g = 0.5 m, mu = 0.5, table 2.5) on a 10 deg slope with its
  centre of gravity moved off the axis to (0.1, -0.15, 1.0) m so that no symmetry fixes the split,
  settles on its footpads, then stands for 0.5 s while MuJoCo's footpad contact forces are set
  beside MISTRAL's reactions (eq. 2.10-2.12) and margins. 4-legged: statically indeterminate; MISTRAL closes it with equal springs (eq. 2.12),
  MuJoCo with its contact compliance, whose per-contact regularisation scales with each footpad
  body's inverse weight, so the split differs (measured 9e-4 of the weight, docs/mistral.md).
reference: "dissertation §2.1.2 (eq. 2.10-2.15), §2.2 (table 2.5)"
twin:
  model:
    builder: lander_model
    params: {legs: 4, gravity_mps2: 0.113, slope_deg: [0.0, -10.0], cg_m: [0.1, -0.15, 1.0]}
  duration_s: 0.5
  coupling:
    servo_frequency_hz: 50.0            # no servoed joints; 2 pi f dt < 0.5 with the 1 ms step
    record_every: 10
  lander_check:
    footpad_mu: 0.5                     # table 2.5
    margin_xy: 1.0                      # table 2.5, 100 %
    margin_z: 1.0                       # table 2.5, 100 %
    settle_s: 0.5                       # measured: loads steady to 1e-5 N after 0.25 s
