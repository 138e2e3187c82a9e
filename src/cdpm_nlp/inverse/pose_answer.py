"""Candidates and answers of the body IK (``inverse.pose``): a solver's point verified independently
(``statics.verify``) and against every bound, and a verified candidate assembled into the reached
result (stability from the stiffness, cable states, active bounds)."""
from __future__ import annotations

import math
import time

import numpy as np

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.statics.verify import FORCE_TOL, check, position_tol
from cdpm_nlp.direct.pose import parameters, scales, stiffness
from cdpm_nlp.inverse.pose_nlp import BodyProblemData
from cdpm_nlp.direct.result import cable_states
from cdpm_nlp.inverse.result import InverseResult
from cdpm_nlp.compiled.status import IKStatus, SolverStatus

BOUND_TOL = 1e-9  # relative slack of the bounds in the independent check
ACTIVE_TOL = 1e-7  # relative distance at which a bound is reported active


class Answers:
    """Verification and result assembly for one robot's IK (``data``: its problem data)."""

    def __init__(self, robot: Robot, data: BodyProblemData, compiled: bool = False) -> None:
        self.robot, self.data, self.compiled = robot, data, compiled
        self.misses: dict = {}  # Lambda_max -> (relative shortfall, text): the nearest miss at the pose

    def _missed(self, cand, lam_max: float) -> None:
        """Remember the bound a verified point comes closest to meeting (the best kept per Lambda_max)."""
        ta, te = self.tensions(cand)
        d, out = self.data, []
        for i in range(self.robot.n):
            c = f"cable {i + 1}"
            if cand["lam"][i] > lam_max * (1 + BOUND_TOL):
                out.append((cand["lam"][i] / lam_max - 1, f"{c}'s Lambda {cand['lam'][i]:.6g} above Lambda_max "
                                                          f"{lam_max:g}"))
            top = max(ta[i], te[i])
            if top > d.tmax[i] * (1 + BOUND_TOL):
                cap = "the default cap max_strain*EA" if d.no_max[i] else "max_tension"
                out.append((top / d.tmax[i] - 1, f"{c}'s tension {top:.6g} N above {cap} {d.tmax[i]:.6g} N"))
            if te[i] < d.tmin[i] * (1 - BOUND_TOL):
                out.append((1 - te[i] / d.tmin[i], f"{c}'s end tension {te[i]:.6g} N below min_tension "
                                                   f"{d.tmin[i]:.6g} N"))
        if not out:
            return
        worst = max(out)
        text = "; ".join(t for _, t in sorted(out, reverse=True)[:2])
        if lam_max not in self.misses or worst[0] < self.misses[lam_max][0]:
            self.misses[lam_max] = (worst[0], text)

    def _unclosed(self, h, V, L0, t, ang, error: float, lam_max: float) -> None:
        """Remember a solver's point whose cables do not reach the platform (the smallest miss kept)
        and the bounds it sits on: those leave no room."""
        key = ("unclosed", lam_max)
        if key in self.misses and self.misses[key][0] <= error:
            return
        r, d = self.robot, self.data
        ta, te = self.tensions({"h": h, "V": V, "L0": L0})
        lam = L0 / np.linalg.norm(r.attachment_world(t, ang) - r.anchors, axis=1)
        on = []
        for i in range(r.n):
            c = f"cable {i + 1}"
            if math.isfinite(d.tmax[i]) and max(ta[i], te[i]) >= d.tmax[i] * (1 - 1e-6):
                on.append(f"{c} at {'the default cap max_strain*EA' if d.no_max[i] else 'max_tension'} "
                          f"{d.tmax[i]:.6g} N")
            if d.tmin[i] > 0 and te[i] <= d.tmin[i] * (1 + 1e-6):
                on.append(f"{c} at min_tension {d.tmin[i]:.6g} N")
            if math.isfinite(lam_max) and lam[i] >= lam_max * (1 - 1e-6):
                on.append(f"{c} at Lambda_max {lam_max:g}")
        self.misses[key] = (error, ", ".join(on))

    def hint(self, lam_max: float) -> str:
        """For a 'failed' verdict: the nearest miss at this pose (a verified equilibrium off a bound,
        else the solver's best point, off the platform), or ''."""
        got = [m for k, m in self.misses.items() if k in (lam_max, math.inf)]
        if got:
            short, text = min(got)
            return (f"; closest: a verified equilibrium with {text} (short by {100 * short:.3g} %): relax that "
                    "bound (the scenario's cable or inverse settings) or move the target")
        got = [m for k, m in self.misses.items() if k in (("unclosed", lam_max), ("unclosed", math.inf))]
        if not got:
            return ""
        error, on = min(got)
        if not on:
            return f"; closest: the solver's best point leaves a cable end {error:.3g} m off the platform"
        return (f"; closest: the solver's best point leaves a cable end {error:.3g} m off the platform, with {on}: "
                "these bounds leave no room here; relax them (the scenario's cable or inverse settings) or move "
                "the target")

    def candidate(self, prob, x, t, a, obj, status):
        """The verified candidate of the NLP point x at pose (t, a) (None unless it passes the
        independent check and every bound, prescribed cables included), with its objective value."""
        r = self.robot
        h, V, L0, ang = self.data.unpack(prob, x, a)
        ver = check(r, t, ang, h, V, L0)
        if not ver.ok(position_tol(r)):
            if math.isfinite(ver.max_position_error) and max(ver.equilibrium_error, ver.moment_error) <= FORCE_TOL:
                self._unclosed(h, V, L0, t, ang, float(ver.max_position_error), prob["lambda_max"])
            return None
        P = r.attachment_world(t, ang)
        lam = L0 / np.linalg.norm(P - r.anchors, axis=1)
        cand = dict(h=h, V=V, L0=L0, angles=ang, lam=lam, ver=ver, status=status, prob=prob, target=t)
        if not self.within(cand, prob["lambda_max"]):
            self._missed(cand, prob["lambda_max"])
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

    def reached(self, cand, base: dict, t0: float, optimal: bool) -> InverseResult:
        """The reached result of a verified candidate, with its stability and cable states."""
        r = self.robot
        t, ang, h, V, L0 = cand["target"], cand["angles"], cand["h"], cand["V"], cand["L0"]
        Lr, Fr = scales(r, L0)
        x = np.concatenate([t / Lr, ang, np.column_stack([h, V]).ravel() / Fr])
        K = stiffness(r, x, np.concatenate([parameters(r, Lr, Fr), L0 / Lr]), Lr, Fr, self.compiled)
        eig = np.linalg.eigvalsh(K)
        return InverseResult(IKStatus.REACHED, **base, cables=cable_states(r, t, ang, h, V, L0),
                                 position=t, angles=ang, verification=cand["ver"], stable=bool(np.all(eig > 0)),
                                 stiffness_eigenvalues=eig, active=self.active(cand, base["lambda_max"]),
                                 solver_status=cand["status"], iterations=cand["iterations"],
                                 solve_time=time.perf_counter() - t0, method=cand.get("method", "multistart"),
                                 optimal=optimal,
                                 duals=cand.get("duals") if optimal else None)


def unreached(base: dict, req, cert: str | None, bound: float | None, hint: str, t0: float) -> InverseResult:
    """The verdict where no solution within the sag bound was found: ``req`` the verified min-max
    Lambda optimum without the bound (None: none), ``cert`` the sag-bounded certificate's reason
    (None: it does not hold), ``bound`` its certified Lambda bound."""
    lam_max = base["lambda_max"]
    if req is None:
        if cert is not None:
            more = "" if bound is None else f"; certified: no lengths with every Lambda <= {bound:.4g} reach it"
            return InverseResult(IKStatus.UNREACHABLE, **base, required_lambda_bound=bound,
                                     reason=f"no lengths within Lambda_max = {lam_max:g} reach it{more}: {cert}",
                                     proof="sag-bounded cone of chords (exact certificate at this Lambda_max); "
                                     "no verified min-max Lambda optimum (required Lambda* unknown)",
                                     solve_time=time.perf_counter() - t0, method="proof")
        return InverseResult(IKStatus.FAILED, **base, reason="no verified solution from any start, and no "
                                 "verified min-max Lambda optimum: no verdict" + hint, solver_status=SolverStatus.ERROR,
                                 solve_time=time.perf_counter() - t0, method="multistart")
    need = float(np.max(req["lam"]))
    local = f"min-max Lambda optimum from {req.get('starts', 'several')} starts (local, not certified global)"
    return InverseResult(IKStatus.UNREACHABLE, **base, required_lambda=need, reason=f"needs Lambda_max >= {need:.6g}",
                             proof=local if cert is None else
                             f"sag-bounded cone of chords (exact certificate at this Lambda_max); required Lambda*: {local}",
                             solver_status=req["status"], solve_time=time.perf_counter() - t0, method="multistart")
