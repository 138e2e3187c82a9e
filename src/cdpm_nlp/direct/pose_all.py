"""All the equilibria of a body robot for given lengths, as far as a deterministic multi-start search
finds them, and the default DK answer among them.

A rigid platform on sagging cables can have several equilibria for the same lengths, stable and
unstable (the reference point on how many: J.-P. Merlet's work on "The forward kinematics of
cable-driven parallel robots with sagging cables"). This module does not prove a list complete;
it states what it searched. A point mass has a single equilibrium (``direct.pose``: the
complementary energy is strictly convex), so its list is complete.

Starts (``start_poses``): the straight-cable estimate (level platform; lengths fitted by least
squares to straight chords), the platform turned by 90, 180 and 270 deg about each world axis (its
position refitted to the chords), and the level platform moved by a tenth of the span along each
axis; and the caller's start first where given. From each the globalised Newton method runs twice
(``BodyDirect.from_start``): energy descent first (a stable equilibrium) and residual Newton first
(the nearest one, stable or not). Answers are verified (``statics.verify``), classified by
the stiffness's eigenvalues and de-duplicated (within 1e-6 of the span and 1e-6 rad).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from cdpm_nlp.direct.pose import BodyDirect, start_position
from cdpm_nlp.direct.pose_chart import angles_of, turn_angle
from cdpm_nlp.model.rotations import rotation

SAME_POSITION = 1e-6  # of the span
SAME_TURN = 1e-6  # rad


@dataclass(frozen=True)
class Equilibria:
    """The distinct verified equilibria found (``equilibria``: stable first, then by distance from
    the straight-cable estimate), how many starts were tried and how many of them converged, and
    whether the list is known to be complete (``statement`` says why or why not)."""

    equilibria: tuple
    starts: int
    converged: int
    complete: bool
    statement: str
    robot: object = field(default=None, repr=False)

    @property
    def stable(self) -> tuple:
        return tuple(e for e in self.equilibria if e.stable)

    def to_dict(self) -> dict:
        return {"equilibria": [e.to_dict() for e in self.equilibria],
                "search": {"starts": self.starts, "converged": self.converged, "distinct": len(self.equilibria),
                           "stable": len(self.stable), "complete": self.complete, "statement": self.statement}}


def _rotations(dim: int) -> list[np.ndarray]:
    """The identity, then quarter turns about each world axis (90, 180, 270 deg)."""
    out = [np.eye(dim)]
    if dim == 2:
        return out + [np.array(rotation([k * math.pi / 2], 2)) for k in (1, 2, 3)]
    for axis in range(3):
        for k in (1, 2, 3):
            a = np.zeros(3)
            a[axis] = k * math.pi / 2
            out.append(np.array(rotation(a, 3)))
    return out


def start_poses(robot, L0) -> list[tuple[np.ndarray, np.ndarray]]:
    """The search's starts: (position [m], angles [rad]) (see the module docstring)."""
    L0 = np.asarray(L0, dtype=float)
    base = start_position(robot, L0)
    if not robot.rigid:
        return [(base, np.zeros(0))]
    out = [(start_position(robot, L0, R) if k else base, angles_of(R)) for k, R in enumerate(_rotations(robot.dim))]
    for axis in range(robot.dim):
        for sign in (1.0, -1.0):
            p = base.copy()
            p[axis] += sign * 0.1 * robot.span
            out.append((p, np.zeros(robot.n_angles)))
    return out


def _distance(robot, res, estimate: np.ndarray) -> float:
    """How far an equilibrium lies from the straight-cable estimate (level): position [m] plus the
    platform size times its turn [rad]."""
    d = float(np.linalg.norm(res.position - estimate))
    if robot.rigid:
        d += robot.size * turn_angle(np.eye(robot.dim), rotation(res.angles, robot.dim))
    return d


def _same(robot, a, b) -> bool:
    if np.linalg.norm(a.position - b.position) > SAME_POSITION * robot.span:
        return False
    return not robot.rigid or turn_angle(rotation(a.angles, robot.dim), np.array(rotation(b.angles, robot.dim))) <= SAME_TURN


def search(direct: BodyDirect, L0, start=None, describe: bool = True) -> Equilibria:
    """Every distinct equilibrium found from ``start_poses`` (and ``start``: (position [m], angles
    [rad]) first where given)."""
    r = direct.robot
    L0 = direct._lengths(L0)
    if not r.rigid:
        res = direct.solve(L0, start, describe=describe)
        found = (res,) if res.solved else ()
        return Equilibria(found, 1, len(found), bool(found),
                          "a point mass has a single equilibrium (strictly convex complementary energy)", r)
    starts = start_poses(r, L0)
    if start is not None:
        starts.insert(0, (np.asarray(start[0], dtype=float), np.asarray(start[1], dtype=float)))
    found, converged = [], 0
    for pos, ang in starts:
        hit = False
        for nearest in (False, True):
            res = direct.from_start(L0, pos, ang, nearest=nearest, describe=describe)
            if res is None:
                continue
            hit = True
            if not any(_same(r, res, f) for f in found):
                found.append(res)
        converged += hit
    est = starts[1 if start is not None else 0][0]
    found.sort(key=lambda e: (not e.stable, _distance(r, e, est)))
    n_st = sum(e.stable for e in found)
    statement = (f"{len(found)} distinct equilibria ({n_st} stable) from {len(starts)} starts, {converged} of which "
                 "converged; not proven complete (a rigid platform on sagging cables can have more)")
    return Equilibria(tuple(found), len(starts), converged, False, statement, r)


def default_solve(direct: BodyDirect, L0, describe: bool = True):
    """The DK answer without a start: the equilibrium reached from the straight-cable estimate
    where it is stable; otherwise (unstable, or none reached: the only case that pays for it) the
    stable equilibrium of ``search`` closest to that estimate, with a message saying so."""
    r = direct.robot
    res = direct.solve(L0, describe=describe)
    if not r.rigid or (res.solved and res.stable):
        return res
    eq = search(direct, L0, describe=describe)
    if not eq.stable:
        if res.solved or not eq.equilibria:
            return replace(res, message="no stable equilibrium found: other equilibria may exist (dk --all)")
        res = eq.equilibria[0]
        return replace(res, message=f"no stable equilibrium found ({eq.statement}; dk --all lists them)")
    why = "was unstable" if res.solved else "did not converge"
    return replace(eq.stable[0], message=f"the equilibrium reached from the straight-cable estimate {why}: this is "
                                         f"the stable one closest to it of {eq.statement} (dk --all lists them)")
