# CoGiRo: the LIRMM/Tecnalia 8-cable suspended (crane-like) parallel robot. It has a rigid 6-DOF
# platform (redundancy 2) and an aluminium frame of 15.24 m x 11.24 m x 5.93 m (ANR project
# CoGiRo, 2010-2013).
# Sources:
#   - Geometry, platform and cables: CASPR, github.com/darwinlau/CASPR,
#     data/model_config/models/SCDM/spatial_manipulators/CoGiRo/CoGiRo_cables.xml (cable exit
#     points A_i and platform attachment points B_i), .../CoGiRo/CoGiRo_bodies.xml (mass and
#     centre of mass), and .../CoGiRo/CoGiRo_description.pdf ("Cable-Suspended Parallel Robot
#     CoGiRo", LIRMM, May 23, 2016, Table I, laser-tracker measurements of November 2015).
#   - The cable layout is the one selected in M. Gouttefarde, J.-F. Collard, N. Riehl,
#     C. Baradat, "Geometry selection of a redundantly actuated cable-suspended parallel robot",
#     IEEE Trans. on Robotics 31(2):501-510, 2015.
# Frames: the world (base) frame is on the ground at the centre of the workspace, z up, in
# metres. Attachments are in the platform frame of the description PDF. Its origin P is at the
# centre of the platform's lower face: the lower hoist rings are at z = 0, the upper ones at
# z = 1.0. A pose is the position of P plus roll, pitch, yaw in degrees.
# Cable i here is CASPR's "cable i" (the PDF's a_(i-1), b_(i-1)). Cables cross: a cable from a
# -x corner goes to a +x attachment and the other way round.
# Assumptions:
#   - End effector: the bare CAD platform, no payload: 91.058 kg, centre of mass
#     (-0.034, -0.013, 0.264) m in the platform frame (PDF and CoGiRo_bodies.xml).
#   - Cables (PDF Sect. C): non-rotating steel wire rope, DIN 3069, 4 mm, 0.064 kg/m unstrained,
#     cross-section 8.2051e-6 m^2, minimum breaking force about 10 kN, largest admissible
#     tension 5000 N. The PDF says Young's modulus is uncertain, with 17 GPa to 120 GPa used
#     in different contexts. We assume E = 100 GPa, which gives EA = 8.2051e5 N (that range
#     would give EA = 1.39e5 N to 9.85e5 N).
#   - min_tension 100 N is CASPR's force_min (CoGiRo_cables.xml). max_tension 5000 N is
#     CASPR's force_max and the PDF's admissible tension.
#   - Targets and workspace stay within CASPR's joint range (x in [-7, 7], y in [-5, 5],
#     z in [0, 5]) and under the anchors (z = 5.39 m to 5.42 m).
name: cogiro8
description: >-
  CoGiRo (LIRMM/Tecnalia) suspended 8-cable robot with a 91 kg rigid platform in a 15 m x 11 m x
  6 m frame. Geometry, mass and cables are from CASPR's CoGiRo model (darwinlau/CASPR,
  data/model_config/models/SCDM/spatial_manipulators/CoGiRo/), cable layout of Gouttefarde et
  al., IEEE T-RO 31(2), 2015.
gravity: 9.81
end_effector: {mass: 91.058, center_of_mass: [-0.034, -0.013, 0.264]}
cable_defaults: {EA: 8.2051e+5, mass_per_length: 0.064, max_tension: 5000.0, min_tension: 100.0}
cables:
  - {name: C1, anchor: [-7.1775, -5.4361, 5.3911], attachment: [0.5032, -0.4928, 0.0]}
  - {name: C2, anchor: [-7.4594, -5.1504, 5.3999], attachment: [-0.5097, 0.3508, 0.9976]}
  - {name: C3, anchor: [-7.3911, 5.1940, 5.3976], attachment: [-0.5032, -0.2700, 0.0]}
  - {name: C4, anchor: [-7.1026, 5.4753, 5.4094], attachment: [0.4960, 0.3561, 0.9996]}
  - {name: C5, anchor: [7.2398, 5.3759, 5.4093], attachment: [-0.5032, 0.4928, 0.0]}
  - {name: C6, anchor: [7.5208, 5.0851, 5.4200], attachment: [0.4998, -0.3404, 0.9991]}
  - {name: C7, anchor: [7.4461, -5.2539, 5.3874], attachment: [0.5021, 0.2750, -0.0007]}
  - {name: C8, anchor: [7.1608, -5.5342, 5.3973], attachment: [-0.5045, -0.3463, 0.9976]}
inverse: {lambda_max: 1.1}
# Position of P [m]; orientation is roll, pitch, yaw [deg] (zero when not given).
# [0, 0, 2] is CASPR's q_initial.
targets:
  - [0.0, 0.0, 2.0]
  - {position: [2.0, -1.5, 1.5], orientation: [0.0, 0.0, 10.0]}
  - [-3.0, 2.0, 2.5]
  - {position: [1.0, 1.0, 1.0], orientation: [5.0, -5.0, 0.0]}
# Constant-orientation grid, 7 x 5 x 3, well inside the frame.
workspace:
  x: [-4.5, 4.5, 7]
  y: [-3.0, 3.0, 5]
  z: [1.0, 3.0, 3]
  orientation: [0.0, 0.0, 0.0]
# Paths for winch control (`cdpm-nlp path scenarios/cogiro8.yaml ring`); the platform keeps
# orientation zero along them (a CSV path may give roll_deg, pitch_deg, yaw_deg columns).
paths:
  ring: {type: circle, centre: [0.0, 0.0, 2.0], radius: 2.0, plane: xy, speed: 0.5, acceleration: 0.5}
  dive: {type: line, from: [-3.0, -2.0, 3.0], to: [3.0, 2.0, 1.0], speed: 0.5, acceleration: 0.5}
