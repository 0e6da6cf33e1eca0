kind: dem
name: gap_probe_ysz_dem
description: >
  The 1 mm YSZ grain of the DEM of the sample collection system (tables 4.31-4.32: E 0.1 GPa,
  nu 0.35, 3000 kg/m^3; pt e 0.6424, mu_s 0.154, mu_r 0.005; pp e 0.5, mu_s 0.5, mu_r 0.005) on an
  Al 6061-T6 plate (table 4.30), at 1 g in vacuum (no effects on). The gap probes (twin.gap.probes)
  take the particle material, radius and plate from here and set up drops, pair impacts, rolling
  and track replays themselves.
reference: "dissertation tables 4.29-4.32, eq. 4.30, §4.3.1.5"
dem:
  gravity_mps2: [0.0, 0.0, -9.81]
  dt_s: auto
  duration_s: 1.0e-3
  restitution_mode: exact
  materials:
    ysz: {youngs_modulus_Pa: 1.0e+8, poisson_ratio: 0.35, density_kgm3: 3000.0}
    al6061: {youngs_modulus_Pa: 6.89e+10, poisson_ratio: 0.33, density_kgm3: 2700.0}
  pairs:
    - {materials: [ysz, al6061], restitution: 0.6424, static_friction: 0.154, rolling_friction: 0.005}
    - {materials: [ysz, ysz], restitution: 0.5, static_friction: 0.5, rolling_friction: 0.005}
  particles:
    explicit:
      - {material: ysz, radius_m: 0.0005, position_m: [0.0, 0.0, 0.0006], velocity_mps: [0.0, 0.0, -1.0]}
  walls:
    - {type: plane, name: plate, point_m: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0], material: al6061}
