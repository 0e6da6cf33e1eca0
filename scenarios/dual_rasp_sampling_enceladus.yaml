kind: twin
name: dual_rasp_sampling_enceladus
description: >
  Dual-Rasp on the two-DOF arm at Enceladus gravity (0.113 m/s^2): counter-rotating cutters
  at 2000 RPM start plunging (2 mm/s) into a small loose YSZ bed; cuttings fly towards the
  ellipsoidal guide and the collection cup. MuJoCo and the DEM are coupled two-way every MuJoCo
  step (cutter, guide and cup loads reach the F/T sensors). Reduced size for a 1-3 minute run:
  a 30 x 36 mm loose bed (2400 spheres) whose top lies 0.2 mm below the teeth; a fast 1 mm
  approach (not in the dissertation: it only saves run time) brings the teeth into the bed,
  then the table 4.30 plunge at 2 mm/s runs until 0.08 s (the full 10 mm plunge takes 5 s;
  lengthen with --set twin.duration_s=...).
reference: "dissertation §4.3.2, tables 4.30-4.34 (Enceladus: 2000 RPM, 0.113 m/s^2); §5.6"
twin:
  model: {file: models/dual_rasp_arm/scene.xml, keyframe: home}
  duration_s: 0.08
  motions:
    - {type: spin, name: spin, joint: cutter_left, counter_joint: cutter_right,
       speed_rpm: 2000, duration_s: 6.0, ramp_s: 0.01, start_s: 0.0}   # table 4.30, Enceladus
    - {type: translate, name: approach, joint: plunge, distance_m: 0.001, speed_mps: 0.02,
       ramp_s: 0.005, start_s: 0.0}                                    # run-time shortcut
    - {type: translate, name: plunge, joint: plunge, distance_m: 0.010, speed_mps: 0.002,
       ramp_s: 0.01}                                                   # table 4.30
  hold_joints: [shoulder_yaw_joint, shoulder_pitch_joint, guide_crank_joint, door_joint]
  coupling:
    servo_frequency_hz: 200.0
    record_every: 1
    bodies:
      - {mesh: cutter_left, body: cutter_left_link, site: cutter_left_mesh_site,
         part: dual_rasp_cutter, material: al6061}
      - {mesh: cutter_right, body: cutter_right_link, site: cutter_right_mesh_site,
         part: dual_rasp_cutter, material: al6061}
      - {mesh: guide, body: guide_link, site: guide_mesh_site, part: ellipsoidal_guide,
         params: {element_size_m: 0.004}, material: al6061}    # coarser than 1 mm: run time
      - {mesh: cup, body: cup_link, site: cup_mesh_site, part: collection_cup,
         params: {retention: none, element_size_m: 0.004}, material: al6061}
  volumes:
    # cup interior (table 4.34: 61 x 95 x 37 mm outside, 1 mm walls), bounding box in the cup frame
    cup: {mesh: cup, min_m: [-0.0465, 0.001, 0.001], max_m: [0.0465, 0.060, 0.037]}
  collection_volume: cup
dem:
  gravity_mps2: [0.0, 0.0, -0.113]      # Enceladus (table 4.30)
  dt_s: 2.0e-6                          # 100 sub-steps per 0.2 ms MuJoCo step
  materials:
    ysz: {youngs_modulus_Pa: 1.0e+8, poisson_ratio: 0.35, density_kgm3: 3000.0}    # table 4.31
    al6061: {youngs_modulus_Pa: 6.89e+10, poisson_ratio: 0.33, density_kgm3: 2700.0}  # table 4.30
  pairs:                                # table 4.32 (YSZ)
    - {materials: [ysz, ysz], restitution: 0.5, static_friction: 0.5, rolling_friction: 0.005}
    - {materials: [ysz, al6061], restitution: 0.6424, static_friction: 0.154, rolling_friction: 0.005}
  particles:
    bed:
      # under the cutters (x 1.686-1.718 m, y +-13.4 mm; teeth sweep down to z -1.1262 m at
      # home); the poured column settles only briefly at 0.113 m/s^2: top at origin + 5.06 mm
      length_m: 0.030
      width_m: 0.036
      height_m: 0.002
      radius_m: 0.0005                  # 1 mm spheres (table 4.31)
      material: ysz
      wall_material: al6061
      origin_m: [1.700, 0.0, -1.1315]
      max_settle_s: 0.05
  domain: {min_m: [1.45, -0.10, -1.14], max_m: [1.85, 0.10, -0.90]}
