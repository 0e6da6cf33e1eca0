kind: dem
name: dual_rasp_free_flow_enceladus_2000rpm
description: >
  Free granular flow of the Dual-Rasp in the Enceladus (1 % g) environment (§4.3.2): two counter-rotating
  cutting heads (6 teeth, 7 mm core, 3 x 1 mm teeth, 30 mm long, 2 mm tip gap, inclined 30 deg)
  spinning at 2000 RPM and plunging at 2 mm/s for 10 mm into a settled bed of 1 mm YSZ spheres
  (75 x 75 x 30 mm, 187,500 particles) at 0.113 m/s^2, as simulated for the design of the
  guide (tables 4.30-4.32). The cutters move with constant prescribed velocities (no arm, no
  guide or cup); the analysis block gives the speed and dispersion-angle statistics of
  figure 4.43 in a control volume above the bed, ahead of the cutters (placed here; the
  dissertation does not give its volume). Teeth move upward through the gap.
reference: "dissertation §4.3.2, figure 4.43, tables 4.30-4.32 (Enceladus (1 % g): 2000 RPM, 0.113 m/s^2)"
dem:
  gravity_mps2: [0.0, 0.0, -0.113]   # table 4.30
  dt_s: auto
  duration_s: 5.0                   # 10 mm at 2 mm/s (table 4.30)
  restitution_mode: exact
  materials:
    ysz: {youngs_modulus_Pa: 1.0e+8, poisson_ratio: 0.35, density_kgm3: 3000.0}      # table 4.31
    al6061: {youngs_modulus_Pa: 6.89e+10, poisson_ratio: 0.33, density_kgm3: 2700.0}  # table 4.30
  pairs:                            # table 4.32 (YSZ)
    - {materials: [ysz, ysz], restitution: 0.5, static_friction: 0.5, rolling_friction: 0.005}
    - {materials: [ysz, al6061], restitution: 0.6424, static_friction: 0.154, rolling_friction: 0.005}
  particles:
    bed:                            # table 4.31: 75 x 75 x 30 mm, 1 mm spheres, 187,500 particles
      length_m: 0.075
      width_m: 0.075
      height_m: 0.030
      radius_m: 0.0005
      material: ysz
      wall_material: al6061
      scale: 1.0                    # --scale F multiplies this (count x F, footprint x sqrt(F))
      origin_m: [0.0, 0.0, 0.0]
      seed: 0
  walls:
    # Cutter frame: axis +z, base face at z = 0 (dem.geometry.dual_rasp_cutter), turned 120 deg
    # about y to (cos 30, 0, -sin 30): inclined 30 deg (table 4.30), free end down and forward.
    # Axes 15 mm apart in y (13 mm outer diameter + 2 mm gap), axis midpoint above x = 0, the
    # lowest tooth tip 1 mm above the bed. Spin 2000 RPM = 209.44 rad/s about the axis.
    - type: mesh
      name: cutter_left
      material: al6061
      generator: dual_rasp_cutter
      params: {core_diameter_m: 0.007, n_teeth: 6, outer_diameter_m: 0.013, tooth_thickness_m: 0.001, length_m: 0.030}
      position_m: [-0.0129904, 0.0075, 0.0516292]
      quaternion_wxyz: [0.5, 0, 0.866025, 0]
      linear_velocity_mps: [0.0, 0.0, -0.002]
      angular_velocity_radps: [-181.38, 0, 104.72]
    - type: mesh
      name: cutter_right
      material: al6061
      generator: dual_rasp_cutter
      params: {core_diameter_m: 0.007, n_teeth: 6, outer_diameter_m: 0.013, tooth_thickness_m: 0.001, length_m: 0.030}
      position_m: [-0.0129904, -0.0075, 0.0516292]
      quaternion_wxyz: [0.5, 0, 0.866025, 0]
      linear_velocity_mps: [0.0, 0.0, -0.002]
      angular_velocity_radps: [181.38, 0, -104.72]
  domain: {min_m: [-0.3, -0.3, -0.01], max_m: [0.3, 0.3, 0.5]}   # beyond: out_of_domain (lost)
output:
  interval_s: 0.1
analysis:
  flow:                             # §4.3.1.2 metrics of the thrown particles
    volume: {type: box, min_m: [0.0, -0.04, 0.035], max_m: [0.08, 0.04, 0.12]}
    forward: [1.0, 0.0, 0.0]
    up: [0.0, 0.0, 1.0]
    start_s: 0.0
