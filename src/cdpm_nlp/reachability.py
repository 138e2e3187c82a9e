"""Exact reasons why no cable lengths reach a target (proofs, not solver outcomes)."""
from __future__ import annotations

import numpy as np

from .robot import Robot


def in_hull_interior(points: np.ndarray, q: np.ndarray, tol: float) -> bool:
    """Is q strictly inside the convex hull of the points (where internal forces are unbounded)?"""
    d = points - q
    ang = np.sort(np.arctan2(d[:, 1], d[:, 0]))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    return bool(np.all(np.hypot(*d.T) > tol) and np.max(gaps) < np.pi - 1e-12)


def reachability_precheck(robot: Robot, target) -> str | None:
    """Exact reasons why no Lambda_max reaches the target, or None when none applies.

    - A cable's span has the sign of its H (x(L0) = H * positive), so the horizontal forces on the
      end-effector can only balance with anchors strictly on both sides of the target, or with every
      anchor on its vertical. A target on the vertical through the leftmost or rightmost anchor (the
      paper's cases (a)) is therefore never reached: H -> 0 needs L0 -> infinity.
    - A catenary is convex, so a cable from an anchor at or below the target pulls it down: some
      anchor must lie strictly above the target to carry the weight. More generally a cable pulls
      along its chord or below it, so the upward vertical must lie in the cone of the chords.
    """
    a = robot.anchors
    t = np.asarray(target, dtype=float)
    d = a - t
    dist = np.hypot(d[:, 0], d[:, 1])
    tol = 1e-12 * max(robot.span, float(dist.max()))
    if dist.min() <= tol:
        return "the target coincides with an anchor"
    left, right = bool((d[:, 0] < -tol).any()), bool((d[:, 0] > tol).any())
    if (left or right) and not (left and right):
        side = "left of" if left else "right of"
        return (f"every anchor off the target's vertical lies {side} it: the horizontal cable forces "
                "cannot balance for any cable length")
    if not (d[:, 1] > tol).any():
        return "no anchor lies above the target: sagging cables cannot carry the weight"
    # A catenary is convex, so the force of a cable on its end lies between its chord and the
    # downward vertical: the weight is carried only if the upward vertical e_y lies in the cone of
    # the chord directions c_i. By Farkas' lemma it does not when some direction n has n.e_y > 0 and
    # n.c_i <= 0 for every i; in the plane such an n, if any, is e_y or normal to a chord.
    c = d / dist[:, None]
    normals = np.concatenate([c[:, ::-1] * [1.0, -1.0], c[:, ::-1] * [-1.0, 1.0], [[0.0, 1.0]]])
    if ((normals[:, 1] > 1e-9) & (normals @ c.T <= 1e-15).all(axis=1)).any():
        return ("the upward vertical lies outside the cone of the cable chords: a sagging cable pulls "
                "along its chord or below it, so no cable tensions carry the weight")
    return None
