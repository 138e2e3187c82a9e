"""What ignoring sag costs: where the lengths of a straight-cable model really put the end-effector.

A straight-cable tool (CASPR-like) models each cable as a weightless elastic bar along its chord.
Its lengths for a target are those of the same robot with massless cables: L0_i = l_i / (1 + T_i/EA_i)
with the tensions T_i of its minimum-2-norm distribution (the 'tension' objective, bounds held).
Given to the winches of the real robot (heavy, sagging cables), they put the end-effector where the
direct problem says: the difference from the target is the position error of ignoring sag.
Both solves are this tool's own (the same IK on a weightless copy, the DK of the real robot), so
the numbers carry the same verification.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .direct import DirectSolver
from .inverse import InverseSolver
from .robot import InverseSettings, Robot


@dataclass(frozen=True)
class SagCost:
    """At one target [m]: the straight-cable lengths L0 [m], the position they really give [m],
    and its distance from the target [m] (nan, with a reason, where either solve failed)."""

    target: tuple[float, float]
    lengths: np.ndarray | None
    position: np.ndarray | None
    error: float
    reason: str = ""

    def to_dict(self) -> dict:
        return {"target": list(self.target),
                "straight_lengths_m": None if self.lengths is None else [float(v) for v in self.lengths],
                "position_m": None if self.position is None else [float(v) for v in self.position],
                "sag_error_m": None if not math.isfinite(self.error) else self.error, "reason": self.reason}


def straight_robot(robot: Robot) -> Robot:
    """The robot with weightless cables (a straight-cable model), everything else the same."""
    return replace(robot, cables=tuple(replace(c, mass_per_length=0.0) for c in robot.cables),
                   name=f"{robot.name}-straight")


class SagCostSolver:
    """Straight-cable lengths and their real end-effector position, for targets of one robot."""

    def __init__(self, robot: Robot, settings: InverseSettings | None = None) -> None:
        s = settings or InverseSettings()
        self.robot = robot
        # Straight cables pull along their chords, f_i = T_i u_i with T_i >= T_min: the tension
        # objective is then a convex QP in the T_i, with one optimum, so no global scan is needed.
        self._ik = InverseSolver(straight_robot(robot),
                                 replace(s, lambda_max=math.inf, objective="tension", fixed=(), global_search="never"))
        self._dk = DirectSolver(robot)

    def _start(self, t):
        """(H, V, L0) of straight cables at t with the least-norm tensions (held to the minimum):
        a cold start near the straight model's answer, instead of a DK of weightless cables (which
        is degenerate for its slack cables)."""
        r = self.robot
        d = np.asarray(t) - r.anchors
        l = np.hypot(*d.T)
        e = -d / l[:, None]  # unit vectors toward the anchors
        T = np.linalg.pinv(e.T) @ np.array([0.0, r.weight])
        T = np.maximum(T, 2 * self._ik.settings.min_tension_ratio * r.weight)
        return T * d[:, 0] / l, T * (-d[:, 1]) / l, l / (1 + T / r.EA)

    def at(self, target, warm=None) -> tuple[SagCost, object]:
        """The sag cost at ``target`` and a warm start for the next target (a neighbour's)."""
        t = (float(target[0]), float(target[1]))
        r = self._ik.solve(t, required=False, warm=warm if warm is not None else self._start(t))
        if not r.reached:
            return SagCost(t, None, None, math.nan, f"straight-cable IK {r.status.value}: {r.reason}"), None
        L0 = r.raw[2]
        # the heavy cables' forces, seeded with the straight cables' (the same lengths, a nearby point)
        H, V = r.raw[0], r.raw[1] + self.robot.weight_per_length * L0
        d = self._dk.solve(L0, trial=t, guess=(H, V))
        if not d.solved:
            d = self._dk.solve(L0, trial=t)
        if not d.solved:
            return SagCost(t, L0, None, math.nan, f"DK of the straight-cable lengths failed: {d.message}"), r.warm
        return SagCost(t, L0, d.position, float(np.hypot(*(d.position - np.asarray(t))))), r.warm
