"""What ignoring sag costs for a body robot (spatial or rigid platform): where the lengths of a
straight-cable model really put the platform.

The straight-cable model (CASPR-like) is the same robot with weightless elastic cables along their
chords. Its lengths at a pose are L0_i = l_i / (1 + T_i/EA_i) with the tensions of its
minimum-2-norm distribution (the 'tension' objective of ``inverse.pose`` on the weightless copy, bounds
held, no sag bound). Given to the winches of the real robot (heavy, sagging cables), they put the
platform where its direct problem says (``direct.pose``, started at the target pose): the differences
are the position error [m] and, for a rigid platform, the rotation error [deg] (the angle of
R_dk R_target^T). With a free orientation (``free_orientation``, or a rigid platform whose
orientation follows from equilibrium) the straight model is asked the same question: the position,
its own orientation free (within the same bound), and its answer is the target pose; the rotation
error is then measured from the orientation the straight model chose. Both solves are this tool's
own, verified as every answer is; where the least-norm tensions lie strictly within their bounds
they are the straight IK's optimum in closed form (``straight.paper.least_norm_tensions``). The planar
point mass has its own module (``straight.paper``), with the same definition.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from cdpm_nlp.model.robot import Robot

from cdpm_nlp.model.rotations import rotation, wrapped_degrees
from cdpm_nlp.direct.pose import BodyDirect, continuation
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.direct.result import number as _num
from cdpm_nlp.statics.start import cable_guess, structure_matrix
from cdpm_nlp.direct.batch import solve_many
from cdpm_nlp.model.settings import InverseSettings, tension_bounds
from cdpm_nlp.straight.paper import least_norm_tensions, least_norm_tensions_many


@dataclass(frozen=True)
class BodySagCost:
    """At one target pose: the straight-cable lengths L0 [m], the pose they really give (position
    [m], angles [rad]), the position error [m] and the rotation error [deg] (nan, with a reason,
    where a solve failed; rotation error 0 for a point mass)."""

    lengths: np.ndarray | None
    position: np.ndarray | None
    angles: np.ndarray | None
    error: float
    rotation_error_deg: float
    reason: str = ""

    def to_dict(self) -> dict:
        return {"straight_lengths_m": None if self.lengths is None else [float(v) for v in self.lengths],
                "position_m": None if self.position is None else [float(v) for v in self.position],
                "orientation_deg": None if self.angles is None or self.angles.size == 0 else
                wrapped_degrees(self.angles),
                "sag_error_m": _num(self.error), "rotation_error_deg": _num(self.rotation_error_deg),
                "reason": self.reason}


def straight_body(robot: Robot) -> Robot:
    """The robot with weightless cables, everything else the same."""
    return replace(robot, cables=tuple(replace(c, mass_per_length=0.0) for c in robot.cables),
                   name=f"{robot.name}-straight")


def rotation_angle_deg(R1: np.ndarray, R2: np.ndarray) -> float:
    """The angle [deg] of the rotation R1 R2^T (0 for identical orientations)."""
    Q = R1 @ R2.T
    if Q.shape == (2, 2):
        return abs(math.degrees(math.atan2(Q[1, 0], Q[0, 0])))
    c = min(1.0, max(-1.0, (float(np.trace(Q)) - 1.0) / 2.0))
    return math.degrees(math.acos(c))


class BodySagCostSolver:
    """Straight-cable lengths and the pose they really give, for poses of one body robot."""

    def __init__(self, robot: Robot, settings: InverseSettings | None = None, *, compiled: bool = False,
                 free_orientation: bool = False, orientation_bound: float | None = None) -> None:
        s = settings or InverseSettings()
        self.robot = robot
        # the straight model picks its own orientation (bounded by orientation_bound [rad])
        self.free = bool(robot.rigid and (free_orientation or robot.orientation_from_equilibrium))
        self.orientation_bound = orientation_bound
        self._ik = BodyInverse(straight_body(robot), replace(s, lambda_max=math.inf, objective="tension", fixed=()),
                               compiled=compiled)
        self._dk = BodyDirect(robot, compiled=compiled)
        self._compiled = compiled
        self._bounds = tension_bounds(robot.cables, s, robot.weight)

    def _closed_form(self, target, angles):
        """The straight model's lengths at the pose from ``least_norm_tensions``, or None."""
        r = self.robot
        if self.free:
            return None
        a = np.zeros(r.n_angles) if angles is None else np.asarray(angles, dtype=float)
        l = np.linalg.norm(r.attachment_world(np.asarray(target, dtype=float), a) - r.anchors, axis=1)
        A = structure_matrix(r, target, a)
        b = np.zeros(A.shape[0])
        b[r.dim - 1] = r.weight
        T = least_norm_tensions(A, b, *self._bounds)
        return None if T is None else (l / (1 + T / r.EA), a)

    def at(self, target, angles=None, warm=None) -> tuple[BodySagCost, object]:
        """The sag cost at the pose (target [m], angles [rad]; None: zero or, with a free
        orientation (``free``), the straight model's own) and a warm start for the
        next pose (the straight-cable answer and the real robot's equilibrium: continuation)."""
        r = self.robot
        nan = math.nan
        free = self.free
        w_ik, chain = warm if warm is not None else (None, None)
        closed = self._closed_form(target, angles)
        if closed is not None:
            (L0, goal_angles), res = closed, w_ik
        else:
            res = self._ik.solve(target, None if free else angles, warm=w_ik, free_orientation=free,
                                 orientation_bound=self.orientation_bound if free else None)
            if not res.reached:
                return BodySagCost(None, None, None, nan, nan, f"straight-cable IK {res.status.value}: {res.reason}"), None
            L0 = np.array([c.L0 for c in res.cables])
            goal_angles = np.asarray(res.angles, dtype=float)
        t = np.asarray(target, dtype=float)
        start = continuation(chain, t)  # from the last equilibria along a path or a grid column
        dk = None if start is None else self._dk.continued(L0, *start, describe=False)
        if dk is None:
            dk = self._dk.solve(L0, start=(t, goal_angles), describe=False)
        if not dk.solved:
            return (BodySagCost(L0, None, None, nan, nan, f"DK of the straight-cable lengths failed: {dk.message}"),
                    (res, None))
        err = float(np.linalg.norm(dk.position - t))
        rot = rotation_angle_deg(rotation(dk.angles, r.dim), rotation(goal_angles, r.dim)) if r.rigid else 0.0
        step = (t, dk.position, dk.angles, dk.forces)
        return BodySagCost(L0, dk.position, dk.angles, err, rot), (res, (step, None if chain is None else chain[0]))

    def _closed_forms(self, pts: np.ndarray, angles):
        """``_closed_form`` at every row of pts with one orientation (``angles`` [rad] or None),
        stacked, with the straight cables' forces (``cable_guess``): (rows with a closed form,
        L0 (m, n), angles (m, n_angles), forces (m, n, dim))."""
        r = self.robot
        a = np.zeros(r.n_angles) if angles is None else np.asarray(angles, dtype=float)
        R = rotation(a, r.dim) if r.rigid else np.eye(r.dim)
        att = pts[:, None, :] + (r.attachments @ R.T)[None]
        d = r.anchors[None] - att  # toward the anchors
        l = np.linalg.norm(d, axis=2)
        with np.errstate(all="ignore"):
            u = d / l[..., None]
            if r.rigid:  # statics.verify.wrench: the forces, then their moments about the centre of mass
                arm = np.broadcast_to(((r.attachments - r.com) @ R.T)[None], u.shape)
                mom = arm[..., 0:1] * u[..., 1:2] - arm[..., 1:2] * u[..., 0:1] if r.dim == 2 else np.cross(arm, u)
                W = np.concatenate([u, mom], axis=2)  # (K, n, dof): A^T
            else:
                W = u
            b = np.zeros(r.dof)
            b[r.dim - 1] = r.weight
            good, T = least_norm_tensions_many(W, b, *self._bounds)
            good &= np.all(l > 0, axis=1)
            L0 = l / (1 + T / r.EA)
            f = u * T[..., None]
            F = np.concatenate([-f[..., :-1], (f[..., -1] + r.weight_per_length * L0)[..., None]], axis=2)
        idx = np.flatnonzero(good)
        return idx, L0[idx], np.broadcast_to(a, (idx.size, r.n_angles)).copy(), F[idx]

    def along(self, targets, angles=None) -> list[BodySagCost]:
        """``at`` for many poses at once (rows of targets [m]; angles: one row per pose [rad], or
        None): the straight model's lengths of each in closed form, then every DK together
        (``direct.batch.solve_many``, each from its own pose with the straight cables' forces, the
        start of a one-off ``at``); the others (no closed form, or not solved by the batch) by
        ``at``, chained along the list. The same numbers as ``at`` pose by pose, to rounding."""
        r = self.robot
        pts = np.asarray(targets, dtype=float).reshape(-1, r.dim)
        K = pts.shape[0]
        rows = [None] * K if angles is None else list(np.asarray(angles, dtype=float).reshape(K, r.n_angles))
        out: list[BodySagCost | None] = [None] * K
        one = angles is None or bool(np.all(np.asarray(angles, dtype=float).reshape(K, r.n_angles) == rows[0]))
        if one and not self.free:  # one orientation for all: stacked
            idx, L0, A, F = self._closed_forms(pts, rows[0])
        else:
            closed = [self._closed_form(pts[k], rows[k]) for k in range(K)]
            idx = [k for k in range(K) if closed[k] is not None]
            L0 = np.array([closed[k][0] for k in idx]).reshape(len(idx), r.n)
            A = np.array([closed[k][1] for k in idx]).reshape(len(idx), r.n_angles)
            F = []
            for j, k in enumerate(idx):
                l = np.linalg.norm(r.attachment_world(pts[k], A[j]) - r.anchors, axis=1)
                h, V = cable_guess(r, pts[k], A[j], r.EA * (l / L0[j] - 1.0), L0[j])  # T from L0 = l / (1 + T/EA)
                F.append(np.column_stack([h, V]))
            F = np.array(F).reshape(len(idx), r.n, r.dim)
        if len(idx):
            many = solve_many(r, L0, pts[idx], A, F, compiled=self._compiled)
            for j, k in enumerate(idx):
                if many.solved[j]:
                    pos, ang = many.position[j], many.angles[j]
                    rot = rotation_angle_deg(rotation(ang, r.dim), rotation(A[j], r.dim)) if r.rigid else 0.0
                    out[k] = BodySagCost(L0[j], pos, ang, float(np.linalg.norm(pos - pts[k])), rot)
        warm = None
        for k in range(K):
            if out[k] is None:
                out[k], warm = self.at(pts[k], rows[k], warm)
            else:
                warm = None
        return out
