"""Direct kinematics: given unstretched lengths L0_i, find where the end-effector settles (Eqs. 4-5).

The 2n compatibility and equilibrium equations in (H_i, V_i) are the optimality conditions of the
principle of minimum complementary energy:

    minimise  sum_i [Pi*_i(H_i, V_i) + ax_i H_i - ay_i V_i]   s.t.  sum H_i = 0,  sum V_i = M g + sum w_i L0_i

whose Lagrange multipliers are the end-effector position (stationarity in H_i, V_i is exactly
"anchor_i + cable end offset = p", Eq. 5). Pi*_i is strictly convex (see ``statics.cable.complementary_energy``),
so the direct problem has exactly one solution, and that solution is stable: each cable's stiffness
K_i = D Hess(Pi*_i)^-1 D with D = diag(1, -1) is positive definite. It is solved by Newton's method
with a feasible start and a backtracking line search (globally convergent on a strictly convex
problem), with IPOPT on the same problem as fallback.
"""
from __future__ import annotations

import math
import threading

import numpy as np

from cdpm_nlp.direct.paper_nlp import _dk_ipopt, _oracle, _primal, _state
from cdpm_nlp.direct.result import CableState, DirectResult, cable_states
from cdpm_nlp.errors import UsageError
from cdpm_nlp.compiled.fastcall import Packed
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.compiled.status import check_interrupted
from cdpm_nlp.statics.verify import verify

POSITION_TOL = 1e-9  # m, absolute floor of the verification tolerance
FORCE_TOL = 1e-9  # relative to the total weight carried


def chords(robot: Robot, point) -> np.ndarray:
    """Distances l_i [m] from each anchor to a point."""
    return np.hypot(*(np.asarray(point, dtype=float) - robot.anchors).T)


def lowest_straight_point(robot: Robot, L0) -> tuple[float, float] | None:
    """Where rigid weightless cables of lengths L0 hold a point mass: the lowest point of the
    intersection of the disks |p - a_i| <= L0_i (a lowest point of one circle, or the lower
    intersection of two), or None when the disks do not intersect. A start for the DK."""
    a, L = robot.anchors, np.asarray(L0, dtype=float)
    cands = [a[i] - np.array([0.0, L[i]]) for i in range(robot.n)]
    for i in range(robot.n):
        for j in range(i):
            d = a[j] - a[i]
            dist = float(np.hypot(*d))
            if dist <= 0 or dist > L[i] + L[j] or dist < abs(L[i] - L[j]):
                continue
            x = (L[i] ** 2 - L[j] ** 2 + dist**2) / (2 * dist)
            h = math.sqrt(max(L[i] ** 2 - x * x, 0.0))
            m = a[i] + x * d / dist
            perp = np.array([-d[1], d[0]]) / dist
            cands += [m + h * perp, m - h * perp]
    tol = 1e-9 * max(robot.span, float(L.max()))
    best = None
    for c in cands:
        if np.all(np.hypot(*(c - a).T) <= L + tol) and (best is None or c[1] < best[1]):
            best = c
    return None if best is None else (float(best[0]), float(best[1]))


def lengths_from_trial(robot: Robot, trial, lambda0: float = 1.01) -> np.ndarray:
    """The paper's choice of unstretched lengths: L0_i = lambda0 * l_i to a trial point [m]."""
    if not np.isfinite(lambda0) or lambda0 <= 0:
        raise UsageError(f"lambda0: must be a finite number > 0, got {lambda0!r}")
    l = chords(robot, trial)
    if np.any(l <= 0):
        raise UsageError("trial: the trial point coincides with an anchor")
    return lambda0 * l


class DirectSolver:
    """Direct kinematics of one robot; functions are built once and reused across solves."""

    def __init__(self, robot: Robot, *, max_iter: int = 60) -> None:
        self.robot = robot
        self.max_iter = max_iter
        f, step = _oracle(robot.n)
        self._f, self._step = Packed(*f), Packed(*step)
        phi, cstep = _primal(robot.n)
        self._phi, self._cstep = Packed(*phi), Packed(*cstep)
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
            trial = self._default_trial(L0)
        p = np.asarray(trial, dtype=float)
        d = a - p
        dist = np.hypot(*d.T)
        e = d / np.where(dist > 0, dist, 1.0)[:, None]
        Wt = r.weight + float(np.sum(r.weight_per_length * L0))
        # least-norm straight-cable tensions t = e y with (e'e + 1e-12 I) y = (0, Wt): a 2x2 solve
        A, B, C = float(e[:, 0] @ e[:, 0]) + 1e-12, float(e[:, 0] @ e[:, 1]), float(e[:, 1] @ e[:, 1]) + 1e-12
        det = A * C - B * B
        t = e @ np.array([-B * Wt / det, A * Wt / det])
        t = np.maximum(t, 0.05 * Wt / r.n)
        H = -t * e[:, 0]
        V = t * e[:, 1] + r.weight_per_length * L0
        H = H - H.mean()
        V = V + (Wt - V.sum()) / r.n
        tiny = np.abs(H) < 1e-6 * Wt
        H[tiny] = 1e-3 * Wt * np.sign(p[0] - a[tiny, 0] + 1e-300)
        H = H - H.mean()
        return H, V

    def _default_trial(self, L0: np.ndarray) -> tuple[float, float]:
        a = self.robot.anchors
        return float(a[:, 0].mean()), float(a[:, 1].min() - 0.5 * float(np.median(L0)))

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
            H0 = H0 - H0.mean()
            V0 = V0 + (Fr - V0.sum()) / r.n  # Fr is the weight carried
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
        p0 = res.position if np.all(np.isfinite(res.position)) else np.asarray(
            trial if trial is not None else self._default_trial(L0), dtype=float)
        u0 = u if np.all(np.isfinite(u)) else np.concatenate([H0, V0]) / Fr
        up, itp, okp = self._primal_newton(u0, p0 / Lr, args)
        resp = self.evaluate(up[: r.n] * Fr, up[r.n:] * Fr, L0, iterations=iters + itp, method="primal newton")
        if resp.solved:
            return resp
        u2, it2, ok2 = self._ipopt(u0, args)
        res2 = self.evaluate(u2[: r.n] * Fr, u2[r.n:] * Fr, L0, iterations=iters + it2, method="ipopt")
        start = np.concatenate([H0, V0]) / Fr
        if not res2.solved and not np.array_equal(u0, start):
            # the stalled Newton iterate can be a poor start: IPOPT again from the feasible seed
            u3, it3, ok3 = self._ipopt(start, args)
            res3 = self.evaluate(u3[: r.n] * Fr, u3[r.n:] * Fr, L0, iterations=iters + it2 + it3, method="ipopt")
            if res3.solved:
                u2, ok2, res2 = u3, ok3, res3
        if res2.solved and (ok2 or not res.solved):
            return res2
        if res.solved:
            return res
        low = None if guess is not None or trial is not None else lowest_straight_point(r, L0)
        if low is not None:
            # the default trial can sit far from the equilibrium (a short stiff cable holding the
            # mass near its anchor): start again from the equilibrium of rigid straight cables
            res4 = self.solve(L0, trial=low)
            if res4.solved:
                return res4
        e1, e2 = res.verification.max_position_error, res2.verification.max_position_error
        return res2 if not (e1 <= e2) else res

    def _newton(self, u: np.ndarray, args) -> tuple[np.ndarray, int, bool]:
        """Newton's method on the dual (force) form, feasible start, Armijo backtracking.

        Stops early (not converged) when the steps stay short: a cable far lighter than the load it
        shares makes the energy nearly a cone in its (H, V) and the common step length collapses;
        the primal form (``_primal_newton``) handles that case."""
        step, fval = self._step.bind(*args), self._f.bind(*args)  # the lengths and data stay fixed
        short = 0
        for it in range(1, self.max_iter + 1):
            f, du, dec, f_full = step(u)
            f, dec, f_full = float(f[0]), float(dec[0]), float(f_full[0])
            if not (math.isfinite(f) and math.isfinite(dec) and np.isfinite(du).all()) or dec < 0:
                return u, it, False
            if np.abs(du).max() <= 1e-14 * max(1.0, np.abs(u).max()):
                return u + du, it, True
            if dec < 1e-12 * max(1.0, abs(f)) or f_full <= f - 1e-4 * dec:
                # (a decrease at the rounding level of f cannot be tested: the iterate is deep in the
                # quadratic region, take the full step)
                u = u + du
                short = 0
                continue
            t = 0.5
            while t > 1e-12:
                un = u + t * du
                fn = float(fval(un)[0][0])
                if math.isfinite(fn) and fn <= f - 1e-4 * t * dec:
                    break
                t *= 0.5
            else:
                return u, it, False
            u = un
            short = short + 1 if t < 1e-2 else 0
            if short >= 6:
                return u, it, False
        return u, self.max_iter, False

    def _inner(self, F: np.ndarray, p: np.ndarray, cstep, phi_of, max_iter: int = 200):
        """Each cable's force for its end at p (maximise phi_i, Newton with per-cable backtracking).
        Returns (F, phi, compliances, iterations, ok)."""
        n = self.robot.n
        small_prev = np.zeros(n, bool)
        for it in range(1, max_iter + 1):
            phi, dF, dec, mag, C = cstep(np.concatenate([F, p]))
            if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(dF)) and np.all(np.isfinite(C))) \
                    or np.any(dec < -1e-13 * mag):
                return F, phi, C, it, False
            d2 = dF.reshape(2, n)
            size = np.max(np.abs(F.reshape(2, n)), axis=0)
            small = dec <= 1e-13 * mag  # predicted gain at the rounding level of phi_i
            done = (np.max(np.abs(d2), axis=0) <= 1e-14 * size) | (small & small_prev)
            if np.all(done):
                return F + dF, phi, C, it, True
            t = np.ones(n)
            acc = small.copy()
            while True:
                ph = phi_of(np.concatenate([F + np.tile(t, 2) * dF, p]))[0]
                acc |= np.isfinite(ph) & (ph >= phi + 1e-4 * t * dec)
                if np.all(acc):
                    break
                t = np.where(acc, t, 0.5 * t)
                if np.min(t) < 1e-15:
                    return F, phi, C, it, False
            F = F + np.tile(t, 2) * dF
            small_prev = small
        return F, phi, C, max_iter, False

    def _primal_newton(self, u: np.ndarray, p: np.ndarray, args, max_iter: int = 60):
        """Newton's method on the primal (position) form: minimise U(p) = sum_i max_F phi_i + p_y.

        U is convex (a sum of conjugates of convex functions, plus a linear term) and its pieces
        are solved cable by cable, so a cable's near-conic energy (a light slack cable) slows only
        its own inner iteration. The fallback of the dual Newton method."""
        n = self.robot.n
        cstep, phi_of = self._cstep.bind(*args), self._phi.bind(*args)
        F, phi, C, total, ok = self._inner(u.copy(), p, cstep, phi_of)
        if not ok:
            return F, total, False
        Uv = float(np.sum(phi) + p[1])
        for it in range(1, max_iter + 1):
            grad = np.array([np.sum(F[:n]), 1.0 - np.sum(F[n:])])
            c = C.sum(axis=0)  # K = sum_i D C_i D
            K = np.array([[c[0], -c[1]], [-c[1], c[2]]])
            try:
                dp = -np.linalg.solve(K, grad)
            except np.linalg.LinAlgError:
                return F, total, False
            dec = float(-grad @ dp)
            if not (np.all(np.isfinite(dp)) and dec >= 0):
                return F, total, False
            if np.max(np.abs(dp)) <= 1e-15 * max(1.0, np.max(np.abs(p))) or dec <= 1e-30:
                return F, total, True
            t = 1.0
            while t > 1e-12:
                pn = p + t * dp
                Fn, phin, Cn, k, okn = self._inner(F.copy(), pn, cstep, phi_of)
                total += k
                Un = float(np.sum(phin) + pn[1])
                if okn and (dec < 1e-13 * max(1.0, abs(Uv)) or Un <= Uv - 1e-4 * t * dec):
                    break
                t *= 0.5
            else:
                return F, total, False
            p, F, C, Uv = pn, Fn, Cn, Un
        return F, total, False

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
        states, eig = self.describe(H, V, L0, p)
        Lr, _ = self._scales(L0)
        ok = ver.ok(max(POSITION_TOL, 1e-11 * Lr), FORCE_TOL)
        msg = "" if ok else "no solution passed the independent verification"
        return DirectResult("solved" if ok else "failed", p, states,
                            bool(ok and np.all(eig > 0)), eig, ver, iterations, method, msg, r)

    def describe(self, H, V, L0, position) -> tuple[tuple[CableState, ...], np.ndarray]:
        """Cable states at a (verified) solution with the end-effector at ``position`` [m], and the
        stiffness eigenvalues [N/m]."""
        r = self.robot
        ta, te, length, flex = self._states(H, V, L0, r.weight_per_length, r.EA)
        return cable_states(r, position, None, H, V, L0, (ta, te, length)), self._stiffness_eigenvalues(flex)

    def stiffness_eigenvalues(self, H, V, L0) -> np.ndarray:
        """Eigenvalues [N/m] of the tangent stiffness of the cable forces on the end-effector."""
        r = self.robot
        return self._stiffness_eigenvalues(self._states(H, V, L0, r.weight_per_length, r.EA)[3])

    def _stiffness_eigenvalues(self, flex: np.ndarray) -> np.ndarray:
        # K = sum_i -D J_i^-1 with D = d(force on EE)/d(H, V) = diag(-1, 1), J_i the flexibility
        # block of cable i (columns stored in flex); eigenvalues of its symmetric part, ascending
        f = np.asarray(flex, dtype=float).reshape(-1, 4)  # vec() of each block: j00, j10, j01, j11
        det = f[:, 0] * f[:, 3] - f[:, 2] * f[:, 1]
        if not (np.isfinite(det).all() and det.all()):
            return np.full(2, np.nan)
        s0, s1, s2, s3 = (f / det[:, None]).sum(axis=0).tolist()
        k00, k11, k01 = s3, -s0, 0.5 * (s1 - s2)  # K = [[s3, -s2], [s1, -s0]], symmetric part
        if not all(math.isfinite(v) for v in (k00, k11, k01)):
            return np.full(2, np.nan)
        half_tr, rad = 0.5 * (k00 + k11), math.hypot(0.5 * (k00 - k11), k01)
        big = half_tr + math.copysign(rad, half_tr)  # the eigenvalue of larger magnitude, no cancellation
        small = (k00 * k11 - k01 * k01) / big if big != 0 else 0.0
        return np.array(sorted((big, small)))


def solve_direct(robot: Robot, L0=None, *, trial=None, lambda0: float = 1.01) -> DirectResult:
    """Convenience: DK for lengths ``L0`` [m], or for ``lambda0`` times the chords to ``trial``."""
    if L0 is None:
        if trial is None:
            raise UsageError("give the lengths or a trial point")
        L0 = lengths_from_trial(robot, trial, lambda0)
    return DirectSolver(robot).solve(L0, trial=trial)
