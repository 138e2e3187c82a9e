"""A grid column through the exported C step (``ctrack``), for large sweeps.

A column is two warm chains, bottom-up: Lambda* (objective 'max' without a sag bound) and the
requested objective at Lambda_max (``workspace.solve_point``). Where ``solve_point`` would keep the
warm local answer, the C step gives it: a point is the C step's when it certifies the step, the
independent check holds (``Tracker.check``) and the answer is not one where the solve strategy
would scan the family (``ik_seeds.FamilySeeds.risky_at``: a cable near its anchor's vertical or near
its minimum end tension). Everywhere else the point is ``solve_point``'s, from the same warm starts
(the C state is the Python chain's warm start, ``Tracker.warm``), and the chains resume in C from its
answers. So a column's numbers are those of the Python chain (to rounding), whichever part solved
each point.

A library is built per domain (the sides of the anchors' verticals) only where the grid has at least
TRACK_MIN_POINTS points in it: a build costs about 1.5 s once (then it is cached), a point saves
about 1 ms.
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import ctrack
from .workspace import PointData, SweepSettings, _nan_point, solve_point

TRACK_MIN_POINTS = 500  # grid points of a domain for its libraries to be built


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
        self.star = ctrack.Tracker(solver, "max", math.inf, fx, sides)
        self.obj = None if s.objective == "max" else ctrack.Tracker(solver, s.objective, s.lambda_max, fx, sides)
        self._states = solver.direct._states

    def solve(self, x: float, ys) -> list[PointData]:
        out = []
        warm = (None, None)  # solve_point's warm starts, where the last point was its own
        self.star.unload()
        if self.obj is not None:
            self.obj.unload()
        for y in ys:
            t0 = time.perf_counter()
            target = np.array([x, y], dtype=float)
            pd = self._tracked(target, t0) if self.star.loaded else None
            if pd is None:
                if self.star.loaded:  # the chains so far were the C step's: its states are the warm starts
                    warm = (self.star.warm(), self.obj.warm() if self.obj is not None and self.obj.loaded else None)
                pd, warm = solve_point(self.solver, target, self.s, warm)
                self.star.load_warm(warm[0])
                if self.obj is not None:
                    self.obj.load_warm(warm[1])
            out.append(pd)
        return out

    def _answer(self, tr: ctrack.Tracker, target: np.ndarray):
        """The C step's record at target, or None where solve_point's solve could differ."""
        rec = tr.run(target[None])
        if rec.size and tr.check(rec, target[None])[0] and \
                not self.solver.family.risky_at(target, rec["H"][0], rec["V"][0], rec["L0"][0], tr.lib.baked.tmin):
            return rec[0]
        tr.keep(rec, 0)
        return None

    def _tracked(self, target: np.ndarray, t0: float) -> PointData | None:
        """``solve_point`` at target by the C step, or None (then nothing has changed)."""
        n, s = self.solver.robot.n, self.s
        star = self._answer(self.star, target)
        if star is None:
            return None
        chord = np.hypot(*(target - self.solver.robot.anchors).T)
        req = float(np.max(star["L0"] / chord))
        if req > s.lambda_max * (1 + 1e-9):
            if self.obj is not None:
                self.obj.unload()  # solve_point's next objective solve starts cold
            return _nan_point(n, "unreachable", req, time.perf_counter() - t0, "needs a larger Lambda_max")
        if self.obj is None:
            rec = star
        elif self.obj.loaded and (rec := self._answer(self.obj, target)) is not None:
            pass
        else:  # the objective by the solver, from its chain's warm start or (none) from Lambda*'s answer
            start = self.obj.warm() if self.obj.loaded else (star["H"].copy(), star["V"].copy(), star["L0"].copy())
            res = self.solver.solve(target, objective=s.objective, lambda_max=s.lambda_max, warm=start,
                                    required=False)
            if not res.reached:
                self.obj.unload()
                return _nan_point(n, "failed", req, time.perf_counter() - t0, res.reason)
            self.obj.load_warm(res.warm)
            H, V, L0 = res.raw
            return self._point(req, H, V, L0, chord, t0)
        return self._point(req, rec["H"], rec["V"], rec["L0"], chord, t0)

    def _point(self, req, H, V, L0, chord, t0) -> PointData:
        r = self.solver.robot
        ta, te, length, _ = self._states(H, V, L0, r.weight_per_length, r.EA)
        return PointData("reached", req, np.asarray(L0) / chord, np.asarray(te, dtype=float).ravel(),
                         np.asarray(ta, dtype=float).ravel(), np.asarray(L0, dtype=float).copy(),
                         np.asarray(length, dtype=float).ravel(), time.perf_counter() - t0)


__all__ = ["Column", "TRACK_MIN_POINTS", "domains"]
