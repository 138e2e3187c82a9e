"""Starts of a body robot's IK from a neighbour's answer (continuation along grids and paths): the
answer's own unknowns and multipliers, or their secant prediction along a straight chain of poses."""
from __future__ import annotations

import numpy as np

from cdpm_nlp.compiled import newton
from cdpm_nlp.inverse.result import InverseResult


def seed_of(res: InverseResult) -> tuple:
    """The start (h, V, L0, angles, duals) a reached answer gives a neighbouring solve."""
    c = res.cables
    return np.array([x.h for x in c]), np.array([x.V for x in c]), np.array([x.L0 for x in c]), res.angles, res.duals


def predicted(warm: InverseResult, previous: InverseResult | None, t, a) -> tuple:
    """The seed (h, V, L0, angles, duals) of ``warm``, extrapolated along a straight chain of
    commanded poses previous -> warm -> (t, a) (a secant predictor: the start error falls from the
    step to its square, and Newton saves an iteration), else ``warm``'s own."""
    seed = seed_of(warm)
    if previous is None or not previous.reached or previous.duals is None or warm.duals is None \
            or previous.duals[0] != warm.duals[0]:
        return seed
    if warm.angles is None or previous.angles is None:
        return seed
    pose = lambda r: np.concatenate([r.target, np.zeros(0) if r.target_angles is None else r.target_angles])  # noqa: E731
    k = newton.secant_factor(pose(previous), pose(warm), np.concatenate([t, a]))
    if k is None:
        return seed
    old = seed_of(previous)
    h, V, L0, ang = (x1 + k * (x1 - x0) for x1, x0 in zip(seed[:4], old[:4]))
    duals = seed[4]
    lam = duals[1] + k * (duals[1] - old[4][1])
    return h, V, L0, ang, (duals[0], lam, *duals[2:])
