kind: dem
name: inclined_plane_alumina
description: >
  Inclined-plane test of a 1 mm alumina sphere on an Al 6061-T6 plate (eq. 4.28, mu_s = tan theta
  at incipient sliding). As in figure 4.18 the sphere is glued to the particle plate, so it
  slides without rolling (rolling friction 1 holds it up to tan theta = 1). The particle has the
  elastic values the DEM of §4.3.2 simulates (table 4.31); tan theta does not depend on them.
  The experiment tilts gravity and bisects the angle; the measured mu_s should equal the input 0.2226.
reference: "dissertation §4.3.1.5, eq. 4.28 (alumina: mu_s = 0.2226); particles as simulated, table 4.31"
dem:
  gravity_mps2: [0.0, 0.0, -9.81]   # the plate at rest; the experiment tilts it
  dt_s: auto
  duration_s: 1.0e-3
  restitution_mode: exact
  materials:
    alumina: {youngs_modulus_Pa: 1.0e+8, poisson_ratio: 0.35, density_kgm3: 3000.0}  # as simulated in §4.3.2 (table 4.31)
    al6061: {youngs_modulus_Pa: 6.89e+10, poisson_ratio: 0.33, density_kgm3: 2700.0}  # table 4.3
  pairs:
    # mu_s: §4.3.1.5 measurement; e: table 4.29 average; mu_r = 1: the glued sphere cannot roll
    - {materials: [alumina, al6061], restitution: 0.6137, static_friction: 0.2226, rolling_friction: 1.0}
    - {materials: [alumina, alumina], restitution: 0.6137, static_friction: 0.2226, rolling_friction: 1.0}  # unused: one sphere
  particles:
    explicit:
      - {material: alumina, radius_m: 0.0005, position_m: [0.0, 0.0, 0.0005]}
  walls:
    - {type: plane, name: tool_plate, point_m: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0], material: al6061}
output:
  interval_s: 1.0e-4
experiment:
  type: inclined_plane
  max_angle_deg: 45.0
  tolerance_deg: 0.02               # bracket of tan theta: about 3.6e-4 at 9 deg
