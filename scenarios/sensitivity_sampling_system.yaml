kind: sweep
name: sensitivity_sampling_system
description: >
  Sensitivity of the Dual-Rasp granular flow to the seven cutting-head parameters (§4.3.1.4):
  seven one-at-a-time sets of three values around the table 4.17 baseline, 21 runs of which 15
  are unique, scored with FOM_1 and FOM_2 (eq. 4.23-4.25, 4.27) into tables in the form of
  4.23-4.26. Geometry changes keep the 2 mm tip gap, the 1 mm start clearance above the bed
  and the axis midpoint where the base scenario has them; the plunge always covers 10 mm.
reference: "dissertation §4.3.1.4, tables 4.16-4.19 (matrix), 4.20-4.26 (results), eq. 4.23-4.27"
sweep:
  base: dual_rasp_free_flow_sensitivity_base.yaml   # table 4.16 values = table 4.5 baselines
  one_at_a_time:                     # table 4.17 (values in the table's units, x)
    - code: AT
      label: "Number of teeth (N_t)"
      set: {dem.walls.0.params.n_teeth: "x", dem.walls.1.params.n_teeth: "x"}
      values: [2, 4, 6]
      baseline: 6                    # table 4.17 (table 4.19 marks 2; the base of table 4.3 has 6)
    - code: BT
      label: "Length (L_t) [mm]"     # free end kept in place: the base face moves back
      set:
        dem.walls.0.params.length_m: "x / 1000"
        dem.walls.1.params.length_m: "x / 1000"
        dem.walls.0.position_m.0: "0.0106 - x / 1000 * cos(radians(45))"
        dem.walls.1.position_m.0: "0.0106 - x / 1000 * cos(radians(45))"
        dem.walls.0.position_m.2: "0.0356 + x / 1000 * sin(radians(45))"
        dem.walls.1.position_m.2: "0.0356 + x / 1000 * sin(radians(45))"
      values: [30, 40, 50]
      baseline: 30
    - code: CT
      label: "Outer diameter (O_t) [mm]"   # tip gap 2 mm and lowest tip 1 mm above the bed kept
      set:
        dem.walls.0.params.outer_diameter_m: "x / 1000"
        dem.walls.1.params.outer_diameter_m: "x / 1000"
        dem.walls.0.position_m.1: "(x / 2 + 1) / 1000"
        dem.walls.1.position_m.1: "-(x / 2 + 1) / 1000"
        dem.walls.0.position_m.2: "0.031 + 0.030 * sin(radians(45)) + x / 2000 * cos(radians(45))"
        dem.walls.1.position_m.2: "0.031 + 0.030 * sin(radians(45)) + x / 2000 * cos(radians(45))"
      values: [13, 15, 17]
      baseline: 13
    - code: DT
      label: "Gap between cutting heads (G_t) [mm]"
      set: {dem.walls.0.position_m.1: "(6.5 + x / 2) / 1000", dem.walls.1.position_m.1: "-(6.5 + x / 2) / 1000"}
      values: [2, 6, 10]
      baseline: 2
    - code: ET
      label: "Inclination wrt horizontal (I_t) [deg]"   # axis midpoint kept, lowest tip 1 mm above bed
      set:
        dem.walls.0.quaternion_wxyz.0: "cos(radians(90 + x) / 2)"
        dem.walls.1.quaternion_wxyz.0: "cos(radians(90 + x) / 2)"
        dem.walls.0.quaternion_wxyz.2: "sin(radians(90 + x) / 2)"
        dem.walls.1.quaternion_wxyz.2: "sin(radians(90 + x) / 2)"
        dem.walls.0.position_m.0: "-0.015 * cos(radians(x))"
        dem.walls.1.position_m.0: "-0.015 * cos(radians(x))"
        dem.walls.0.position_m.2: "0.031 + 0.030 * sin(radians(x)) + 0.0065 * cos(radians(x))"
        dem.walls.1.position_m.2: "0.031 + 0.030 * sin(radians(x)) + 0.0065 * cos(radians(x))"
        dem.walls.0.angular_velocity_radps.0: "-2000 * pi / 30 * cos(radians(x))"
        dem.walls.0.angular_velocity_radps.2: "2000 * pi / 30 * sin(radians(x))"
        dem.walls.1.angular_velocity_radps.0: "2000 * pi / 30 * cos(radians(x))"
        dem.walls.1.angular_velocity_radps.2: "-2000 * pi / 30 * sin(radians(x))"
      values: [20, 45, 70]
      baseline: 45
    - code: FT
      label: "Vertical (plunging) velocity (V_t) [mm/s]"  # 10 mm plunge: duration 10 / x s
      set:
        dem.walls.0.linear_velocity_mps.2: "-x / 1000"
        dem.walls.1.linear_velocity_mps.2: "-x / 1000"
        dem.duration_s: "10 / x"
      values: [2, 3, 4]
      baseline: 2
    - code: GT
      label: "Rotational velocity (R_t) [RPM]"
      set:
        dem.walls.0.angular_velocity_radps.0: "-x * pi / 30 * cos(radians(45))"
        dem.walls.0.angular_velocity_radps.2: "x * pi / 30 * sin(radians(45))"
        dem.walls.1.angular_velocity_radps.0: "x * pi / 30 * cos(radians(45))"
        dem.walls.1.angular_velocity_radps.2: "-x * pi / 30 * sin(radians(45))"
      values: [2000, 6000, 10000]
      baseline: 2000
  metrics:                           # §4.3.1.2 analysis metrics from each run's results.json
    - name: velocity magnitude
      kind: velocity
      statistics: {average: flow.speed_mps.mean, p25: flow.speed_mps.p25, p50: flow.speed_mps.p50, p75: flow.speed_mps.p75}
    - name: elevation angle
      kind: angle
      statistics: {average: flow.elevation_deg.mean, p25: flow.elevation_deg.p25, p50: flow.elevation_deg.p50, p75: flow.elevation_deg.p75}
    - name: azimuth angle
      kind: angle
      statistics: {average: flow.azimuth_deg.mean, p25: flow.azimuth_deg.p25, p50: flow.azimuth_deg.p50, p75: flow.azimuth_deg.p75}
  scoring:
    weights: [1.0, 1.0, 1.0]         # FOM_3 absent (0) but W_3 = 1 kept: tables 4.23-4.26 peak at 0.67
    global_statistic: average
