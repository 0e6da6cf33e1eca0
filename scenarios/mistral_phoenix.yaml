kind: mistral
name: mistral_phoenix
description: >
  Phoenix Mars lander backhoe case (worst case: the arm pulls the lander downhill, fig. 2.15).
  Design envelope over the global slope about Y, one line per footpad friction coefficient, each
  line the worst spot of the arm workspace (fig. 2.16); the table 2.4 data points are overlaid at
  the 7 deg average slope of the landing site (fig. 2.17).
reference: "dissertation §2.1.3, tables 2.2-2.4, figures 2.15-2.17"
lander:
  legs: 3
  mass_kg: 350.0              # table 2.3
  body_side_m: 0.75           # table 2.3, D
  leg_projection_m: 0.2       # table 2.3, L_g
  cg_m: [0.0, 0.0, 1.0]       # table 2.3
  footpad_mu: 0.65            # table 2.3 range 0.65-0.93 (mu = tan(38 +- 5 deg)); low end
environment:
  gravity_mps2: 3.72          # table 2.3
  slope_deg: [0.0, 7.0]       # delta_g = 0 (table 2.3); gamma_g = 7 deg average slope [82, 83]
  local_slope_deg: [0.0, 0.0] # table 2.3
sampling:
  # Table 2.3 gives no arm base position; assumed at the LRF origin, so the workspace sector of
  # fig. 2.16 (radii 1.52-2.14 m) is centred on the lander's axis.
  arm_base_m: [0.0, 0.0]
  spot_m: [2.14, 0.0]         # design point: outer edge of the workspace, on the X axis
  beta_deg: 33.9              # table 2.3
margins:
  xy: 1.0                     # table 2.3, 100 %
  z: 1.0                      # table 2.3, 100 %
  kz_N: 0.0                   # incipient lift at zero vertical reaction (§2.1.2)
sweep:
  x: {key: environment.slope_deg.1, start: 0.0, stop: 20.0, num: 41, label: "ground slope gamma_g [deg]"}
  lines:
    - {key: lander.footpad_mu, start: 0.65, stop: 0.93, num: 3, label: "mu"}
  workspace:
    radius_m: [1.52, 2.14]    # §2.1.3: inner and outer circular sectors
    angle_deg: [-45.0, 45.0]  # §2.1.3: ends spanning 90 deg
    num_radius: 5
    num_angle: 9
  points:                     # table 2.2 forces, converted as in table 2.4
    - {name: "Dodo-Goldilocks 116-1", x: 7.0, normal_force_N: 70.0}
    - {name: "Dodo-Goldilocks 116-2", x: 7.0, normal_force_N: 75.0}
    - {name: "Stone Soup 74, 76, 85, 88", x: 7.0, force_N: 100.0}
