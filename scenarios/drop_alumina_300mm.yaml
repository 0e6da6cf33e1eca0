kind: dem
name: drop_alumina_300mm
description: >
  Drop test of one 1 mm alumina sphere on an Al 6061-T6 plate from 300 mm (eq. 4.30,
  e = v'/v). The free fall is not simulated: the sphere starts 0.1 mm above the
  plate with the speed it has there, sqrt(2 g (h - 0.1 mm)) = 2.4257 m/s (air drag
  neglected), so it hits at sqrt(2 g h). The realised COR should equal the input 0.6043.
reference: "dissertation §4.3.1.5, table 4.29 (alumina, 300 mm), eq. 4.30; properties table 4.28"
dem:
  gravity_mps2: [0.0, 0.0, -9.81]
  dt_s: auto
  duration_s: 3.0e-4          # fall through the gap, contact (~10 us) and the rebound
  restitution_mode: exact     # realised normal COR equals the input e
  materials:
    alumina: {youngs_modulus_Pa: 3.750e+11, poisson_ratio: 0.27, density_kgm3: 3900.0}  # table 4.28: 370-380 GPa, 0.25-0.3, 3.8-3.98 g/cm^3 (mid-range)
    al6061: {youngs_modulus_Pa: 6.89e+10, poisson_ratio: 0.33, density_kgm3: 2700.0}  # table 4.3
  pairs:
    # e: table 4.29 (300 mm); mu_s: inclined-plane value of §4.3.1.5; mu_r: table 4.5 baseline
    - {materials: [alumina, al6061], restitution: 0.6043, static_friction: 0.2226, rolling_friction: 0.005}
    - {materials: [alumina, alumina], restitution: 0.6043, static_friction: 0.2226, rolling_friction: 0.005}
  particles:
    explicit:
      - {material: alumina, radius_m: 0.0005, position_m: [0.0, 0.0, 0.0006], velocity_mps: [0.0, 0.0, -2.425704]}
  walls:
    - {type: plane, name: tool_plate, point_m: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0], material: al6061}
output:
  interval_s: 1.0e-6
experiment:
  type: drop_test            # e = v'/v of the first bounce (eq. 4.30) into results.json
