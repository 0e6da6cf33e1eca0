kind: sweep
name: sensitivity_dem_parameters
description: >
  Sensitivity of the Dual-Rasp granular flow to the nine DEM parameters (§4.3.1.3): nine
  one-at-a-time sets of three values around the table 4.5 baseline, 27 runs of which 19 are
  unique (every set's baseline is the same run), scored with the delta-values and figures of
  merit of eq. 4.23-4.27 into tables in the form of 4.12-4.15.
reference: "dissertation §4.3.1.3, tables 4.5-4.7 (matrix), 4.8-4.15 (results), eq. 4.23-4.27"
sweep:
  base: dual_rasp_free_flow_sensitivity_base.yaml
  one_at_a_time:                     # table 4.7; np: table 4.11 (FOM_3, eq. 4.26)
    - {code: AS, label: "Particle Young's modulus (E_p)", field: dem.materials.particle.youngs_modulus_Pa, values: [1.0e+8, 1.0e+9, 1.0e+10], np: 8}
    - {code: BS, label: "Particle Poisson's ratio (nu_p)", field: dem.materials.particle.poisson_ratio, values: [0.15, 0.25, 0.35], np: 0}
    - {code: CS, label: "Particle density (rho_p)", field: dem.materials.particle.density_kgm3, values: [900.0, 3000.0, 6000.0], np: 2}
    - {code: DS, label: "pp coeff. static friction (mu_s,pp)", field: dem.pairs.0.static_friction, values: [0.1, 0.5, 1.0], np: 5}
    - {code: ES, label: "pp coeff. restitution (e_pp)", field: dem.pairs.0.restitution, values: [0.1, 0.5, 0.9], np: 6}
    - {code: FS, label: "pp coeff. rolling friction (mu_r,pp)", field: dem.pairs.0.rolling_friction, values: [0.005, 0.1, 0.3], np: 2}
    - {code: GS, label: "pt coeff. static friction (mu_s,pt)", field: dem.pairs.1.static_friction, values: [0.1, 0.5, 1.0], np: 16}
    - {code: HS, label: "pt coeff. restitution (e_pt)", field: dem.pairs.1.restitution, values: [0.1, 0.5, 0.9], np: 14}
    - {code: MS, label: "pt coeff. rolling friction (mu_r,pt)", field: dem.pairs.1.rolling_friction, values: [0.005, 0.1, 0.3], np: 5}
  metrics:                           # §4.3.1.2 analysis metrics from each run's results.json
    - name: velocity magnitude
      kind: velocity                 # FOM_2a, eq. 4.24 (m/s)
      statistics: {average: flow.speed_mps.mean, p25: flow.speed_mps.p25, p50: flow.speed_mps.p50, p75: flow.speed_mps.p75}
    - name: elevation angle
      kind: angle                    # FOM_2b, eq. 4.25 (deg)
      statistics: {average: flow.elevation_deg.mean, p25: flow.elevation_deg.p25, p50: flow.elevation_deg.p50, p75: flow.elevation_deg.p75}
    - name: azimuth angle
      kind: angle
      statistics: {average: flow.azimuth_deg.mean, p25: flow.azimuth_deg.p25, p50: flow.azimuth_deg.p50, p75: flow.azimuth_deg.p75}
  scoring:
    weights: [1.0, 1.0, 1.0]         # eq. 4.27: all FOMs of equal merit
    global_statistic: average        # table 4.15 uses the average of each metric
