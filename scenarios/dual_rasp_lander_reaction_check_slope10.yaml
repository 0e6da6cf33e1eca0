kind: twin
name: dual_rasp_lander_reaction_check_slope10
description: >
  dual_rasp_lander_reaction_check on a 10 deg slope (figure 2.23 design point, gamma_g = -10 deg:
  the weight pushes the lander towards -X, downhill, away from the sampling side, the worst case
  of §2.2). The terrain stays the LRF's XY plane and gravity (MuJoCo's and the DEM's, one
  vector) is tilted to (Gamma_g Delta_g)^T [0, 0, -g] (twin.mistral.weight_N), so the small
  YSZ bed lies on the slope too. The model is built in memory
  (twin.model_builders.lander_with_arm_model: models/lander3 with the Dual-Rasp arm).
reference: "dissertation §2.1.2, §2.2 (table 2.5, figure 2.23); §4.3.2 (table 4.30)"
twin:
  model:
    builder: lander_with_arm_model
    params: {legs: 3, arm: dual_rasp_arm, gravity_mps2: 0.113, slope_deg: [0.0, -10.0]}
    keyframe: home
  duration_s: 0.05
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
         params: {element_size_m: 0.004}, material: al6061}
      - {mesh: cup, body: cup_link, site: cup_mesh_site, part: collection_cup,
         params: {retention: none, element_size_m: 0.004}, material: al6061}
    footpad_geoms: [footpad1_geom, footpad2_geom, footpad3_geom]   # MISTRAL numbering
  lander_check:
    footpad_mu: 0.5                     # table 2.5 (the footpad geoms' friction)
    margin_xy: 1.0                      # table 2.5, 100 %
    margin_z: 1.0                       # table 2.5, 100 %
    kz_N: 0.0
    settle_s: 0.3                       # measured: footpad loads steady to 1e-5 N after 0.25 s
  volumes:
    cup: {mesh: cup, min_m: [-0.0465, 0.001, 0.001], max_m: [0.0465, 0.060, 0.037]}
  collection_volume: cup
dem:
  # 0.113 m/s^2 (table 4.30) on the slope: twin.model_builders.gravity_lrf(0.113, (0, -10))
  gravity_mps2: [-0.019622244076363128, 0.0, -0.11128327609037951]
  dt_s: 2.0e-6                          # 100 sub-steps per 0.2 ms MuJoCo step
  materials:
    ysz: {youngs_modulus_Pa: 1.0e+8, poisson_ratio: 0.35, density_kgm3: 3000.0}    # table 4.31
    al6061: {youngs_modulus_Pa: 6.89e+10, poisson_ratio: 0.33, density_kgm3: 2700.0}  # table 4.30
  pairs:                                # table 4.32 (YSZ)
    - {materials: [ysz, ysz], restitution: 0.5, static_friction: 0.5, rolling_friction: 0.005}
    - {materials: [ysz, al6061], restitution: 0.6424, static_friction: 0.154, rolling_friction: 0.005}
  particles:
    bed:
      # dual_rasp_sampling_enceladus's bed raised by the arm base's 1.2 m on the deck (the
      # cutters are at z = 0.0944 m at home, x 1.715 m): top 0.2 mm below the teeth
      length_m: 0.030
      width_m: 0.036
      height_m: 0.002
      radius_m: 0.0005                  # 1 mm spheres (table 4.31)
      material: ysz
      wall_material: al6061
      origin_m: [1.700, 0.0, 0.0685]
      max_settle_s: 0.05
  domain: {min_m: [1.45, -0.10, 0.06], max_m: [1.85, 0.10, 0.30]}
