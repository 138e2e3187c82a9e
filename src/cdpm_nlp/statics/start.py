"""Starting points from straight-cable statics: the tensions of weightless rigid cables that
balance the platform at a pose, and the (h, V) they give each sagging cable."""
from __future__ import annotations

import numpy as np

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.statics.verify import wrench


def structure_matrix(robot: Robot, position, angles) -> np.ndarray:
    """(dof x n) wrench of unit straight-cable tensions: unit vectors toward the anchors, and for a
    rigid platform their moments about the centre of mass."""
    P = robot.attachment_world(position, angles)
    d = robot.anchors - P
    u = d / np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
    return wrench(robot, angles, u)


def straight_tensions(robot: Robot, position, angles, floor: float) -> np.ndarray:
    """Least-norm tensions [N] >= floor balancing the weight with straight cables (an active-set
    loop: cables below the floor are pinned to it and the rest re-solved), least squares where
    no exact balance exists (fewer cables than degrees of freedom)."""
    A = structure_matrix(robot, position, angles)
    wrench = np.zeros(A.shape[0])
    wrench[robot.dim - 1] = robot.weight
    free = np.ones(robot.n, bool)
    t = np.full(robot.n, floor)
    for _ in range(robot.n):
        rhs = wrench - A[:, ~free] @ t[~free]
        t[free] = np.linalg.lstsq(A[:, free], rhs, rcond=None)[0] if free.any() else t[free]
        low = free & (t < floor)
        if not low.any():
            break
        t[low] = floor
        free &= ~low
    return np.maximum(t, floor)


def cable_guess(robot: Robot, position, angles, t, L0) -> tuple[np.ndarray, np.ndarray]:
    """(h (n x dim-1), V (n)) of straight cables with tensions t along the chords, their weight
    added at the anchor: f = t u toward the anchor, h = -f_horizontal, V = f_vertical + w L0."""
    P = robot.attachment_world(position, angles)
    d = robot.anchors - P
    u = d / np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
    f = u * np.asarray(t, dtype=float)[:, None]
    return -f[:, :-1], f[:, -1] + robot.weight_per_length * np.asarray(L0, dtype=float)
