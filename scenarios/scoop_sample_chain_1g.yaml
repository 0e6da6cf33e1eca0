kind: twin
name: scoop_sample_chain_1g
description: >
  Ultrasonic scoop on IBARM through the sample-chain steps of table 4.38 (scooping 17 deg at
  2.5 deg/s on the 10 cm radius, ascend 40 mm at 10 mm/s, move to lander 40 mm at 10 mm/s,
  deposit 40 deg at 5 deg/s) with the arm disturbances of table 4.41 scaled to 1 g (case study 1)
  (§4.4.1). MuJoCo only: the wrist and base F/T sensors and the scoop site trajectory are
  recorded; the DEM half (table 4.39 bed, 29 s at a 2-5 us step) is a multi-hour job and is not
  part of this preset. Ascend and move to lander are arcs of the shoulder pitch and yaw joints
  with the commanded length and speed at the 0.84 m / 0.87 m reach (IBARM has no Cartesian
  axis), so their paths are arcs, not straight lines.
reference: "dissertation §4.4, §4.4.1-4.4.2, tables 4.37, 4.38, 4.41, eq. 4.31-4.32"
twin:
  model: {file: models/ultrasonic_scoop/scene.xml, keyframe: home}
  gravity_mps2: [0.0, 0.0, -9.81]
  motions:
    - {type: rotate, name: deploy, joint: scoop_wrist, angle_deg: -8.5, rate_degps: 5.0}
    - {type: rotate, name: scooping, joint: scoop_wrist, angle_deg: 17.0, rate_degps: 2.5}
    # 40 mm at 10 mm/s on the 0.84 m horizontal reach of the shoulder: 2.73 deg at 0.682 deg/s
    - {type: rotate, name: ascend, joint: shoulder_pitch, angle_deg: -2.73, rate_degps: 0.682}
    # 40 mm at 10 mm/s on the 0.87 m reach of the scoop from the yaw axis: 2.63 deg at 0.657 deg/s
    - {type: rotate, name: move_to_lander, joint: shoulder_yaw, angle_deg: 2.63, rate_degps: 0.657}
    - {type: rotate, name: deposit, joint: scoop_wrist, angle_deg: 40.0, rate_degps: 5.0}
  hold_joints: [elbow_joint]
  effects:
    disturbances:
      enabled: true                       # table 4.41 per phase (default), IBARM 3.5 Hz
      site: scoop_site
      joints: [shoulder_pitch_joint, elbow_joint, scoop_wrist_joint]
  coupling:
    mujoco_timestep_s: 0.0005             # 2 pi 100 Hz dt = 0.31 < 0.5 (servo stability)
    servo_frequency_hz: 100.0             # 9x the highest disturbance line (11 Hz)
    record_every: 10
