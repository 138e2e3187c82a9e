"""The rival branches of a planar point mass's tracked path: where a sample's answer may not be the
global optimum (``inverse.scan_seeds.FamilySeeds.risky``: a cable near its anchor's vertical or near
its end-tension floor) the best members of the solution family's other branches are polished, as a
one-off solve does (``InverseSolver.solve``, step 2), and the best one is held against the tracked
answer. Along one risky stretch the family is scanned at its first sample, wherever the target is
on an anchor's vertical or has crossed one since the last scan (where branches of the family are
born and end), at a step that is not smooth (the tracked branch may have ended) and every
RESCAN_EVERY samples; a better rival found at a scan is walked back over the samples since the
previous scan (``paths.follow``), so that the place where it overtakes is found to the sample.
With ``global_search: never`` (local solves only) no scan is made: the path follows its branch.
"""
from __future__ import annotations

import time

import numpy as np

from cdpm_nlp.inverse.result import Run
from cdpm_nlp.inverse.scan import InverseSolver
from cdpm_nlp.inverse.scan_seeds import SEED_BETTER
from cdpm_nlp.paths.seams import VALUE_REL, objective_values

RESCAN_EVERY = 25  # samples of one risky stretch between two scans of the family
SEED_MARGIN = 5e-2  # as inverse.scan: a member this much worse (estimated) than the answer is not polished


class Rivals:
    """The scans of one path's risky stretches (``solver``: the full strategy's InverseSolver)."""

    def __init__(self, solver: InverseSolver, follow: InverseSolver, objective: str) -> None:
        self.solver, self.follow, self.objective = solver, follow, objective
        self.held: dict = {}  # branch -> its polished optimum at the last scan of this stretch
        self.lambda_max, _, self.fixed = solver._arguments(None, objective, None)
        self.last: int | None = None  # the sample of the last scan in this risky stretch (None: none)
        self.sides = None
        self.scans = 0
        self.off = solver.settings.global_search == "never"

    def value(self, target, raw) -> float:
        """The objective of a solution (H, V, L0) at ``target`` (``paths.seams.objective_values``)."""
        H, V, L0 = raw
        r = self.solver.robot
        d = np.asarray(target, dtype=float) - r.anchors
        wl = r.weight_per_length * L0
        return float(objective_values(self.objective, L0 / np.hypot(d[:, 0], d[:, 1]), np.hypot(H, wl - V),
                                      np.hypot(H, V))[0])

    def _sides(self, target) -> np.ndarray:
        return np.sign(np.asarray(target, dtype=float)[0] - self.solver.robot.anchors[:, 0])

    def due(self, k: int, target, risky: bool) -> bool:
        """Is a scan due at sample k (``risky``: its answer is)? Recording a sample without one
        (``passed``) ends the stretch where it is not risky."""
        if not risky or self.off:
            return False
        sides = self._sides(target)
        return self.last is None or k - self.last >= RESCAN_EVERY or bool(np.any(sides != self.sides)) or \
            bool(np.any(sides == 0))

    def passed(self, risky: bool) -> None:
        if not risky:
            self.last, self.held = None, {}

    def first_due(self, k0: int, targets: np.ndarray, risky: np.ndarray) -> int:
        """The first j with a scan due at sample k0 + j (targets[j], risky[j]), the samples before
        it passed; len(targets) if none."""
        for j in range(len(targets)):
            if self.due(k0 + j, targets[j], bool(risky[j])):
                return j
            self.passed(bool(risky[j]))
        return len(targets)

    def scanned(self, k: int, target) -> None:
        """A full solve at sample k scanned the family (where the answer was risky)."""
        self.last, self.sides = k, self._sides(target)

    def scan(self, k: int, target, res):
        """(the best rival better than ``res`` by more than VALUE_REL or None, the sample from which
        to walk it back: the last scan of this stretch, or k where it starts here)."""
        floor = k if self.last is None else self.last
        self.scanned(k, target)
        if self.off:
            return None, floor
        v = self.value(target, res.raw)
        found = [r for r in self._polished(target, res, v)]
        top = min(found, key=lambda r: self.value(target, r.raw), default=None)
        if top is None or self.value(target, top.raw) >= v - VALUE_REL * abs(v):
            return None, floor
        return top, floor

    def _polished(self, target, res, v: float) -> list:
        """The polished optima of the family's other branches at ``target`` (``InverseSolver.solve``'s
        step 2 from the answer ``res`` of objective ``v``), as reached results."""
        s, fam = self.solver, self.solver.family
        t = np.asarray(target, dtype=float)
        obj, lm, fx = self.objective, self.lambda_max, self.fixed
        self.scans += 1
        known = fam.branch(res.raw)
        outs, found, held = [], [], {}
        for seed, estimate in fam.seeds(t, fx, obj, lm, thorough=False):
            if estimate > v * (1 + SEED_MARGIN):
                break
            b = fam.branch(seed)
            if b in held:
                continue  # this branch's optimum is in hand (continued from the last scan)
            if b != known or estimate < v * (1 - SEED_BETTER):
                # a branch polished at the last scan: its optimum continued from there (a Newton
                # solve, against an IPOPT polish)
                before = self.held.get(b)
                if before is not None:
                    c = self.follow.solve(t, objective=obj, warm=before.warm if before.warm is not None else
                                          before.raw, required=False)
                    if c.reached:
                        found.append(c)
                        held[b] = c
                        continue
                outs.append((b, fam.polish(t, obj, lm, fx, seed, patient=False)))
        outs += [(None, s.local.verified(t, obj, lm, fx, raw)) for raw in s._projected(t, obj, lm, fx)]
        base = dict(target=(float(t[0]), float(t[1])), lambda_max=lm, objective=obj,
                    fixed=tuple((i + 1, x) for i, x in fx), robot=s.robot)
        for b, out in outs:
            run = Run(time.perf_counter(), base)
            if run.add(out):
                r = s._reached(run)
                found.append(r)
                if b is not None:  # (by the seed's branch, as the next scan's seeds are)
                    held.setdefault(b, r)
        self.held = held
        return found
