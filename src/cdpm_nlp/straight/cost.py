"""The result of ``straight.solver.SagCostSolver`` (what ignoring sag costs at one target, for every
robot kind), the straight-cable model's robot (weightless cables) and the rotation error."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from cdpm_nlp.direct.result import number as _num
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.model.rotations import wrapped_degrees


def _floats(v) -> list[float] | None:
    return None if v is None else [float(x) for x in v]


@dataclass(frozen=True)
class SagCost:
    """At one target (position [m]): the straight-cable lengths L0 [m], the pose they really give
    (position [m]; a rigid platform's angles [rad]), its distance from the target [m] and, for a
    rigid platform, the rotation error [deg] (nan, with a reason, where a solve failed). A point
    mass has no orientation: ``angles`` and ``rotation_error_deg`` are None."""

    target: tuple[float, ...]
    lengths: np.ndarray | None
    position: np.ndarray | None
    error: float
    reason: str = ""
    angles: np.ndarray | None = None
    rotation_error_deg: float | None = None

    @property
    def rigid(self) -> bool:
        """Whether the end-effector has an orientation (a rigid platform)."""
        return self.rotation_error_deg is not None

    def to_dict(self) -> dict:
        """JSON fields [m, deg]: the target, the straight lengths, the real position (a rigid
        platform: its orientation too), the errors (None where not computed) and the reason."""
        out = {"target": list(self.target), "straight_lengths_m": _floats(self.lengths),
               "position_m": _floats(self.position)}
        if self.rigid:
            out["orientation_deg"] = None if self.angles is None else wrapped_degrees(self.angles)
        out["sag_error_m"] = _num(self.error)
        if self.rigid:
            out["rotation_error_deg"] = _num(self.rotation_error_deg)
        out["reason"] = self.reason
        return out


def straight_robot(robot: Robot) -> Robot:
    """The robot with weightless cables (a straight-cable model), everything else the same."""
    return replace(robot, cables=tuple(replace(c, mass_per_length=0.0) for c in robot.cables),
                   name=f"{robot.name}-straight")


def rotation_angle_deg(R1: np.ndarray, R2: np.ndarray) -> float:
    """The angle [deg] of the rotation R1 R2^T (0 for identical orientations)."""
    Q = R1 @ R2.T
    if Q.shape == (2, 2):
        return abs(math.degrees(math.atan2(Q[1, 0], Q[0, 0])))
    c = min(1.0, max(-1.0, (float(np.trace(Q)) - 1.0) / 2.0))
    return math.degrees(math.acos(c))
