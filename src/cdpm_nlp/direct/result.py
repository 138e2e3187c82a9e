"""The result of a direct solve for every robot kind: per-cable states, the pose and the verified
outcome, and their JSON form.

JSON: ``dimension``, ``platform``, ``position`` [m], ``orientation`` [deg] (null for a point mass),
``rotation_matrix``, and per cable ``H``, ``h``, ``V``, ``L0``, ``length``, the end tensions, the
aspect ratio, ``attachment_world`` [m] and ``force_on_platform`` [N]. In space ``H`` is the
horizontal tension's magnitude (>= 0), in the plane it is signed (> 0 toward +x from the anchor).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from cdpm_nlp.compiled.fastcall import Packed
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.model.rotations import rotation, wrapped_degrees
from cdpm_nlp.statics.verify import Verification, forces_on_platform


def number(x) -> float | None:
    """A finite float, or None (JSON null) for None, nan and infinities."""
    return None if x is None or not math.isfinite(x) else float(x)


class Outcome:
    """The fields every DK and IK result has, whatever the robot kind (empty arrays where no
    solution is given): the unstretched lengths [m], the tensions at the end-effector end [N], and
    the orientation [deg] within (-180, 180] (None for a point mass or without a solution)."""

    @property
    def lengths(self) -> np.ndarray:
        return np.array([c.L0 for c in self.cables], dtype=float)

    @property
    def tensions(self) -> np.ndarray:
        return np.array([c.tension_end for c in self.cables], dtype=float)

    @property
    def orientation(self) -> tuple[float, ...] | None:
        angles, robot = getattr(self, "angles", None), self.robot
        if angles is None or robot is None or not robot.rigid:
            return None
        return tuple(wrapped_degrees(angles))


@dataclass(frozen=True)
class CableState:
    """One cable at a solution: H [N] (signed in the plane, the magnitude in space), h [N] (the
    horizontal tension vector), V [N], L0 and stretched length [m], end tensions [N], aspect ratio
    L0 / chord [-], attachment point in the world frame [m], pull on the end-effector [N]."""

    H: float
    h: tuple[float, ...]
    V: float
    L0: float
    length: float
    tension_end: float
    tension_anchor: float
    aspect_ratio: float
    attachment_world: tuple[float, ...]
    force_on_platform: tuple[float, ...]

    def to_dict(self) -> dict:
        return {"H": self.H, "h": list(self.h), "V": self.V, "L0": self.L0, "length": self.length,
                "tension_end": self.tension_end, "tension_anchor": self.tension_anchor,
                "aspect_ratio": self.aspect_ratio, "attachment_world": list(self.attachment_world),
                "force_on_platform": list(self.force_on_platform)}


@lru_cache(maxsize=None)
def _states(n: int) -> Packed:
    """Tensions, stretched lengths (and flexibilities) of n cables in one call; they depend on the
    horizontal tension only through its magnitude."""
    from cdpm_nlp.direct.paper_nlp import _state

    return Packed(*_state(n))


def cable_states(robot: Robot, position, angles, h, V, L0, states=None) -> tuple[CableState, ...]:
    """The cable states at pose (position [m], angles [rad]; None for a point mass) with the cable
    unknowns h, V [N], L0 [m]. ``states``: (tension at the anchor, at the end, stretched length)
    where the caller has them."""
    n, dim = robot.n, robot.dim
    h = np.asarray(h, dtype=float).reshape(n, dim - 1)
    V, L0 = np.asarray(V, dtype=float).ravel(), np.asarray(L0, dtype=float).ravel()
    # (a hot path: a planar point mass's describe runs at every reached sample of a path)
    P = robot.attachment_world(position, angles) if robot.rigid else robot.attachments + np.asarray(position, float)
    D = P - robot.anchors
    chord = np.sqrt((D * D).sum(axis=1))
    lam = np.divide(L0, chord, out=np.full(n, np.inf), where=chord > 0)
    f = forces_on_platform(robot, h, V, L0)
    Hmag = np.abs(h[:, 0]) if dim == 2 else np.sqrt((h * h).sum(axis=1))
    if states is None:
        states = _states(n)(Hmag, V, L0, robot.weight_per_length, robot.EA)[:3]
    ta, te, length = (np.asarray(s, dtype=float).ravel() for s in states)
    Hs = (h[:, 0] if dim == 2 else Hmag).tolist()
    hs, Ps, fs = h.tolist(), P.tolist(), f.tolist()  # Python floats in one pass each (a hot path)
    return tuple(CableState(*row) for row in zip(Hs, map(tuple, hs), V.tolist(), L0.tolist(), length.tolist(),
                                                  te.tolist(), ta.tolist(), lam.tolist(),
                                                  map(tuple, Ps), map(tuple, fs)))


def pose_dict(robot: Robot, position, angles) -> dict:
    """The pose's JSON fields: dimension, platform, position, orientation, rotation matrix."""
    R = rotation(angles, robot.dim) if robot.rigid else np.eye(robot.dim)
    return {"dimension": robot.dim, "platform": robot.platform,
            "position": None if position is None else [float(v) for v in position],
            "orientation": wrapped_degrees(angles) if robot.rigid and angles is not None else None,
            "rotation_matrix": R.tolist()}


@dataclass(frozen=True)
class DirectResult(Outcome):
    """Outcome of a direct solve: 'solved' only after independent verification. ``angles`` [rad]
    (empty for a point mass). Stiffness eigenvalues are those of the Hessian of the potential
    energy over the pose (N/m for position, N m/rad for angles); all > 0: stable."""

    status: str
    position: np.ndarray
    cables: tuple[CableState, ...]
    stable: bool
    stiffness_eigenvalues: np.ndarray
    verification: Verification
    iterations: int
    method: str
    message: str = ""
    robot: Robot | None = field(default=None, repr=False)
    angles: np.ndarray = field(default_factory=lambda: np.zeros(0))
    forces: np.ndarray | None = field(default=None, repr=False)  # (n, dim) per cable (h, V) [N] when solved

    @property
    def solved(self) -> bool:
        return self.status == "solved"

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """H, V, L0 as arrays (H as in ``CableState``)."""
        return (np.array([c.H for c in self.cables]), np.array([c.V for c in self.cables]),
                np.array([c.L0 for c in self.cables]))

    def to_dict(self) -> dict:
        return {"status": self.status, **pose_dict(self.robot, self.position, self.angles),
                "stable": self.stable, "stiffness_eigenvalues": [float(v) for v in self.stiffness_eigenvalues],
                "robot": self.robot.to_dict(), "cables": [c.to_dict() for c in self.cables],
                "verification": self.verification.to_dict(), "iterations": self.iterations,
                "method": self.method, "message": self.message}
