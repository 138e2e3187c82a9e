"""Globalised Newton's method for a body robot's equilibrium, in a rotation chart without gimbal lock.

The square system (compatibility and generalised forces, ``statics.pose_equations``) is written in a
chart centred at the current rotation R0: R = cay(w) R0 with the Cayley map of the rotation vector
w (planar: R(w) R0), an exact rotation whose derivative at w = 0 is that of exp([w]x): there the
generalised forces are the net force and moment, and at an equilibrium their Jacobian, the cables
following the pose, is minus the Hessian of the potential energy over (p, w) (the stiffness about
the world axes). Each accepted step moves R <- cay(-a dw) R and re-centres the chart (w = 0 again): no Euler
angles inside the iteration, so no singularity at pitch +-90 deg.

Globalisation: the Newton direction is cut to at most ``MAX_MOVE`` of the span in position and
``MAX_TURN`` in rotation, then halved until the weighted residual norm (moment rows over the
platform size, so that they weigh like forces) falls (Armijo). Where that stalls, a Newton homotopy
from the start: g(x) - (1 - t) g(x0) = 0 followed from t = 0 (the start itself) to t = 1, in steps
halved on failure: the equilibrium reached is the one connected to the start, not one a long step
jumped to.

The cables at each pose are solved by one call of a CasADi function (``direct.pose_cables``: the
cables' Newton iterations unrolled, the loop's own iterates) that also returns the square system,
its Jacobian and the reduced stiffness there: one call per trial pose where its cables settle.
"""
from __future__ import annotations

import math
import threading
from functools import lru_cache

import casadi as ca
import numpy as np

from cdpm_nlp.compiled.fastcall import Packed
from cdpm_nlp.direct.pose_cables import LEVELS, newton_loop, packed_mx, unrolled
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.statics.pose_equations import Statics, cross

MAX_MOVE = 0.05  # of the span, per step
MAX_TURN = math.radians(15.0)  # per step
TOL = 1e-14  # largest weighted residual of a converged point (scaled)


def local_rotation(w, dim: int):
    """cay(w) (CasADi): planar R(w); spatial (I - [v]x)^-1 (I + [v]x), v = w / 2, written out as
    I + 2 ([v]x + [v]x^2) / (1 + |v|^2) (an exact rotation for any w)."""
    if dim == 2:
        c, s = ca.cos(w[0]), ca.sin(w[0])
        return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))
    v = w / 2
    S = ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0))
    return ca.SX.eye(3) + 2 * (S + ca.mtimes(S, S)) / (1 + ca.sumsqr(v))


def cayley(w, dim: int) -> np.ndarray:
    """cay(w) in NumPy (see ``local_rotation``)."""
    w = np.asarray(w, dtype=float).ravel()
    if dim == 2:
        c, s = math.cos(w[0]), math.sin(w[0])
        return np.array([[c, -s], [s, c]])
    v = w / 2
    S = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + 2 * (S + S @ S) / (1 + float(v @ v))


def angles_of(R: np.ndarray) -> np.ndarray:
    """Angles [rad] of a rotation matrix: planar theta; spatial (roll, pitch, yaw) of
    Rz(yaw) Ry(pitch) Rx(roll), each in (-pi, pi] (at pitch +-90 deg yaw is taken 0)."""
    if R.shape == (2, 2):
        return np.array([math.atan2(R[1, 0], R[0, 0])])
    c = math.hypot(R[0, 0], R[1, 0])
    pitch = math.atan2(-R[2, 0], c)
    if c < 1e-12:
        s = 1.0 if R[2, 0] < 0 else -1.0
        return np.array([math.atan2(s * R[0, 1], R[1, 1]), pitch, 0.0])
    return np.array([math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])])


def turn_angle(R1: np.ndarray, R2: np.ndarray) -> float:
    """The angle [rad] of the rotation from R1 to R2."""
    if R1.shape == (2, 2):
        return abs(math.atan2(*(R2 @ R1.T)[[1, 0], [0, 0]]))
    c = (float(np.trace(R1.T @ R2)) - 1) / 2
    return math.acos(min(1.0, max(-1.0, c)))


def stretch_tensions(robot: Robot, position, angles, L0) -> np.ndarray:
    """Tensions [N] of straight elastic cables between anchor and attachment at the pose:
    EA (chord / L0 - 1) where that stretches the cable, else about the weight of half of it
    (a slack cable hangs): the start of the cables' own Newton method."""
    d = robot.anchors - robot.attachment_world(position, angles)
    chord = np.linalg.norm(d, axis=1)
    span = np.linalg.norm(d[:, :-1], axis=1)
    L0 = np.asarray(L0, dtype=float)
    w = robot.weight_per_length
    # a slack cable as a parabola on its chord: L0 ~ c + 8 s^2 / (3 c) gives the sag s, and
    # H ~ w x^2 / (8 s) over the horizontal span x its horizontal tension
    sag = np.sqrt(3 * chord * np.maximum(L0 - chord, 0) / 8)
    slack = w * span * chord / (8 * np.maximum(sag, 1e-12 * chord))
    T = np.where(chord > L0, robot.EA * (chord / L0 - 1), slack)
    return np.maximum(T, 1e-3 * robot.weight)


class _ChartStatics(Statics):
    """``Statics`` with the rotation of the pose's angles replaced by cay(w) R0 (R0 a parameter)."""

    def __init__(self, dim: int, n: int, rigid: bool) -> None:
        super().__init__(dim, n, rigid)
        self.R0 = ca.SX.sym("R0", dim, dim)

    def rotation(self, q=None):
        q = self.q if q is None else q
        return ca.mtimes(local_rotation(q[self.dim:], self.dim), self.R0) if self.rigid else ca.SX.eye(self.dim)


@lru_cache(maxsize=None)
def chart_function(dim: int, n: int, rigid: bool, compiled: bool, _thread: int) -> tuple[Packed, ...]:
    """Four functions of (x, p), x = (p / Lr, w, u / Fr), p = (the DK's parameters, L0 / Lr,
    vec(R0)), evaluated at w = 0: (g, dg/dx) of the square system in the chart; (C, dC/du) of the
    compatibility alone (the cables at a held pose); g alone; and of (x, p, tol) the cables' first
    Newton iterations at the held pose with the square system at their end (``pose_cables.unrolled``:
    (u, [iterations, stuck, converged, halvings tried when stuck, max |C|], g, dg/dx, dQ/dq with
    the forces following the pose, du/dq)). One set per thread (buffers)."""
    s = _ChartStatics(dim, n, rigid)
    x = ca.vertcat(s.q, s.u)
    p = ca.vertcat(s.params, s.L0, ca.vec(s.R0))
    C = s.compatibility()
    F = s.net_force()
    # at w = 0 the generalised forces over (p, w) are the net force and the net moment about the
    # body origin p (the weight's included); their Jacobian there differs from that of the
    # generalised forces only by a term proportional to that moment, zero at equilibrium
    Q = ca.vertcat(F, s.net_moment() + cross(ca.mtimes(s.rotation(), s.com), F, dim)) if rigid else F
    g = ca.vertcat(C, Q)
    tag = f"{dim}_{n}_{int(rigid)}"
    Cu = ca.jacobian(C, s.u)
    # the unrolled cables' solve: MX calls of SX functions of the cables (``pose_cables``)
    xm, pm, tm = ca.MX.sym("x", x.shape[0]), ca.MX.sym("p", p.shape[0]), ca.MX.sym("tol")
    nq = s.q.shape[0]
    uk, stat, Ck, Cuk = unrolled(ca.Function("cables", [x, p], [C, Cu]), xm[:nq], xm[nq:], pm, tm, n, dim)
    # the square system there from the cables' last C, dC/du and the cheap rest (C - offsets is
    # the attachment points, Q linear in u); the forces following the pose, du/dq = -Cu^-1 Cq
    # (Cu block diagonal), and dQ/dq with them
    Cq, QJ = ca.jacobian(C, s.q), ca.jacobian(Q, x)
    Cus = ca.SX.sym("Cu", Cu.sparsity())
    blk = [slice(i * dim, (i + 1) * dim) for i in range(n)]
    du = -ca.vertcat(*[ca.solve(Cus[b, b], Cq[b, :]) for b in blk])
    rest = ca.Function("rest", [x, p, Cus], [Q, ca.vertcat(ca.horzcat(Cq, Cus), QJ), du,
                                              QJ[:, :nq] + ca.mtimes(QJ[:, nq:], du)])
    Qk, Jk, duk, Kqk = rest(ca.vertcat(xm[:nq], uk), pm, Cuk)
    settle = packed_mx(f"body_dk_chart_settle_{tag}", [xm, pm, tm], [uk, stat, ca.vertcat(Ck, Qk), Jk, Kqk, duk])
    return (Packed.build(f"body_dk_chart_{tag}", [x, p], [g, ca.jacobian(g, x)], compile=compiled),
            Packed.build(f"body_dk_chart_cables_{tag}", [x, p], [C, Cu], compile=compiled),
            Packed.build(f"body_dk_chart_g_{tag}", [x, p], [g], compile=compiled),
            # (on the virtual machine expanded to SX: one flat instruction list, fewer calls)
            Packed(settle[0] if compiled else settle[0].expand(), settle[1], compile=compiled))


class ChartNewton:
    """The globalised Newton method of one robot for one set of lengths (scaled by Lr, Fr)."""

    def __init__(self, robot: Robot, base: np.ndarray, Lr: float, compiled: bool = False) -> None:
        r = self.robot = robot
        self.fun, self.cable_fun, self.g_fun, self.settle_fun = chart_function(r.dim, r.n, r.rigid, compiled,
                                                                               threading.get_ident())
        self.base = base  # the DK's parameters and L0 / Lr (``direct.pose``)
        self.nc, self.dof = r.n * r.dim, r.dof
        self.weights = np.ones(self.nc + r.dof)
        if r.rigid:
            self.weights[self.nc + r.dim:] = Lr / max(r.size, 1e-12 * Lr)
        self.move = MAX_MOVE
        self.evaluations = 0
        self._w0, self._R, self._p = np.zeros(r.n_angles), None, None

    def _args(self, z, R, u):
        if R is not self._R:  # (the rotation changes only between trial poses of a rigid platform)
            self._R, self._p = R, np.concatenate([self.base, R.ravel(order="F")])
        return np.concatenate([z, self._w0, u]), self._p

    def evaluate(self, z: np.ndarray, R: np.ndarray, u: np.ndarray):
        """(weighted g, weighted J) at position z (scaled), rotation R, forces u (scaled)."""
        g, J = self.fun(*self._args(z, R, u))
        self.evaluations += 1
        w = self.weights
        return w * g, np.atleast_2d(J) * w[:, None]

    def residual(self, z, R, u) -> np.ndarray:
        """Weighted g alone."""
        self.evaluations += 1
        return self.weights * self.g_fun(*self._args(z, R, u))[0]

    def settle(self, z, R, u, tol: float = 1e-13, max_iter: int = 40, halvings: int = 30):
        """The cables at the held pose (``direct.pose_cables``: Newton's method on compatibility
        alone from the forces u, scaled, each cable's step halved until its own residual falls):
        (u, weighted g, weighted J, weighted dQ/dq with the forces following the pose, du/dq) there
        (``reduced``), or None where they do not settle within ``max_iter`` iterations (the
        ``halvings`` per iteration)."""
        k, u1 = 0, u
        while halvings >= LEVELS[0]:
            x, p = self._args(z, R, u)
            u1, st, g, J, Kq, du = self.settle_fun(x, p, tol)
            self.evaluations += 1
            k += int(st[0])
            if st[2]:  # converged after k iterations: the loop's check before its (k+1)-th
                if k >= max_iter:
                    return None
                w, wq = self.weights, self.weights[self.nc:]
                return u1, w * g, J * w[:, None], Kq * wq[:, None], du
            if k >= max_iter:
                return None
            if st[3] == halvings:  # no step length found: the loop's own end
                return self._at(z, R, u1) if st[4] <= 1e3 * tol else None
            if st[3] >= LEVELS[0]:  # more halvings asked for: the loop continues from there
                break
            u = u1  # (stuck in a later iteration: the next call's first one tries more lengths)
        n, dim = self.robot.n, self.robot.dim
        u, evals = newton_loop(self.cable_fun, lambda v: self._args(z, R, v), u1, n, dim, tol, max_iter - k, halvings)
        self.evaluations += evals
        return None if u is None else self._at(z, R, u)

    def _at(self, z, R, u):
        """``settle``'s answer at forces u already settled (NaN derivatives where dC/du is singular)."""
        g, J = self.evaluate(z, R, u)
        try:
            return (u, g, J, *self.reduced(J))
        except np.linalg.LinAlgError:
            return u, g, J, np.full((self.dof, self.dof), np.nan), np.full((self.nc, self.dof), np.nan)

    def cables(self, z, R, u, tol: float = 1e-13, max_iter: int = 40, halvings: int = 30):
        """The forces u (scaled) of the cables settled at the held pose (``settle``), or None."""
        out = self.settle(z, R, u, tol, max_iter, halvings)
        return None if out is None else out[0]

    def reduced(self, J: np.ndarray):
        """(dQ/dq with the forces following the pose, du/dq) from the Jacobian."""
        nc, dof = self.nc, self.dof
        du = -np.linalg.solve(J[:nc, dof:], J[:nc, :dof])
        return J[nc:, :dof] + J[nc:, dof:] @ du, du

    def correct(self, state, c: np.ndarray, tol: float, max_iter: int, descent: bool = False, settled=None):
        """Damped Newton on the generalised forces Q(q) - c = 0 over the pose, the cables solved
        at each pose (``settle``): (state, g, J, iterations) with the largest weighted residual
        below ``tol``, or None. ``settled``: ``settle``'s answer at ``state``, where known.

        Steps are accepted where the weighted |Q - c| falls, or with ``descent`` (c = 0) where the
        potential energy U falls: the step is then the Newton step of U with the stiffness's
        eigenvalues taken in absolute value (a descent direction of U anywhere), and U's change
        along it is the trapezoid rule of -Q . s (Q = -grad U): it ends at a stable equilibrium."""
        dim, rigid, nc = self.robot.dim, self.robot.rigid, self.nc
        z, R, u = state
        wq = self.weights[nc:]
        # the cables solved to rounding at every pose (Newton's method: one or two more steps; a
        # looser solve floors |Q| at the force error it leaves, amplified by EA)
        ctol = 1e-13
        s = self.settle(z, R, u, ctol) if settled is None else settled
        if s is None:
            return None
        u, g, J, Kq, du = s
        res = g[nc:] - c
        nrm = math.sqrt(float(res @ res))
        reach = 1.0  # twice the last accepted step fraction: where the next trial starts
        for it in range(max_iter + 1):
            big = float(np.abs(res).max())
            if big <= tol:
                return (z, R, u), g, J, it
            if it == max_iter:
                return None
            try:
                if descent:
                    K = -Kq / wq[:, None]
                    lam, V = np.linalg.eigh(0.5 * (K + K.T))
                    lam = np.abs(lam)
                    lam = np.maximum(lam, 1e-10 * max(1e-300, float(lam.max())))
                    rw = res / wq
                    d = -(V @ ((rw @ V) / lam))
                    slope = float(rw @ d)  # dU/da at a = 0 along q - a d: < 0
                else:
                    d = np.linalg.solve(Kq, res)
            except np.linalg.LinAlgError:
                return None
            if not np.isfinite(d).all():
                return None
            a = 1.0
            dp, dr = d[:dim], d[dim:]
            dz, dw = math.sqrt(float(dp @ dp)), math.sqrt(float(dr @ dr))
            if dz > self.move:
                a = self.move / dz
            if dw > MAX_TURN:
                a = min(a, MAX_TURN / dw)
            a *= reach
            a0 = a
            dud = du @ d
            for _ in range(30):
                z1 = z - a * dp
                R1 = cayley(-a * dr, dim) @ R if rigid else R
                # a trial whose cables do not settle quickly lies too far: a shorter step
                s1 = self.settle(z1, R1, u - a * dud, ctol, 10, 8)
                if s1 is not None:
                    res1 = s1[1][nc:] - c
                    n1 = math.sqrt(float(res1 @ res1))
                    if descent:
                        dU = 0.5 * a * float((rw + res1 / wq) @ d)
                        ok = math.isfinite(dU) and dU <= 1e-4 * a * slope
                    else:
                        ok = math.isfinite(n1) and n1 <= (1 - 1e-4 * a) * nrm
                    if ok or n1 <= 1e-3 * tol:
                        break
                a *= 0.5
            else:
                if big <= 1e3 * tol:  # no descent at the rounding floor: converged
                    return (z, R, u), g, J, it
                return None
            reach = min(1.0, max(2 * reach * a / a0, 1e-3))
            z, R, (u, g, J, Kq, du), res, nrm = z1, R1, s1, res1, n1
        return None

    def _close(self, state) -> tuple[bool, tuple, tuple | None]:
        """Whether the Newton step at the start is short (1e-3 of the span, 1 deg): an equilibrium,
        stable or not, lies right there, and Newton's method on |Q| converges to it; the start
        with its cables solved; and ``settle``'s answer there (or None)."""
        r = self.robot
        s = self.settle(*state)
        if s is None:
            return False, state, None
        state = (state[0], state[1], s[0])
        try:
            d = np.linalg.solve(s[3], s[1][self.nc:])
        except np.linalg.LinAlgError:
            return False, state, s
        return bool(np.linalg.norm(d[:r.dim]) <= 1e-3 and np.linalg.norm(d[r.dim:]) <= math.radians(1.0)), state, s

    def solve(self, z, R, u, max_iter: int = 60, homotopy: bool = True, nearest: bool = False):
        """The equilibrium connected to the start (z, R, u): descent of the potential energy (a
        stable equilibrium, the one whose basin holds the start), else Newton's method on |Q| (the
        nearest equilibrium, stable or not; first with ``nearest`` or where the start's Newton step
        is short, ``_close``), else the Newton homotopy.
        (state, g, J, iterations) or None."""
        start = (np.asarray(z, dtype=float), np.asarray(R, dtype=float), np.asarray(u, dtype=float))
        zero = np.zeros(self.dof)
        out = None
        close, start, settled = self._close(start)
        nearest = nearest or close
        for descent in ((False, True) if nearest else (True, False)):
            out = self.correct(start, zero, TOL, max_iter if descent else 25, descent=descent, settled=settled)
            if out is not None:
                break
        if out is not None or not homotopy:
            return out
        u0 = self.cables(*start)
        if u0 is None:
            return None
        start = (start[0], start[1], u0)
        g0 = self.residual(*start)[self.nc:]
        state, t, dt, its = start, 0.0, 0.25, 0
        while t < 1.0:
            t1 = min(1.0, t + dt)
            last = t1 >= 1.0
            step = self.correct(state, (1 - t1) * g0, TOL if last else 1e-6 * max(1.0, float(np.max(np.abs(g0)))),
                                max_iter if last else 12)
            if step is None:
                dt *= 0.25
                if dt < 1e-4:
                    return None
                continue
            state, t, its = step[0], t1, its + step[3]
            dt = min(2 * dt, 0.5)
            if last:
                return state, step[1], step[2], its
        return None

    def stiffness(self, J: np.ndarray, Lr: float, Fr: float) -> np.ndarray:
        """Hessian of the potential energy over (p, w) [N/m, N/rad, N m/rad] at a solution, from the
        chart's (weighted) Jacobian: K = -(Qq - Qu Cu^-1 Cq)."""
        r = self.robot
        J = J / self.weights[:, None]
        nc, dof = self.nc, r.dof
        Cq, Cu, Qq, Qu = J[:nc, :dof], J[:nc, dof:], J[nc:, :dof], J[nc:, dof:]
        Ks = -(Qq - Qu @ np.linalg.solve(Cu, Cq))
        D = np.diag([1 / Lr] * r.dim + [1.0] * r.n_angles)
        K = Fr * Lr * D @ Ks @ D
        return 0.5 * (K + K.T)
