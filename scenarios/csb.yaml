# Case study B (CSB) of Ottaviano et al., "Slackening effects in 2D exact positioning in
# cable-driven parallel manipulators", Sect. 3.1: four cables, anchors at different heights.
# EA and M are the paper's; m = 1.12e-3 kg/m is identified from the DK columns of Tables 1 and 3
# (the paper does not print it; see results/csb/report.md).
name: CSB
description: Four suspended cables, non-symmetric anchors at different heights (paper Sect. 3.1).
gravity: 9.81
end_effector: {mass: 5.326e-2}
cable_defaults: {EA: 628.319, mass_per_length: 1.12e-3}
cables:
  - {anchor: [0.0, 0.0]}
  - {anchor: [0.5, -0.1]}
  - {anchor: [1.25, 0.25]}
  - {anchor: [2.0, 0.15]}
inverse: {lambda_max: 1.1, lambda0: 1.01, objective: sum}
targets: [[0.0, -0.5], [0.25, -0.975], [0.5, -1.2125], [1.75, -1.925]]
workspace: {x: [0.0, 2.0, 41], y: [-2.2, -0.2, 41]}
# Published values (Tables 3 and 4), one row per target above.
reference:
  table_positions: Table 3
  table_cables: Table 4
  cases: [a, b, c, d]
  x_D: [0.0396, 0.2525, 0.5056, 1.7387]
  y_D: [-0.5039, -0.9854, -1.2244, -1.9463]
  x_I: [0.0034, 0.25, 0.5, 1.75]
  y_I: [-0.4999, -0.975, -1.2125, -1.925]
  lhs_norm: [1.1e-2, 2.4e-14, 5.2e-8, 4.1e-14]
  N: [[0.703, 0.034, 0.066, 0.0799], [0.376, 0.139, 0.019, 0.042], [0.083, 0.424, 0.015, 0.027], [0.041, 0.020, 0.025, 0.467]]
  L: [[0.499, 6.634, 12.78, 15.2], [1.007, 0.910, 1.594, 2.095], [1.312, 1.112, 1.654, 2.048], [2.618, 2.235, 2.234, 2.090]]
  Lambda: [[0.999, 10.36, 8.767, 7.226], [0.9994, 0.9998, 1.0079, 1.0071], [1.0, 0.9993, 1.0063, 1.0106], [1.0062, 1.0104, 1.0009, 0.9992]]
  # The reproduction prescribes, per case, the n-2 most slack cables' Lambda (largest published
  # value) to pin the paper's member of the (n-2)-dimensional family of exact solutions.
# Paths for `cdpm-nlp path scenarios/csb.yaml NAME` (winch control; docs/scenario-schema.md#paths).
paths:
  ring:   {type: circle, centre: [1.0, -1.2], radius: 0.3, start_angle_deg: 0, direction: ccw, turns: 1,
           speed: 0.19, acceleration: 0.5}
  sweep:  {type: line, from: [0.6, -1.4], to: [1.4, -1.4], speed: 0.2, acceleration: 0.5}
  square: {type: polyline, points: [[0.8, -1.0], [1.2, -1.0], [1.2, -1.4], [0.8, -1.4], [0.8, -1.0]],
           speed: 0.2, acceleration: 1.0}
