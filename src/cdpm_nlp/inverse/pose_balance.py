"""Exact unreachability at a pose from the strict positivity of the cables' horizontal pulls.

A cable that reaches its attachment point off its anchor's vertical pulls it horizontally toward
the anchor with H > 0 strictly (H = 0 is a vertical cable), and upward by at most H times its chord's
slope (its profile is convex: ``inverse.pose_proofs``); a cable exactly on the vertical pulls straight
up or, folded (hanging from both ends at a bottom point), down when its anchor is above, and only
down when its anchor is below. The closed cone of these pulls (H >= 0) is what
``cone_of_chords`` and ``capped_cone_proof`` test; on an edge of the anchors' footprint, or on a
corner anchor's vertical, the closed cone balances the platform only with some cables at H = 0,
which no lengths give. The strict system, every non-vertical H_i > 0 and a weight > 0, is by
homogeneity the same as H_i >= 1 and a weight >= 1: shifted, {A x = b, x >= 0}. Its infeasibility
is proved by a Farkas direction y, A^T y <= 0 and b . y > 0, here the residual of the least-squares
projection of b onto the cone {A x : x >= 0} (non-negative least squares, Lawson and Hanson's
active-set method), and only the check of y decides: A^T y <= eps and b . y = delta > 0 leave only
balances with shifted pulls summing to more than delta/eps (eps is the rounding of y, 1e-12 of
the unit columns, scaled by |b|/|y|: balances with pull ratios of order 1e12 and more are ruled out
with the rounding of the pose itself). Caps, floors and the sag bound are not
used (a relaxation): a proof holds at every Lambda_max.
"""
from __future__ import annotations

import numpy as np

from cdpm_nlp.inverse.pose_proofs import any_orientation_proof, cone_of_chords
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.statics.start import straight_tensions, structure_matrix
from cdpm_nlp.statics.verify import wrench

ROUNDING = 1e-12  # |A_j . y| below this (unit columns, unit y) is rounding: the pose itself is known no better
MARGIN = 1e-9  # b . y must exceed this, relative to |b|
STRICT = "strict balance of the horizontal pulls (Farkas certificate)"


def nnls(A: np.ndarray, b: np.ndarray, iterations: int = 200) -> np.ndarray:
    """argmin |A x - b| over x >= 0 (Lawson-Hanson active set)."""
    m, n = A.shape
    x = np.zeros(n)
    free = np.zeros(n, bool)
    tol = 1e-13 * max(1.0, float(np.abs(A).max())) * max(1.0, float(np.abs(b).max()))
    for _ in range(iterations):
        g = A.T @ (b - A @ x)
        cand = np.flatnonzero(~free & (g > tol))
        if cand.size == 0:
            break
        free[cand[np.argmax(g[cand])]] = True
        for _ in range(iterations):
            z = np.zeros(n)
            z[free] = np.linalg.lstsq(A[:, free], b, rcond=None)[0]
            if np.all(z[free] > 0):
                x = z
                break
            bad = free & (z <= 0)
            alpha = float(np.min(x[bad] / np.maximum(x[bad] - z[bad], 1e-300)))
            x = x + alpha * (z - x)
            free &= x > tol
            x[~free] = 0.0
    return x


def strict_balance_proof(robot: Robot, position, angles=None) -> str | None:
    """A reason no lengths hold the platform at this pose (orientation given), or None: no pulls with
    every off-vertical cable's H > 0 balance the weight (and its moment) (module docstring)."""
    ang = np.zeros(robot.n_angles) if angles is None or not robot.rigid else np.asarray(angles, dtype=float)
    P = robot.attachment_world(position, ang)
    d = robot.anchors - P
    rho = np.linalg.norm(d[:, :-1], axis=1)
    vertical = rho <= 1e-12 * robot.span
    dim = robot.dim
    ez = np.zeros((robot.n, dim))
    ez[:, -1] = 1.0
    pull = np.zeros((robot.n, dim))
    pull[~vertical, :-1] = d[~vertical, :-1] / rho[~vertical, None]
    pull[~vertical, -1] = d[~vertical, -1] / rho[~vertical]
    Wh, Wz = wrench(robot, ang, pull), wrench(robot, ang, ez)  # (dof x n)
    g = np.zeros(Wh.shape[0])
    g[dim - 1] = 1.0
    # a quick exit: straight cables with positive tensions (least-norm above a floor) balance it strictly
    S = structure_matrix(robot, position, ang)
    ts = straight_tensions(robot, position, ang, 1e-6 * robot.weight)
    if np.linalg.norm(S @ ts - robot.weight * g) <= 1e-9 * robot.weight:
        return None
    cols, b = [], g - Wh[:, ~vertical].sum(axis=1)
    for i in range(robot.n):
        if vertical[i]:  # its anchor above: up, or down (folded at a bottom point, H = 0); below: down
            cols += [Wz[:, i], -Wz[:, i]] if d[i, -1] > 0 else [-Wz[:, i]]
        else:
            cols += [Wh[:, i], -Wz[:, i]]
    cols.append(-g)
    A = np.column_stack(cols)
    A = A / np.maximum(np.linalg.norm(A, axis=0), 1e-300)
    y = b - A @ nnls(A, b)
    ny = float(np.linalg.norm(y))
    if ny <= MARGIN * max(1.0, float(np.linalg.norm(b))):
        return None
    y = y / ny
    # y is b less a combination of about |b| of the columns: its rounding is about 1e-16 |b| / |y|
    nb = max(1.0, float(np.linalg.norm(b)))
    if np.max(A.T @ y) > ROUNDING * max(1.0, nb / ny) or float(b @ y) <= MARGIN * nb:
        return None
    what = "forces and moments" if robot.rigid else "forces"
    return (f"no cable pulls balance the platform's {what} at this pose with every cable off its anchor's vertical "
            "pulling horizontally toward its anchor (H > 0), as a cable that reaches it must (on an edge of the "
            "anchors' footprint, or on an anchor's vertical, only pulls with some H = 0 would; Farkas certificate)")


def early_proof(robot: Robot, target, angles, free: bool, tmax, strict: bool = True) -> tuple[str, str] | None:
    """(reason, proof) of the exact certificates that need no solve, or None: the cone of chords (a
    point mass), that of every orientation (a free one), the strict balance (a given one; ``strict``)."""
    why = cone_of_chords(robot, target)
    if why is not None:
        return why, "cone of chords (exact)"
    if free:
        why = any_orientation_proof(robot, target, tmax)
        return None if why is None else (why, "cone of chords of every orientation (exact)")
    why = strict_balance_proof(robot, target, angles) if strict else None
    return None if why is None else (why, STRICT)

