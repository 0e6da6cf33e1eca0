kind: mistral
name: mistral_enceladus_4leg
description: >
  Potential Enceladus lander, 4 legs, worst case: the arm pushes the lander downhill (fig. 2.18;
  the sampling spot is uphill in +X between footpads 1 and 2, beta = 175 deg gives a force on the
  lander towards -X, and gamma_g < 0 turns the weight the same way). Design point: 500 kg, spot
  2 m in front, 10 deg slope (fig. 2.23); envelope over the slope with one line per
  (mu, mass, spot distance) of table 2.5.
reference: "dissertation §2.2, table 2.5, figures 2.18-2.23"
lander:
  legs: 4
  mass_kg: 500.0              # table 2.5 range 300-500 kg; fig. 2.23 design point
  body_side_m: 1.0            # table 2.5, D
  leg_projection_m: 0.5       # table 2.5, L_g
  footpad_diameter_m: 0.3     # not in table 2.5 (enters only the 4-leg footpad position); assumed
  cg_m: [0.0, 0.0, 1.0]       # table 2.5
  footpad_mu: 0.5             # table 2.5 range 0.5-1; fig. 2.23 reads about 2 N here (3 legs)
environment:
  gravity_mps2: 0.113         # table 2.5
  slope_deg: [0.0, -10.0]     # delta_g = 0 (table 2.5); gamma_g: fig. 2.23's 10 deg average slope
  local_slope_deg: [0.0, 0.0] # table 2.5
sampling:
  arm_base_m: [0.0, 0.0]      # §2.2: RARF coincident with the LRF
  spot_m: [2.0, 0.0]          # table 2.5: P_y = 0, P_x range 2-6 m; 2-m-long arm of fig. 2.23
  beta_deg: 175.0             # table 2.5
margins:
  xy: 1.0                     # table 2.5, 100 %
  z: 1.0                      # table 2.5, 100 %
  kz_N: 0.0
sweep:
  x: {key: environment.slope_deg.1, start: 0.0, stop: -20.0, num: 41, label: "ground slope gamma_g [deg]"}
  abs_x: true                 # fig. 2.21 shows the slope in absolute value
  lines:
    - {key: lander.footpad_mu, start: 0.5, stop: 1.0, num: 3, label: "mu"}
    - {key: lander.mass_kg, start: 300.0, stop: 500.0, num: 3, label: "m [kg]"}
    - {key: sampling.spot_m.0, start: 2.0, stop: 6.0, num: 3, label: "P_x [m]"}
  points:                     # readings quoted in §2.2 for 500 kg, 2 m, 10 deg (fig. 2.23, 3 legs)
    - name: "fig. 2.23, mu = 0.5: about 2 N"
      x: -10.0
      force_N: 2.0
      on_line: {lander.footpad_mu: 0.5, lander.mass_kg: 500.0, sampling.spot_m.0: 2.0}
    - name: "fig. 2.23, mu = 0.75: about 8 N"
      x: -10.0
      force_N: 8.0
      on_line: {lander.footpad_mu: 0.75, lander.mass_kg: 500.0, sampling.spot_m.0: 2.0}
