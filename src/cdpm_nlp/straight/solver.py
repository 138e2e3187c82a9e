"""What ignoring sag costs, for every robot kind: where the lengths of a straight-cable model really
put the end-effector.

A straight-cable tool (CASPR-like) models each cable as a weightless elastic bar along its chord.
Its lengths at a pose are those of the same robot with massless cables (``straight_robot``):
L0_i = l_i / (1 + T_i/EA_i) with the tensions T_i of its minimum-2-norm distribution (the 'tension'
objective on the weightless copy, bounds held, no sag bound). Where those tensions lie strictly
within every cable's bounds they are that IK's optimum in closed form (``straight.closed``: the
tension objective is then a convex QP whose bounds are inactive) and are used directly, after a
check of the balance. Given to the winches of the real robot (heavy, sagging cables), the lengths
put the end-effector where its direct problem says, started at the target pose: the differences
are the position error [m] and, for a rigid platform, the rotation error [deg] (the angle of
R_dk R_target^T). With a free orientation (``free_orientation``, or a rigid platform whose
orientation follows from equilibrium) the straight model is asked the position alone, its own
orientation free (within the same bound), and the rotation error is measured from the orientation
it chose. Both solves are this tool's own, verified as every answer is.

What differs by robot kind is the strategy each solve calls: the planar point mass's exact ones
(``inverse.scan``, ``direct.paper``, as ``InverseSolver`` and ``DirectSolver`` pick them), the
general ones (``inverse.pose``, ``direct.pose``) for every other kind; they are called directly,
with the angles in radians. Along a chain of targets every kind's DK continues by Newton's method
on the general square system (``direct.pose.BodyDirect.continued``), and ``along`` solves every DK
of a list at once (``direct.batch.solve_many``).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from cdpm_nlp.direct.batch import solve_many
from cdpm_nlp.direct.paper import DirectSolver as PaperDirect
from cdpm_nlp.direct.pose import BodyDirect, continuation
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.inverse.scan import InverseSolver as ScanInverse
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.model.rotations import rotation
from cdpm_nlp.model.settings import InverseSettings, tension_bounds
from cdpm_nlp.statics.start import cable_guess
from cdpm_nlp.straight.closed import closed_form, closed_forms
from cdpm_nlp.straight.cost import SagCost, rotation_angle_deg, straight_robot


class SagCostSolver:
    """Straight-cable lengths and the pose they really give, for targets of one robot (any kind).

    ``compiled``: the general DK's Newton functions compiled to C (``compiled.jit``), for paths and
    sweeps; a planar point mass's batch is compiled always and its continuation runs on CasADi's VM
    (compiled, its small functions gain 0.02 ms per sample, not their build).
    ``free_orientation`` (rigid platforms): the straight model picks its own orientation, within
    ``orientation_bound`` [rad]. ``general``: a planar point mass solved by the general strategies
    too (they run every kind; a cross-check of its exact ones)."""

    def __init__(self, robot: Robot, settings: InverseSettings | None = None, *, compiled: bool = False,
                 free_orientation: bool = False, orientation_bound: float | None = None,
                 general: bool = False) -> None:
        s = settings or InverseSettings()
        self.robot = robot
        self.free = bool(robot.rigid and (free_orientation or robot.orientation_from_equilibrium))
        self.orientation_bound = orientation_bound
        # Straight cables pull along their chords, f_i = T_i u_i with T_i >= T_min: the tension
        # objective is then a convex QP in the T_i, with one optimum, so no global scan is needed.
        straight = replace(s, lambda_max=math.inf, objective="tension", fixed=(), global_search="never")
        self._paper = robot.planar_point and not general
        if self._paper:
            self._ik = ScanInverse(straight_robot(robot), straight)
            self._dk = PaperDirect(robot)
        else:
            self._ik = BodyInverse(straight_robot(robot), straight, compiled=compiled)
        self._body = BodyDirect(robot, compiled=compiled and not self._paper)
        self._batch_compiled = compiled or self._paper
        self._bounds = tension_bounds(robot.cables, s, robot.weight)

    # ------------------------------------------------------------------ the strategies by robot kind
    def _start(self, t):
        """A planar point mass's cold IK start, (H, V, L0) of straight cables at t with the least-norm
        tensions (held to the minimum): near the straight model's answer, instead of a DK of
        weightless cables (which is degenerate for its slack cables)."""
        r = self.robot
        d = np.asarray(t) - r.anchors
        l = np.hypot(*d.T)
        T = np.linalg.pinv((-d / l[:, None]).T) @ np.array([0.0, r.weight])
        T = np.maximum(T, 2 * self._ik.settings.min_tension_ratio * r.weight)
        return T * d[:, 0] / l, T * (-d[:, 1]) / l, l / (1 + T / r.EA)

    def _straight(self, t, angles, warm):
        """The straight model's IK at t (angles [rad] or None): (L0, its angles, a planar point
        mass's tensions T [N] or None, the warm start for the next target), or why it failed."""
        if self._paper:
            res = self._ik.solve(t, required=False, warm=warm if warm is not None else self._start(t))
            if not res.reached:
                return f"straight-cable IK {res.status.value}: {res.reason}"
            H, V, L0 = res.raw
            return L0, np.zeros(0), np.hypot(H, V), res.warm
        free = self.free
        res = self._ik.solve(t, None if free else angles, warm=warm, free_orientation=free,
                             orientation_bound=self.orientation_bound if free else None)
        if not res.reached:
            return f"straight-cable IK {res.status.value}: {res.reason}"
        return np.array([c.L0 for c in res.cables]), np.asarray(res.angles, dtype=float), None, res

    def _real(self, L0, t, angles, T):
        """The real robot's DK of the lengths L0 from the pose (t, angles) (a planar point mass's
        from the forces of straight cables with the tensions T too): (position, angles, per cable
        (h, V)), or why it failed."""
        if self._paper:
            h, V = cable_guess(self.robot, t, angles, T, L0)
            d = self._dk.solve(L0, trial=t, guess=(h[:, 0], V))
            if not d.solved:
                d = self._dk.solve(L0, trial=t)
            if not d.solved:
                return f"DK of the straight-cable lengths failed: {d.message}"
            return d.position, np.zeros(0), np.column_stack([[c.H for c in d.cables], [c.V for c in d.cables]])
        d = self._body.solve(L0, start=(t, angles), describe=False)
        if not d.solved:
            return f"DK of the straight-cable lengths failed: {d.message}"
        return d.position, d.angles, d.forces

    # ------------------------------------------------------------------ every kind
    def _cost(self, t, L0, pose, goal) -> SagCost:
        """The sag cost at t of the lengths L0 whose real pose is (position, angles) and whose
        straight model's orientation is ``goal`` [rad]; a failed one where ``pose`` is why."""
        r = self.robot
        key = tuple(t.tolist())
        if isinstance(pose, str):
            return SagCost(key, L0, None, math.nan, pose, None, math.nan if r.rigid else None)
        pos, ang = pose[0], pose[1]
        rot = rotation_angle_deg(rotation(ang, r.dim), rotation(goal, r.dim)) if r.rigid else None
        return SagCost(key, L0, pos, math.hypot(*(pos - t).tolist()), "", ang if r.rigid else None, rot)

    def at(self, target, angles=None, warm=None) -> tuple[SagCost, object]:
        """The sag cost at the pose (target [m], angles [rad]; None: zero or, with a free
        orientation (``free``), the straight model's own) and a warm start for the next pose (the
        straight model's answer and the real robot's last equilibria, from which its DK continues)."""
        r = self.robot
        t = np.asarray(target, dtype=float).reshape(r.dim)
        a = np.zeros(r.n_angles) if angles is None else np.asarray(angles, dtype=float)
        w_ik, chain = warm if warm is not None else (None, None)
        closed = None if self.free else closed_form(r, self._bounds, t, a)
        if closed is not None:
            (L0, T), goal = closed, a
        else:
            got = self._straight(t, angles, w_ik)
            if isinstance(got, str):
                return self._cost(t, None, got, None), None
            L0, goal, T, w_ik = got
        start = continuation(chain, t)  # from the last equilibria along a path or a grid column
        d = None if start is None else self._body.continued(L0, *start, describe=False)
        pose = (d.position, d.angles, d.forces) if d is not None and d.solved else self._real(L0, t, goal, T)
        cost = self._cost(t, L0, pose, goal)
        if isinstance(pose, str):
            return cost, (w_ik, None)
        return cost, (w_ik, ((t, *pose), None if chain is None else chain[0]))

    def along(self, targets, angles=None) -> list[SagCost]:
        """``at`` for many poses at once (rows of targets [m]; angles: one row per pose [rad], or
        None): the straight model's lengths of each in closed form, then every DK together
        (``direct.batch.solve_many``, each from its own pose with the straight cables' forces: no
        pose depends on another); the others (no closed form, or not solved by the batch) by
        ``at``, chained along the list. The same numbers as ``at`` pose by pose, to rounding."""
        r = self.robot
        pts = np.asarray(targets, dtype=float).reshape(-1, r.dim)
        K = pts.shape[0]
        rows = [None] * K if angles is None else list(np.asarray(angles, dtype=float).reshape(K, r.n_angles))
        out: list[SagCost | None] = [None] * K
        if K and not self.free:
            a = np.zeros((1, r.n_angles)) if angles is None else np.array(rows).reshape(K, r.n_angles)
            if len(a) > 1 and np.all(a == a[0]):
                a = a[:1]  # one orientation for all
            ok, L0, F = closed_forms(r, self._bounds, pts, a)
            idx = np.flatnonzero(ok)
            if idx.size:
                A = np.broadcast_to(a, (K, r.n_angles))[idx]
                many = solve_many(r, L0[idx], pts[idx], A, F[idx], compiled=self._batch_compiled)
                for j in np.flatnonzero(many.solved):
                    k = idx[j]
                    out[k] = self._cost(pts[k], L0[k], (many.position[j], many.angles[j]), A[j])
        warm = None
        for k in range(K):
            if out[k] is None:
                out[k], warm = self.at(pts[k], rows[k], warm)
            else:
                warm = None
        return out
