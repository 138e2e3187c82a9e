"""A grid column through the exported C step (``ctrack``), for large sweeps.

A column is two warm chains, bottom-up: Lambda* (objective 'max' without a sag bound) and the
requested objective at Lambda_max (``grid_point.solve_point``). Where ``solve_point`` would keep the
warm local answer, the C step gives it: a point is the C step's when it certifies the step, the
independent check holds (``Tracker.check``) and the answer is not one where the solve strategy
would scan the family (``ik_seeds.FamilySeeds.risky_at``: a cable near its anchor's vertical or near
its minimum end tension). Everywhere else the point is ``solve_point``'s, from the same warm starts
(the C state is the Python chain's warm start, ``Tracker.warm``), and the chains resume in C from its
answers. So a column's numbers are those of the Python chain (to rounding), whichever part solved
each point. A chain runs through the C step in one call over as many points as it certifies, and
the answers are checked together. The boundary's regula falsi along a grid edge is such a chain too
(``StarChain``).

A library is built per domain (the sides of the anchors' verticals) only where the grid has at least
TRACK_MIN_POINTS points in it: a build costs about 1.5 s once (then it is cached), a point saves
about 1 ms.
"""
from __future__ import annotations

import math
import time

import numpy as np

from cdpm_nlp.export import ctrack
from cdpm_nlp.workspace.grid_point import PointData, SweepSettings, nan_point, solve_point

TRACK_MIN_POINTS = 500  # grid points of a domain for its libraries to be built
# Newton iterations per step at most: a grid step is longer than a path's. With the controller's
# step (``export.DEFAULT_ITERATIONS``, 4) 168 of the CSA sweep's chained points fell back to Python
# for want of convergence, with 8 iterations 16. The Python chain allows 40, so a step that
# converges within these follows its Newton iterates to the same answer
ITERATIONS = 8


def domains(anchors_x: np.ndarray, xs: np.ndarray, ny: int) -> frozenset | None:
    """The sides (as ``Tracker.sides``) with at least TRACK_MIN_POINTS grid points, or None when
    there is none or the C step is off."""
    if not ctrack.enabled():
        return None
    d = np.asarray(xs, dtype=float)[:, None] - np.asarray(anchors_x, dtype=float)[None]
    off = np.all(d != 0, axis=1)
    sides, counts = np.unique(np.where(d[off] > 0, 1, -1), axis=0, return_counts=True)
    keep = frozenset(tuple(int(v) for v in row) for row, c in zip(sides, counts) if c * ny >= TRACK_MIN_POINTS)
    return keep or None


class Column:
    """The two trackers of a column's chains for one solver and sweep settings."""

    def __init__(self, solver, s: SweepSettings, sides: frozenset) -> None:
        self.solver, self.s = solver, s
        fx = solver._arguments(None, "max", None)[2]
        self.star = ctrack.Tracker(solver, "max", math.inf, fx, sides, ITERATIONS)
        self.obj = (None if s.objective == "max" else
                    ctrack.Tracker(solver, s.objective, s.lambda_max, fx, sides, ITERATIONS))
        self._states = solver.direct._states

    def solve(self, x: float, ys) -> list[PointData]:
        """The column's points, bottom-up. The C step runs each chain over as many points as it
        certifies in one call; its answers are taken up to the first it does not certify or that
        ``_accepted`` refuses, and that point is ``solve_point``'s (then both chains resume from
        its answers): the same sequence of steps and solves as point by point."""
        T = np.column_stack([np.full(len(ys), float(x)), np.asarray(ys, dtype=float)])
        chords = np.hypot(T[:, None, 0] - self.solver.robot.anchors[None, :, 0],
                          T[:, None, 1] - self.solver.robot.anchors[None, :, 1])
        out: list[PointData] = []
        warm = (None, None)  # solve_point's warm starts, where the last point was its own
        self.star.unload()
        if self.obj is not None:
            self.obj.unload()
        while len(out) < len(T):
            i, t0 = len(out), time.perf_counter()
            k = 0
            if self.star.loaded:
                recs = self.star.run(T[i:])
                k = self._accepted(self.star, recs, T[i:])
                self.star.keep(recs, k)
                lam = np.max(recs["L0"][:k] / chords[i:i + k], axis=1) if k else np.empty(0)
                self._objective(T[i:i + k], chords[i:i + k], recs[:k], lam, out, t0)
            if len(out) < len(T):  # the point the C step did not take
                if self.star.loaded:  # the chains so far were the C step's: its states are the warm starts
                    warm = (self.star.warm(), self.obj.warm() if self.obj is not None and self.obj.loaded else None)
                pd, warm = solve_point(self.solver, T[len(out)], self.s, warm)
                self.star.load_warm(warm[0])
                if self.obj is not None:
                    self.obj.load_warm(warm[1])
                out.append(pd)
        return out

    def _accepted(self, tr: ctrack.Tracker, recs: np.ndarray, T: np.ndarray) -> int:
        """How many of the C step's records (the first ones) ``solve_point`` would keep as its warm
        local answers: each checked independently, and not where the solve strategy would scan
        the family (``FamilySeeds.risky_many``)."""
        if recs.size == 0:
            return 0
        ok = tr.check(recs, T) & ~self.solver.family.risky_many(T[:recs.size], recs["H"], recs["V"], recs["L0"],
                                                                 tr.lib.baked.tmin)
        return int(np.argmin(ok)) if not ok.all() else int(recs.size)

    def _objective(self, T, chords, star, lam, out: list, t0: float) -> None:
        """The points of the C step's Lambda* answers ``star`` (Lambda* ``lam``): unreachable above
        Lambda_max, else the requested objective there by its own chain (C step, then solver)."""
        n, s = self.solver.robot.n, self.s
        j = 0
        while j < T.shape[0]:
            if s.beyond(lam[j]):
                if self.obj is not None:
                    self.obj.unload()  # solve_point's next objective solve starts cold
                out.append(nan_point(n, "unreachable", float(lam[j]), 0.0, "needs a larger Lambda_max"))
            elif self.obj is None:
                out.append(self._point(float(lam[j]), star["H"][j], star["V"][j], star["L0"][j], chords[j]))
            else:
                stretch = j + int(np.argmax(np.append(s.beyond(lam[j:]), True)))
                k = 0
                if self.obj.loaded:
                    recs = self.obj.run(T[j:stretch])
                    k = self._accepted(self.obj, recs, T[j:stretch])
                    self.obj.keep(recs, k)
                    for q in range(k):
                        out.append(self._point(float(lam[j + q]), recs["H"][q], recs["V"][q], recs["L0"][q],
                                               chords[j + q]))
                j += k
                if j < stretch:  # the objective by the solver, from its chain's warm start or Lambda*'s answer
                    start = (self.obj.warm() if self.obj.loaded else
                             (star["H"][j].copy(), star["V"][j].copy(), star["L0"][j].copy()))
                    res = self.solver.solve(T[j], objective=s.objective, lambda_max=s.lambda_max, warm=start,
                                            required=False)
                    if res.reached:
                        self.obj.load_warm(res.warm)
                        out.append(self._point(float(lam[j]), *res.raw, chords[j]))
                    else:
                        self.obj.unload()
                        out.append(nan_point(n, "failed", float(lam[j]), 0.0, res.reason))
                    j += 1
                continue
            j += 1
        # the C step's points share their batch's time
        m = T.shape[0]
        for pd in out[len(out) - m:]:
            pd.time = (time.perf_counter() - t0) / max(m, 1)

    def _point(self, req, H, V, L0, chord) -> PointData:
        r = self.solver.robot
        ta, te, length, _ = self._states(H, V, L0, r.weight_per_length, r.EA)
        return PointData("reached", req, np.asarray(L0) / chord, np.asarray(te, dtype=float).ravel(),
                         np.asarray(ta, dtype=float).ravel(), np.asarray(L0, dtype=float).copy(),
                         np.asarray(length, dtype=float).ravel(), 0.0)


class StarChain:
    """Lambda* along a sequence of nearby targets (the boundary's regula falsi), each solve from the
    last answer: by the C step where ``Column._accepted`` takes it (``column``; None: never), else by
    ``solve(target, warm)`` -> (Lambda*, warm start or None: the last one is kept)."""

    def __init__(self, column: Column | None, solve) -> None:
        self.column, self.solve, self.warm = column, solve, None
        if column is not None:
            column.star.unload()

    def __call__(self, target) -> float:
        target = np.asarray(target, dtype=float)
        tr = self.column.star if self.column is not None else None
        if tr is not None and tr.loaded:
            rec = tr.run(target[None])
            k = self.column._accepted(tr, rec, target[None])
            tr.keep(rec, k)
            if k:
                return float(np.max(rec["L0"][0] / np.hypot(*(target - self.column.solver.robot.anchors).T)))
            self.warm = tr.warm()
        lam, warm = self.solve(target, self.warm)
        if warm is not None:
            self.warm = warm
            if tr is not None:
                tr.load_warm(warm)
        return lam


__all__ = ["Column", "StarChain", "TRACK_MIN_POINTS", "domains"]
