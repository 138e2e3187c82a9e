"""What an inverse solve returns, for every robot kind: the result; and for the planar point mass's
strategy (``inverse.scan``) the warm start it offers the next solve and the bookkeeping of one
solve (its best verified answer so far)."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from cdpm_nlp.compiled import newton
from cdpm_nlp.direct.result import CableState, Outcome, number, pose_dict
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.model.rotations import wrapped_degrees
from cdpm_nlp.compiled.status import IKStatus, SolverStatus
from cdpm_nlp.statics.verify import Verification


@dataclass(frozen=True)
class WarmStart:
    """A converged neighbour: its (H, V, L0) [N, N, m], and for the Newton fast path its scaled
    multipliers and active set, valid for the same objective, prescribed cables and sag bound."""

    raw: tuple[np.ndarray, np.ndarray, np.ndarray]
    objective: str
    fixed: tuple[tuple[int, float], ...]
    lambda_max: float
    lam_g: np.ndarray
    lam_x: np.ndarray
    active: newton.ActiveSet
    target: tuple[float, float] = (math.nan, math.nan)
    previous: tuple | None = None  # (target, raw, lam_g) of the solution before it in a chain
    # of a Newton answer to the plain problem (no trust cap or branch rows, no vertical cable): the
    # KKT matrix of its active set at the solution (compiled.newton.NewtonResult.kkt), its x and problem data,
    # from which ``inverse.rates.length_rates`` takes its rates without rebuilding them
    kkt: tuple | None = field(default=None, repr=False, compare=False)

    def fits(self, objective: str, fixed, lambda_max: float) -> bool:
        """Its multipliers and active set belong to this problem (same objective, prescribed
        cables and sag bound)."""
        return self.objective == objective and self.fixed == fixed and self.lambda_max == lambda_max

    def predicted(self, target) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        """(H, V, L0) and multipliers extrapolated along a straight chain of targets (a secant
        predictor), or this solution itself when the chain is not straight."""
        if self.previous is None:
            return self.raw, self.lam_g
        t0, raw0, lam0 = self.previous
        s = newton.secant_factor(t0, self.target, target)
        if s is None:
            return self.raw, self.lam_g
        raw = tuple(a + s * (a - b) for a, b in zip(self.raw, raw0))
        return raw, self.lam_g + s * (self.lam_g - lam0)


@dataclass
class LocalSolution:
    status: SolverStatus
    raw: tuple[np.ndarray, np.ndarray, np.ndarray]
    prob: dict
    iterations: int
    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    method: str
    active: newton.ActiveSet | None = None  # known when a Newton method certified it
    feasible: bool = False  # the independent check holds (whether or not optimality was certified)
    kkt: tuple | None = None  # see WarmStart.kkt: (NewtonResult.kkt, x)


@dataclass(frozen=True)
class InverseResult(Outcome):
    """Outcome of one inverse solve at a target pose, for every robot kind.

    status: reached / unreachable / failed (after verification); cables, position and angles [rad]
    only when reached. target_angles [rad]: the target orientation of a rigid platform (None for
    a point mass; with ``free_orientation`` the search's start). required_lambda: the smallest
    Lambda_max found to reach the target (min-max Lambda solve; None when no Lambda_max does, or
    when it was not computed); required_lambda_bound: where that is unknown, a proven lower bound of
    it (no lengths with every Lambda below it reach the target); ``proof``: what an 'unreachable'
    rests on; active: the bounds the optimum sits on; optimal False: a verified solution whose
    optimality no solver certified.
    """

    status: IKStatus
    target: tuple[float, ...]
    lambda_max: float
    objective: str
    target_angles: np.ndarray | None = None
    cables: tuple[CableState, ...] = ()
    position: np.ndarray | None = None
    angles: np.ndarray | None = None
    required_lambda: float | None = None
    required_lambda_bound: float | None = None
    verification: Verification | None = None
    stable: bool = False
    stiffness_eigenvalues: np.ndarray | None = None
    active: tuple[str, ...] = ()
    reason: str = ""
    proof: str = ""
    solver_status: SolverStatus | None = None
    iterations: int = 0
    solve_time: float = 0.0
    fixed: tuple[tuple[int, float], ...] = ()
    robot: Robot | None = field(default=None, repr=False)
    method: str = ""
    optimal: bool = True
    free_orientation: bool = False
    raw: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(default=None, repr=False)  # planar (H, V, L0)
    warm: WarmStart | None = field(default=None, repr=False)  # the planar point mass's Newton warm start
    duals: tuple | None = field(default=None, repr=False)  # the pose NLP's multipliers, for warm starts

    @property
    def reached(self) -> bool:
        return self.status is IKStatus.REACHED

    @property
    def aspect_ratios(self) -> np.ndarray:
        return np.array([c.aspect_ratio for c in self.cables])

    def cap_note(self) -> str:
        """One line when a 'sum' or 'max' answer sits at the default tension cap (max_strain * EA):
        those objectives pull cables taut, and the cap, not the task, then sets the tensions."""
        if self.objective == "tension" or not any("default cap" in a or "max_strain" in a for a in self.active):
            return ""
        return (f"objective '{self.objective}' put cables at the default tension cap max_strain*EA; "
                "objective 'tension' gives the least tensions that reach the target (--objective tension)")

    def to_dict(self) -> dict:
        r = self.robot
        ang = self.angles if self.angles is not None else self.target_angles
        d = {"status": self.status.value, "target": list(self.target),
             "target_orientation": None if self.target_angles is None or not r.rigid or self.free_orientation
             else wrapped_degrees(self.target_angles),
             "free_orientation": self.free_orientation,
             "lambda_max": number(self.lambda_max), "objective": self.objective,
             "fixed": {str(i): lam for i, lam in self.fixed},  # cable numbers from 1
             "required_lambda": number(self.required_lambda),
             "required_lambda_lower_bound": number(self.required_lambda_bound),
             **pose_dict(r, self.position, ang if self.reached else None),
             "stable": self.stable,
             "stiffness_eigenvalues": None if self.stiffness_eigenvalues is None
             else [float(v) for v in self.stiffness_eigenvalues],
             "robot": r.to_dict(), "cables": [c.to_dict() for c in self.cables],
             "verification": None if self.verification is None else self.verification.to_dict(),
             "active_bounds": list(self.active), "reason": self.reason, "proof": self.proof,
             "solver_status": None if self.solver_status is None else self.solver_status.value,
             "method": self.method, "optimal": self.optimal if self.reached else None,
             "iterations": self.iterations, "solve_time": self.solve_time}
        if not self.reached:
            d["rotation_matrix"] = None
        return d


def objective_value(objective: str, raw, prob: dict, robot: Robot) -> float:
    """The objective of a solution (H, V, L0): sum or max of Lambda_i, or sum (T_i / M g)^2."""
    H, V, L0 = raw
    if objective == "tension":
        return float(np.sum(largest_tension(robot, prob["target"], H, V, L0) ** 2) / robot.weight**2)
    lam = L0 / prob["l"]
    return float(np.sum(lam) if objective == "sum" else np.max(lam))


def largest_tension(robot: Robot, target, H, V, L0) -> np.ndarray:
    """The largest tension along each cable [N]: at its higher end (d(N + N^2/2EA) = w dy)."""
    end_higher = np.asarray(target, dtype=float)[1] > robot.anchors[:, 1]
    return np.hypot(H, np.where(end_higher, robot.weight_per_length * L0 - V, V))


class Run:
    """The bookkeeping of one solve: iterations, the best verified answer so far, the last status."""

    def __init__(self, t0: float, base: dict) -> None:
        self.t0, self.base = t0, base
        self.iters = 0
        self.best = None
        self.value = math.inf
        self.feasible = None  # ((sol, ver, active, start), value) of the best uncertified verified point
        self.uncertified_lambda = math.inf  # the smallest largest-Lambda of a verified, uncertified 'max' solve
        self.status: SolverStatus | None = None

    def add(self, out, start=None) -> bool:
        """Count a verified solve ``out`` = (sol, verification, active, ok); keep it when it is the
        best answer so far by the objective. Returns ok."""
        sol, ver, active, ok = out
        self.iters += sol.iterations
        if not ok:
            self.status = sol.status
            if sol.feasible:  # verified, not certified optimal: kept apart, a last resort
                value = objective_value(self.base["objective"], sol.raw, sol.prob, self.base["robot"])
                if self.feasible is None or value < self.feasible[1]:
                    self.feasible = ((sol, ver, active, start), value)
            return False
        value = objective_value(self.base["objective"], sol.raw, sol.prob, self.base["robot"])
        if self.best is None or value < self.value * (1 - 1e-12):
            self.best, self.value = (sol, ver, active, start), value
        return True

    def unreachable(self, reason: str, required_lambda: float | None = None, status=None,
                    bound: float | None = None) -> InverseResult:
        return InverseResult(IKStatus.UNREACHABLE, required_lambda=required_lambda, solver_status=status,
                             required_lambda_bound=bound,
                             iterations=self.iters, solve_time=time.perf_counter() - self.t0, reason=reason,
                             **self.base)

    def failed(self, reason: str, status) -> InverseResult:
        if math.isfinite(self.uncertified_lambda):
            reason += (f"; without the sag bound a verified solution has largest Lambda {self.uncertified_lambda:.6g}, "
                       "but no solver certified that Lambda minimal (ill-conditioned there: typically a cable at its "
                       "minimum end tension next to its anchor's vertical)")
        return InverseResult(IKStatus.FAILED, solver_status=status, iterations=self.iters,
                             solve_time=time.perf_counter() - self.t0, reason=reason, **self.base)
