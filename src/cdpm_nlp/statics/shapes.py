"""Cable shapes for drawing: points along each cable from its anchor (Eq. 3 at S in [0, L0])."""
from __future__ import annotations

import numpy as np

from cdpm_nlp.statics import cable
from cdpm_nlp.model.robot import Robot


def cable_profiles(robot: Robot, H, V, L0, points: int = 120) -> list[np.ndarray]:
    """For each cable, a (points, 2) array of positions [m] from the anchor to the free end."""
    f = cable.functions()["end_point"]
    out = []
    w, EA = robot.weight_per_length, robot.EA
    for i in range(robot.n):
        S = np.linspace(0.0, float(L0[i]), points)
        x, y = f(float(H[i]), float(V[i]), S, float(w[i]), float(EA[i]))
        out.append(robot.anchors[i] + np.column_stack([np.asarray(x).ravel(), np.asarray(y).ravel()]))
    return out
