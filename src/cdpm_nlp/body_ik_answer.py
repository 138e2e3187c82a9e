"""Candidates and answers of the body IK (``body_ik``): a solver's point verified independently
(``body_check``) and against every bound, and a verified candidate assembled into the reached
result (stability from the stiffness, cable states, active bounds)."""
from __future__ import annotations

import math
import time

import numpy as np

from .body import BodyRobot
from .body_check import check, position_tol
from .body_dk import parameters, scales, stiffness
from .body_ik_nlp import BodyProblemData
from .body_result import BodyInverseResult, cable_states
from .status import IKStatus

BOUND_TOL = 1e-9  # relative slack of the bounds in the independent check
ACTIVE_TOL = 1e-7  # relative distance at which a bound is reported active


class Answers:
    """Verification and result assembly for one robot's IK (``data``: its problem data)."""

    def __init__(self, robot: BodyRobot, data: BodyProblemData, compiled: bool = False) -> None:
        self.robot, self.data, self.compiled = robot, data, compiled

    def candidate(self, prob, x, t, a, obj, status):
        """The verified candidate of the NLP point x at pose (t, a) (None unless it passes the
        independent check and every bound, prescribed cables included), with its objective value."""
        r = self.robot
        h, V, L0, ang = self.data.unpack(prob, x, a)
        ver = check(r, t, ang, h, V, L0)
        if not ver.ok(position_tol(r)):
            return None
        P = r.attachment_world(t, ang)
        lam = L0 / np.linalg.norm(P - r.anchors, axis=1)
        cand = dict(h=h, V=V, L0=L0, angles=ang, lam=lam, ver=ver, status=status, prob=prob, target=t)
        if not self.within(cand, prob["lambda_max"]):
            return None
        for i, v in prob["fixed"]:
            if abs(lam[i - 1] - v) > BOUND_TOL * v:
                return None
        ta, te = self.tensions(cand)
        hi = np.where(P[:, -1] > r.anchors[:, -1], te, ta)
        cand["f"] = {"sum": float(lam.sum()), "max": float(lam.max()),
                     "tension": float(np.sum((hi / r.weight) ** 2))}[obj]
        return cand

    def tensions(self, cand):
        """(anchor, end) tensions [N] of a candidate, computed once."""
        if "tensions" not in cand:
            h2 = np.sum(np.asarray(cand["h"]).reshape(self.robot.n, -1) ** 2, axis=1)
            w = self.robot.weight_per_length
            cand["tensions"] = np.sqrt(h2 + cand["V"] ** 2), np.sqrt(h2 + (w * cand["L0"] - cand["V"]) ** 2)
        return cand["tensions"]

    def within(self, cand, lam_max: float) -> bool:
        """Every sag and tension bound holds (within BOUND_TOL)."""
        ta, te = self.tensions(cand)
        d = self.data
        ok = np.all(cand["lam"] <= lam_max * (1 + BOUND_TOL))
        ok &= np.all(np.maximum(ta, te) <= d.tmax * (1 + BOUND_TOL))
        ok &= np.all(te >= d.tmin * (1 - BOUND_TOL))
        return bool(ok)

    def active(self, cand, lam_max: float) -> tuple[str, ...]:
        """The bounds the answer sits on, named for the output."""
        ta, te = self.tensions(cand)
        d, out = self.data, []
        for i in range(self.robot.n):
            c = f"cable {i + 1}"
            if math.isfinite(lam_max) and cand["lam"][i] >= lam_max * (1 - ACTIVE_TOL):
                out.append(f"{c}: Lambda_max")
            if math.isfinite(d.tmax[i]) and max(ta[i], te[i]) >= d.tmax[i] * (1 - ACTIVE_TOL):
                out.append(f"{c}: {'default cap max_strain*EA' if d.no_max[i] else 'max_tension'}")
            if d.tmin[i] > 0 and te[i] <= d.tmin[i] * (1 + ACTIVE_TOL):
                out.append(f"{c}: min_tension")
        return tuple(out)

    def reached(self, cand, base: dict, t0: float, optimal: bool) -> BodyInverseResult:
        """The reached result of a verified candidate, with its stability and cable states."""
        r = self.robot
        t, ang, h, V, L0 = cand["target"], cand["angles"], cand["h"], cand["V"], cand["L0"]
        Lr, Fr = scales(r, L0)
        x = np.concatenate([t / Lr, ang, np.column_stack([h, V]).ravel() / Fr])
        K = stiffness(r, x, np.concatenate([parameters(r, Lr, Fr), L0 / Lr]), Lr, Fr, self.compiled)
        eig = np.linalg.eigvalsh(K)
        return BodyInverseResult(IKStatus.REACHED, **base, cables=cable_states(r, t, ang, h, V, L0),
                                 position=t, angles=ang, verification=cand["ver"], stable=bool(np.all(eig > 0)),
                                 stiffness_eigenvalues=eig, active=self.active(cand, base["lambda_max"]),
                                 solver_status=cand["status"], iterations=cand["iterations"],
                                 solve_time=time.perf_counter() - t0, method=cand.get("method", "multistart"),
                                 optimal=optimal,
                                 duals=cand.get("duals") if optimal else None)
