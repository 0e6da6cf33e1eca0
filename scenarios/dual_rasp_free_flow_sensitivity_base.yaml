kind: dem
name: dual_rasp_free_flow_sensitivity_base
description: >
  Baseline of the sensitivity analyses of §4.3.1.3: two counter-rotating Dual-Rasp cutting
  heads (6 teeth, 7 mm core, 13 mm outer diameter, 30 mm long, 2 mm gap at the tooth tips,
  inclined 45 deg) spinning at 2000 RPM and plunging at 2 mm/s for 10 mm into a settled bed of
  1 mm spheres (75 x 75 x 30 mm, 187,500 particles) at 1 g, with the baseline particle and pair
  values of table 4.5. The cutters move with constant prescribed velocities (no arm): this is
  the free granular flow that tables 4.8-4.15 characterise. Teeth move upward through the gap.
reference: "dissertation §4.3.1.3, tables 4.3, 4.4, 4.5 (baseline values)"
dem:
  gravity_mps2: [0.0, 0.0, -9.81]   # table 4.3
  dt_s: auto                        # table 4.4 used 5e-6 s; auto: 0.2 x Rayleigh step (eq. 4.21)
  duration_s: 5.0                   # 10 mm at 2 mm/s (tables 4.3, 4.4)
  restitution_mode: exact
  materials:
    particle: {youngs_modulus_Pa: 1.0e+8, poisson_ratio: 0.35, density_kgm3: 3000.0}   # table 4.5 baseline
    al6061: {youngs_modulus_Pa: 6.89e+10, poisson_ratio: 0.33, density_kgm3: 2700.0}   # table 4.3
  pairs:                            # table 4.5 baseline values
    - {materials: [particle, particle], restitution: 0.5, static_friction: 0.5, rolling_friction: 0.005}
    - {materials: [particle, al6061], restitution: 0.5, static_friction: 0.5, rolling_friction: 0.005}
  particles:
    bed:                            # table 4.5: 75 x 75 x 30 mm, 1 mm spheres, 187,500 particles
      length_m: 0.075
      width_m: 0.075
      height_m: 0.030
      radius_m: 0.0005
      material: particle
      wall_material: al6061
      scale: 1.0                    # --scale F multiplies this (count x F, footprint x sqrt(F))
      origin_m: [0.0, 0.0, 0.0]
      seed: 0
  walls:
    # Cutter frame: axis +z, base face at z = 0 (dem.geometry.dual_rasp_cutter). The axis is
    # turned 135 deg about y, to (cos 45, 0, -sin 45): inclined 45 deg, free end down and forward.
    # Axes 15 mm apart in y (13 mm outer diameter + 2 mm gap); the lowest tooth tip starts 1 mm
    # above the bed. Spin 2000 RPM = 209.44 rad/s about the axis, counter-rotating.
    - type: mesh
      name: cutter_left
      material: al6061
      generator: dual_rasp_cutter
      params: {core_diameter_m: 0.007, n_teeth: 6, outer_diameter_m: 0.013, tooth_thickness_m: 0.001, length_m: 0.030}
      position_m: [-0.0106, 0.0075, 0.0568]
      quaternion_wxyz: [0.382683, 0.0, 0.923880, 0.0]
      linear_velocity_mps: [0.0, 0.0, -0.002]
      angular_velocity_radps: [-148.096, 0.0, 148.096]
    - type: mesh
      name: cutter_right
      material: al6061
      generator: dual_rasp_cutter
      params: {core_diameter_m: 0.007, n_teeth: 6, outer_diameter_m: 0.013, tooth_thickness_m: 0.001, length_m: 0.030}
      position_m: [-0.0106, -0.0075, 0.0568]
      quaternion_wxyz: [0.382683, 0.0, 0.923880, 0.0]
      linear_velocity_mps: [0.0, 0.0, -0.002]
      angular_velocity_radps: [148.096, 0.0, -148.096]
  domain: {min_m: [-0.2, -0.2, -0.01], max_m: [0.2, 0.2, 0.4]}
output:
  interval_s: 0.1
analysis:
  flow:                             # §4.3.1.2: the thrown particles above the bed, ahead of the cutters
    volume: {type: box, min_m: [0.0, -0.04, 0.035], max_m: [0.08, 0.04, 0.12]}
    forward: [1.0, 0.0, 0.0]        # teeth leave the gap moving forward (+x) and up
    up: [0.0, 0.0, 1.0]
    start_s: 0.0
