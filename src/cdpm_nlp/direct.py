"""Direct kinematics: given unstretched lengths L0_i, find where the end-effector settles (Eqs. 4-5).

The 2n compatibility and equilibrium equations in (H_i, V_i) are the optimality conditions of the
principle of minimum complementary energy:

    minimise  sum_i [Pi*_i(H_i, V_i) + ax_i H_i - ay_i V_i]   s.t.  sum H_i = 0,  sum V_i = M g + sum w_i L0_i

whose Lagrange multipliers are the end-effector position (stationarity in H_i, V_i is exactly
"anchor_i + cable end offset = p", Eq. 5). Pi*_i is strictly convex (see ``cable.complementary_energy``),
so the direct problem has exactly one solution, and that solution is stable: each cable's stiffness
K_i = D Hess(Pi*_i)^-1 D with D = diag(1, -1) is positive definite. It is solved by Newton's method
with a feasible start and a backtracking line search (globally convergent on a strictly convex
problem), with IPOPT on the same problem as fallback.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from . import cable
from .errors import UsageError
from .status import check_interrupted
from .fastcall import Packed, pack
from .robot import Robot
from .verify import Verification, verify

POSITION_TOL = 1e-9  # m, absolute floor of the verification tolerance
FORCE_TOL = 1e-9  # relative to the total weight carried


@dataclass(frozen=True)
class CableState:
    """One cable at a solution: H, V [N] (signs as in ``cable``), L0 and stretched length [m],
    tensions at the end-effector and anchor ends [N], aspect ratio L0 / chord [-]."""

    H: float
    V: float
    L0: float
    length: float
    tension_end: float
    tension_anchor: float
    aspect_ratio: float

    def to_dict(self) -> dict:
        return {
            "H": self.H,
            "V": self.V,
            "L0": self.L0,
            "length": self.length,
            "tension_end": self.tension_end,
            "tension_anchor": self.tension_anchor,
            "aspect_ratio": self.aspect_ratio,
        }


@dataclass(frozen=True)
class DirectResult:
    """Outcome of a direct solve. ``status`` is 'solved' only after independent verification."""

    status: str
    position: np.ndarray
    cables: tuple[CableState, ...]
    stable: bool
    stiffness_eigenvalues: np.ndarray  # N/m
    verification: Verification
    iterations: int
    method: str
    message: str = ""
    robot: Robot | None = field(default=None, repr=False)

    @property
    def solved(self) -> bool:
        return self.status == "solved"

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """H, V, L0 as arrays."""
        return (np.array([c.H for c in self.cables]), np.array([c.V for c in self.cables]),
                np.array([c.L0 for c in self.cables]))

    def to_dict(self) -> dict:
        return {
            "status": self.status,
            "position": [float(v) for v in self.position],
            "stable": self.stable,
            "stiffness_eigenvalues": [float(v) for v in self.stiffness_eigenvalues],
            "robot": self.robot.to_dict() if self.robot is not None else None,
            "cables": [c.to_dict() for c in self.cables],
            "verification": self.verification.to_dict(),
            "iterations": self.iterations,
            "method": self.method,
            "message": self.message,
        }


def chords(robot: Robot, point) -> np.ndarray:
    """Distances l_i [m] from each anchor to a point."""
    return np.hypot(*(np.asarray(point, dtype=float) - robot.anchors).T)


def lengths_from_trial(robot: Robot, trial, lambda0: float = 1.01) -> np.ndarray:
    """The paper's choice of unstretched lengths: L0_i = lambda0 * l_i to a trial point [m]."""
    if not np.isfinite(lambda0) or lambda0 <= 0:
        raise UsageError(f"lambda0: must be a finite number > 0, got {lambda0!r}")
    l = chords(robot, trial)
    if np.any(l <= 0):
        raise UsageError("trial: the trial point coincides with an anchor")
    return lambda0 * l


@lru_cache(maxsize=None)
def _oracle(n: int):
    """Scaled complementary-energy objective (f) and its value, gradient and Hessian (fgh) for n
    cables, as packed functions (``fastcall.pack``), built once per n."""
    u = ca.SX.sym("u", 2 * n)
    ell, om, ka = ca.SX.sym("L0", n), ca.SX.sym("w", n), ca.SX.sym("EA", n)
    anc = ca.SX.sym("anchor", n, 2)
    f = 0
    for i in range(n):
        h, v = u[i], u[n + i]
        f += cable.complementary_energy(h, v, ell[i], om[i], ka[i]) + anc[i, 0] * h - anc[i, 1] * v
    hess, grad = ca.hessian(f, u)
    ins = [u, ell, om, ka, anc]
    return pack("dk_objective", ins, [f]), pack("dk_newton", ins, [f, grad, hess])


@lru_cache(maxsize=None)
def _dk_ipopt(n: int, _thread: int) -> ca.Function:
    """IPOPT on the same convex problem, the fallback of the Newton method (built once per thread)."""
    f, _ = _oracle(n)
    fn, _shapes = f
    u = ca.SX.sym("u", 2 * n)
    p = ca.SX.sym("p", fn.nnz_in(0) - 2 * n)
    g = ca.vertcat(ca.sum1(u[:n]), ca.sum1(u[n:]))
    return ca.nlpsol(f"dk_ipopt_{n}", "ipopt", {"x": u, "p": p, "f": fn(ca.vertcat(u, p)), "g": g},
                     {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                      "ipopt.tol": 1e-14, "ipopt.max_iter": 500})


@lru_cache(maxsize=None)
def _state(n: int):
    """Per-cable tensions (anchor, end), stretched lengths and flexibility blocks for n cables."""
    H, V, L0, w, EA = (ca.SX.sym(k, n) for k in ("H", "V", "L0", "w", "EA"))
    ta, te, length, flex = [], [], [], []
    for i in range(n):
        a, e = cable.tensions(H[i], V[i], L0[i], w[i])
        x, y = cable.end_point(H[i], V[i], L0[i], w[i], EA[i])
        ta.append(a)
        te.append(e)
        length.append(cable.stretched_length(H[i], V[i], L0[i], w[i], EA[i]))
        flex.append(ca.vec(ca.jacobian(ca.vertcat(x, y), ca.vertcat(H[i], V[i]))))
    return pack("cable_states", [H, V, L0, w, EA],
                [ca.vertcat(*ta), ca.vertcat(*te), ca.vertcat(*length), ca.vertcat(*flex)])


class DirectSolver:
    """Direct kinematics of one robot; functions are built once and reused across solves."""

    def __init__(self, robot: Robot, *, max_iter: int = 60) -> None:
        self.robot = robot
        self.max_iter = max_iter
        f, fgh = _oracle(robot.n)
        self._f, self._fgh = Packed(*f), Packed(*fgh)
        self._states = Packed(*_state(robot.n))

    # -- scaling: lengths by Lr, forces by the total weight carried, so that sum V = 1
    def _scales(self, L0: np.ndarray) -> tuple[float, float]:
        r = self.robot
        Lr = max(r.span, float(np.max(L0)))
        Fr = r.weight + float(np.sum(r.weight_per_length * L0))
        return Lr, Fr

    def initial_guess(self, L0: np.ndarray, trial=None) -> tuple[np.ndarray, np.ndarray]:
        """Feasible (H, V) [N] from straight-cable statics at a trial point."""
        r = self.robot
        a = r.anchors
        if trial is None:
            trial = (a[:, 0].mean(), a[:, 1].min() - 0.5 * float(np.median(L0)))
        p = np.asarray(trial, dtype=float)
        d = a - p
        dist = np.hypot(*d.T)
        e = d / np.where(dist > 0, dist, 1.0)[:, None]
        Wt = r.weight + float(np.sum(r.weight_per_length * L0))
        t = e.T.T @ np.linalg.lstsq(e.T @ e.T.T + 1e-12 * np.eye(2), np.array([0.0, Wt]), rcond=None)[0]
        t = np.maximum(t, 0.05 * Wt / r.n)
        H = -t * e[:, 0]
        V = t * e[:, 1] + r.weight_per_length * L0
        H = H - H.mean()
        V = V + (Wt - V.sum()) / r.n
        tiny = np.abs(H) < 1e-6 * Wt
        H[tiny] = 1e-3 * Wt * np.sign(p[0] - a[tiny, 0] + 1e-300)
        H = H - H.mean()
        return H, V

    def solve(self, L0, *, trial=None, guess: tuple[np.ndarray, np.ndarray] | None = None) -> DirectResult:
        """Equilibrium for unstretched lengths L0 [m]; ``trial`` or ``guess`` (H, V) only seed it."""
        r = self.robot
        L0 = np.asarray(L0, dtype=float).reshape(-1)
        if L0.shape != (r.n,):
            raise UsageError(f"lengths: expected {r.n} values, got {L0.size}")
        if not np.all(np.isfinite(L0)) or np.any(L0 <= 0):
            raise UsageError("lengths: every unstretched length must be a finite number > 0")
        Lr, Fr = self._scales(L0)
        if guess is not None:
            try:
                H0, V0 = (np.asarray(v, dtype=float).reshape(r.n) for v in guess)
            except (TypeError, ValueError):
                raise UsageError(f"guess: expected (H, V) with {r.n} values each") from None
            if not (np.all(np.isfinite(H0)) and np.all(np.isfinite(V0))):
                raise UsageError("guess: H and V must be finite")
            # move the guess onto the equilibrium constraints (sum H = 0, sum V = weight carried)
            Wt = r.weight + float(np.sum(r.weight_per_length * L0))
            H0 = H0 - H0.mean()
            V0 = V0 + (Wt - V0.sum()) / r.n
        else:
            H0, V0 = self.initial_guess(L0, trial)
        args = (L0 / Lr, r.weight_per_length * Lr / Fr, r.EA / Fr, r.anchors / Lr)
        # The 2n equations are the whole problem (Eqs. 4-5): a point that passes the independent
        # check is the (unique) solution, however the iteration ended. A stalled Newton iteration
        # (a folded light cable makes the energy only C1 at H = 0) is checked before falling back.
        u, iters, ok = self._newton(np.concatenate([H0, V0]) / Fr, args)
        res = self.evaluate(u[: r.n] * Fr, u[r.n:] * Fr, L0, iterations=iters, method="newton")
        if ok and res.solved:
            return res
        u2, it2, ok2 = self._ipopt(u if np.all(np.isfinite(u)) else np.concatenate([H0, V0]) / Fr, args)
        res2 = self.evaluate(u2[: r.n] * Fr, u2[r.n:] * Fr, L0, iterations=iters + it2, method="ipopt")
        if res2.solved and (ok2 or not res.solved):
            return res2
        if res.solved:
            return res
        e1, e2 = res.verification.max_position_error, res2.verification.max_position_error
        return res2 if not (e1 <= e2) else res

    def _newton(self, u: np.ndarray, args) -> tuple[np.ndarray, int, bool]:
        n = self.robot.n
        A = np.zeros((2, 2 * n))
        A[0, :n] = 1.0
        A[1, n:] = 1.0
        K = np.zeros((2 * n + 2, 2 * n + 2))
        K[2 * n:, : 2 * n] = A
        K[: 2 * n, 2 * n:] = A.T
        rhs = np.zeros(2 * n + 2)
        fgh, fval = self._fgh.bind(*args), self._f.bind(*args)  # the lengths and data stay fixed
        for it in range(1, self.max_iter + 1):
            f, g, Hs = fgh(u)
            f = float(f[0])
            if not (np.isfinite(f) and np.all(np.isfinite(g)) and np.all(np.isfinite(Hs))):
                return u, it, False
            K[: 2 * n, : 2 * n] = Hs
            rhs[: 2 * n] = -g
            try:
                du = np.linalg.solve(K, rhs)[: 2 * n]
            except np.linalg.LinAlgError:
                return u, it, False
            dec = float(-g @ du)  # Newton decrement squared
            if np.max(np.abs(du)) <= 1e-14 * max(1.0, np.max(np.abs(u))):
                return u + du, it, True
            if dec < 1e-12 * max(1.0, abs(f)):
                # the predicted decrease is at the rounding level of f: a line search on f can no
                # longer tell, and the iterate is deep in the quadratic region: take the full step
                u = u + du
                continue
            t = 1.0
            while t > 1e-12:
                un = u + t * du
                fn = float(fval(un)[0][0])
                if np.isfinite(fn) and fn <= f - 1e-4 * t * dec:
                    break
                t *= 0.5
            else:
                return u, it, False
            u = un
        return u, self.max_iter, False

    def _ipopt(self, u0: np.ndarray, args) -> tuple[np.ndarray, int, bool]:
        solver = _dk_ipopt(self.robot.n, threading.get_ident())
        p = np.concatenate([np.asarray(a, dtype=float).ravel(order="F") for a in args])
        sol = solver(x0=u0, p=p, lbg=[0.0, 1.0], ubg=[0.0, 1.0])
        check_interrupted()
        ok = solver.stats()["return_status"] == "Solve_Succeeded"
        return np.asarray(sol["x"]).ravel(), int(solver.stats().get("iter_count", 0)), ok

    def evaluate(self, H, V, L0, *, iterations: int = 0, method: str = "given") -> DirectResult:
        """Verify and describe a candidate solution (H, V, L0) independently of how it was found."""
        r = self.robot
        H, V, L0 = (np.asarray(v, dtype=float).reshape(-1) for v in (H, V, L0))
        ver, p = verify(r, H, V, L0)
        ta, te, length, flex = self._states(H, V, L0, r.weight_per_length, r.EA)
        eig = self._stiffness_eigenvalues(flex)
        l = chords(r, p)
        states = tuple(
            CableState(float(H[i]), float(V[i]), float(L0[i]), float(length[i]), float(te[i]),
                       float(ta[i]), float(L0[i] / l[i]) if l[i] > 0 else float("inf"))
            for i in range(r.n)
        )
        Lr, _ = self._scales(L0)
        ok = ver.ok(max(POSITION_TOL, 1e-11 * Lr), FORCE_TOL)
        msg = "" if ok else "no solution passed the independent verification"
        return DirectResult("solved" if ok else "failed", p, states,
                            bool(ok and np.all(eig > 0)), eig, ver, iterations, method, msg, r)

    def stiffness_eigenvalues(self, H, V, L0) -> np.ndarray:
        """Eigenvalues [N/m] of the tangent stiffness of the cable forces on the end-effector."""
        r = self.robot
        return self._stiffness_eigenvalues(self._states(H, V, L0, r.weight_per_length, r.EA)[3])

    def _stiffness_eigenvalues(self, flex: np.ndarray) -> np.ndarray:
        # K = sum_i -D J_i^-1 with D = d(force on EE)/d(H, V) = diag(-1, 1), J_i the flexibility
        J = flex.reshape(self.robot.n, 2, 2).transpose(0, 2, 1)  # column-major blocks
        det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
        if not np.all(np.isfinite(det)) or np.any(det == 0):
            return np.full(2, np.nan)
        inv = np.empty_like(J)
        inv[:, 0, 0], inv[:, 1, 1] = J[:, 1, 1] / det, J[:, 0, 0] / det
        inv[:, 0, 1], inv[:, 1, 0] = -J[:, 0, 1] / det, -J[:, 1, 0] / det
        K = np.einsum("ij,njk->ik", -np.diag([-1.0, 1.0]), inv)
        if not np.all(np.isfinite(K)):
            return np.full(2, np.nan)
        return np.linalg.eigvalsh(0.5 * (K + K.T))


def solve_direct(robot: Robot, L0=None, *, trial=None, lambda0: float = 1.01) -> DirectResult:
    """Convenience: DK for lengths ``L0`` [m], or for ``lambda0`` times the chords to ``trial``."""
    if L0 is None:
        if trial is None:
            raise UsageError("give the lengths or a trial point")
        L0 = lengths_from_trial(robot, trial, lambda0)
    return DirectSolver(robot).solve(L0, trial=trial)
