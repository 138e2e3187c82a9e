# Case study A (CSA) of Ottaviano, Arena, Gattulli, Potenza, "Slackening effects in 2D exact
# positioning in cable-driven parallel manipulators", Sect. 3.1: three cables, anchors at one height.
# EA and M are the paper's. The paper does not print the cable mass per length: fitting the DK
# columns (x_D, y_D) of its Tables 1 and 3 gives m = 1.12e-3 kg/m (see results/csa/report.md,
# "Identification of m"), used here.
name: CSA
description: Three suspended cables, anchors at the same height, symmetric (paper Sect. 3.1).
gravity: 9.81
end_effector: {mass: 5.326e-2}
cable_defaults: {EA: 628.319, mass_per_length: 1.12e-3}
cables:
  - {anchor: [0.0, 0.0]}
  - {anchor: [1.0, 0.0]}
  - {anchor: [2.0, 0.0]}
inverse: {lambda_max: 1.1, lambda0: 1.01, objective: sum}
targets: [[0.0, -0.2], [0.3, -1.0], [0.5, -1.6], [1.0, -2.0]]
workspace: {x: [0.0, 2.0, 41], y: [-2.2, -0.2, 41]}
# Published values (Tables 1 and 2), one row per target above, for the reproduction report.
reference:
  table_positions: Table 1
  table_cables: Table 2
  cases: [a, b, c, d]
  x_D: [0.0172, 0.2966, 0.5006, 1.0]
  y_D: [-0.2014, -1.0126, -1.6183, -2.0214]
  x_I: [0.00169, 0.3, 0.5, 1.0]
  y_I: [-0.1999, -1.0, -1.6, -2.0]
  lhs_norm: [1.19e-2, 8.99e-15, 5.07e-15, 4.09e-11]
  N: [[0.588, 0.024, 0.042], [0.425, 0.119, 0.057], [0.314, 0.213, 0.037], [0.043, 0.451, 0.043]]
  L: [[0.199, 4.565, 7.854], [1.044, 1.221, 1.980], [1.676, 1.676, 2.206], [2.240, 2.000, 2.240]]
  Lambda: [[0.999, 4.48, 3.91], [0.999, 0.999, 1.004], [0.999, 0.999, 1.006], [1.002, 0.999, 1.002]]
  # The reproduction prescribes, per case, the n-2 most slack cables' Lambda (largest published
  # value) to pin the paper's member of the (n-2)-dimensional family of exact solutions.
