"""Direct kinematics of a body robot: given the unstretched lengths L0_i, the pose where the
platform settles, with the cable forces, and its stability.

Unknowns: the pose q (dim + angles) and each cable's (h_i, V_i); equations: compatibility
(dim per cable) and the generalised forces -dU/dq = 0 (``statics.pose_equations.Statics``), a square system
solved by IPOPT from a start pose (a rigid platform on sagging cables can have several equilibria,
so the start matters; for a point mass the equilibrium is unique, as in the plane: the
complementary energy is strictly convex). Stable when the Hessian of the potential energy over the
pose, K = -dQ/dq with the cable forces following the pose through compatibility, is positive definite.
"""
from __future__ import annotations

import math
import threading
from functools import lru_cache

import casadi as ca
import numpy as np

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.model.rotations import rotation
from cdpm_nlp.direct.pose_chart import ChartNewton, angles_of, stretch_tensions
from cdpm_nlp.statics.verify import check, position_tol
from cdpm_nlp.statics.pose_equations import Statics
from cdpm_nlp.direct.result import DirectResult, cable_states
from cdpm_nlp.statics.start import cable_guess, straight_tensions
from cdpm_nlp.errors import UsageError
from cdpm_nlp.compiled.fastcall import Packed
from cdpm_nlp.compiled.ipopt import ipopt_options
from cdpm_nlp.compiled.newton import secant_factor
from cdpm_nlp.compiled.status import SolverStatus, check_interrupted, from_ipopt


@lru_cache(maxsize=None)
def _dk_problem(dim: int, n: int, rigid: bool, _thread: int):
    s = Statics(dim, n, rigid)
    x = ca.vertcat(s.q, s.u)
    p = ca.vertcat(s.params, s.L0)
    g = ca.vertcat(s.compatibility(), s.generalized_force())
    opts = ipopt_options(max_iter=200)
    solver = ca.nlpsol(f"body_dk_{dim}_{n}_{int(rigid)}", "ipopt", {"x": x, "p": p, "f": 0, "g": g}, opts)
    # the cables alone, their ends held at a given pose: the start of the forces u
    cables = ca.nlpsol(f"body_dk_cables_{dim}_{n}_{int(rigid)}", "ipopt",
                       {"x": s.u, "p": ca.vertcat(p, s.q), "f": 0, "g": s.compatibility()}, opts)
    C, Q = s.compatibility(), s.generalized_force()
    # evaluated through buffers (``compiled.fastcall``): one per thread, like the solvers
    newton = Packed.build(f"body_dk_newton_{dim}_{n}_{int(rigid)}", [x, p], [g, ca.jacobian(g, x)], compile=False)
    blocks = Packed.build(f"body_dk_stiff_{dim}_{n}_{int(rigid)}", [x, p],
                          [ca.jacobian(C, s.q), ca.jacobian(C, s.u), ca.jacobian(Q, s.q), ca.jacobian(Q, s.u)],
                          compile=False)
    return solver, blocks, cables, newton


@lru_cache(maxsize=None)
def _dk_compiled(dim: int, n: int, rigid: bool, _thread: int):
    """``_dk_problem`` with its Newton and stiffness functions compiled (``compiled.jit``: once per shape, cached
    on disk), for paths and sweeps."""
    solver, blocks, cables, newton = _dk_problem(dim, n, rigid, _thread)
    return (solver, Packed(blocks.function, blocks.shapes, compile=True), cables,
            Packed(newton.function, newton.shapes, compile=True))


def _functions(robot: Robot, compiled: bool):
    return (_dk_compiled if compiled else _dk_problem)(robot.dim, robot.n, robot.rigid, threading.get_ident())


def scales(robot: Robot, L0) -> tuple[float, float]:
    """(length, force) scales: the span and the total weight carried."""
    return robot.span, robot.weight + float(np.sum(robot.weight_per_length * L0))


def parameters(robot: Robot, Lr: float, Fr: float) -> np.ndarray:
    return np.concatenate([(robot.anchors / Lr).ravel(order="F"), (robot.attachments / Lr).ravel(order="F"),
                           robot.com / Lr, robot.weight_per_length * Lr / Fr, robot.EA / Fr, [robot.weight / Fr]])


def stiffness(robot: Robot, x: np.ndarray, p: np.ndarray, Lr: float, Fr: float,
              compiled: bool = False) -> np.ndarray:
    """Hessian of the potential energy over the pose [N/m, N/rad, N m/rad], from the scaled solution
    (``compiled``: its functions compiled, ``_dk_compiled``)."""
    blocks = _functions(robot, compiled)[1]
    Cq, Cu, Qq, Qu = (np.atleast_2d(b) for b in blocks(x, p))
    Ks = -(Qq - Qu @ np.linalg.solve(Cu, Cq))
    D = np.diag([1 / Lr] * robot.dim + [1.0] * robot.n_angles)
    K = Fr * Lr * D @ Ks @ D
    return 0.5 * (K + K.T)


def cables_alone(robot: Robot, L0, position, angles, Lr: float, Fr: float):
    """(x0, p, u, ok): the scaled DK start at the pose with straight-cable forces, the DK parameters,
    and the cables' forces u (scaled) with their ends held at the pose (ok: IPOPT succeeded).
    Each cable's shape for given ends and length is unique (its complementary energy is strictly
    convex), so u are the forces of the pose's cables, whatever holds the platform."""
    r = robot
    pos, ang = np.asarray(position, dtype=float), np.asarray(angles, dtype=float)
    h, V = cable_guess(r, pos, ang, straight_tensions(r, pos, ang, 1e-3 * r.weight), L0)
    u0 = np.column_stack([h, V]).ravel() / Fr
    x0 = np.concatenate([pos / Lr, ang, u0])
    p = np.concatenate([parameters(r, Lr, Fr), np.asarray(L0, dtype=float) / Lr])
    cables = _dk_problem(r.dim, r.n, r.rigid, threading.get_ident())[2]
    cs = cables(x0=u0, p=np.concatenate([p, x0[:r.dof]]), lbg=0, ubg=0)
    return x0, p, np.array(cs["x"]).ravel(), bool(cables.stats().get("success", False))


def continuation(chain, target) -> tuple | None:
    """Where a DK continued along a chain of targets starts at ``target``: (position [m], angles
    [rad], forces (n, dim) [N]) of the last equilibrium, extrapolated along a straight chain
    (``compiled.newton.secant_factor``); None without one. ``chain``: (last, before or None), each
    (target, position, angles, forces) of a solved equilibrium (``BodyDirect.continued``)."""
    if chain is None:
        return None
    last, before = chain
    k = None if before is None else secant_factor(before[0], last[0], target)
    if k is None:
        return last[1:]
    return tuple(z1 + k * (z1 - z0) for z1, z0 in zip(last[1:], before[1:]))


def start_position(robot: Robot, L0: np.ndarray, R: np.ndarray | None = None) -> np.ndarray:
    """Least squares of |a_i - p - R b_i| = L0_i (straight cables; R: the identity), from below the
    anchors' centroid."""
    a = robot.anchors - robot.attachments @ (np.eye(robot.dim) if R is None else R).T
    p = a.mean(axis=0)
    p[-1] -= 0.5 * float(np.mean(L0))
    for _ in range(50):
        d = p - a
        r = np.linalg.norm(d, axis=1)
        J = d / np.maximum(r, 1e-300)[:, None]
        step = np.linalg.lstsq(J, -(r - L0), rcond=None)[0]
        p = p + step
        if np.linalg.norm(step) < 1e-12 * robot.span:
            break
    return p


class BodyDirect:
    """Direct solver for one body robot (the IPOPT problem is built once per robot shape)."""

    def __init__(self, robot: Robot, *, compiled: bool = False) -> None:
        """``compiled``: the Newton and stiffness functions compiled to C (``compiled.jit``; a second or two
        once per robot shape), for paths and sweeps."""
        self.robot = robot
        self.compiled = compiled

    def solve(self, L0, start=None, guess: DirectResult | None = None, newton: bool = True,
              describe: bool = True) -> DirectResult:
        """Equilibrium for unstretched lengths L0 [m]; start: (position [m], angles [rad]) or None;
        guess: a solved neighbour (nearby lengths), from which Newton's method on the square system
        is tried first (continuation along a path or a grid). From ``start``: the globalised
        Newton method in a rotation chart (``direct.pose_chart``: the equilibrium whose basin holds
        the start, stable where one is), else IPOPT from the cables alone at the start pose (which
        may end anywhere; the verification judges). ``newton=False``: IPOPT alone.
        ``describe=False``: no per-cable states in the result (``forces`` only; verified and
        classified all the same), for loops that need the pose alone."""
        r = self.robot
        L0 = self._lengths(L0)
        if start is None:
            pos, ang = start_position(r, L0), np.zeros(r.n_angles)
        else:
            pos, ang = np.asarray(start[0], dtype=float), np.asarray(start[1], dtype=float)
        Lr, Fr = scales(r, L0)
        if guess is not None and guess.solved:
            out = self._newton(L0, guess, Lr, Fr, describe=describe)
            if out is not None:
                return out
        if newton:
            out = self._global(L0, pos, ang, Lr, Fr, describe)
            if out is not None:
                return out
        x0, p, u, ok = cables_alone(r, L0, pos, ang, Lr, Fr)
        # the start then holds the forces of the start pose, not straight-cable ones
        if ok:
            x0 = np.concatenate([x0[:r.dof], u])
        solver = _dk_problem(r.dim, r.n, r.rigid, threading.get_ident())[0]
        sol = solver(x0=x0, p=p, lbg=0, ubg=0)
        check_interrupted()
        stats = solver.stats()
        return self._result(np.array(sol["x"]).ravel(), p, L0, Lr, Fr, from_ipopt(stats.get("return_status", "")),
                            int(stats.get("iter_count", 0)), "ipopt", describe)

    def from_start(self, L0, position, angles, nearest: bool = False, describe: bool = True):
        """The verified equilibrium the globalised Newton method reaches from the start pose
        (position [m], angles [rad]), or None (no IPOPT fallback); ``nearest``: Newton's method on
        the residual first (it may end at an unstable equilibrium), else energy descent first."""
        L0 = self._lengths(L0)
        Lr, Fr = scales(self.robot, L0)
        return self._global(L0, np.asarray(position, dtype=float), np.asarray(angles, dtype=float), Lr, Fr,
                            describe, nearest)

    def _global(self, L0, position, angles, Lr: float, Fr: float, describe: bool = True, nearest: bool = False):
        """The equilibrium connected to the start pose by the globalised Newton method in a rotation
        chart (``direct.pose_chart``), from straight-cable forces; verified, or None."""
        r = self.robot
        h, V = cable_guess(r, position, angles, stretch_tensions(r, position, angles, L0), L0)
        p = np.concatenate([parameters(r, Lr, Fr), L0 / Lr])
        R = rotation(angles, r.dim) if r.rigid else np.eye(r.dim)
        chart = ChartNewton(r, p, Lr, self.compiled)
        out = chart.solve(np.asarray(position, dtype=float) / Lr, np.array(R), np.column_stack([h, V]).ravel() / Fr,
                          nearest=nearest)
        if out is None:
            return None
        (z, R, u), _, J, it = out
        ang = angles_of(R) if r.rigid else np.zeros(0)
        x = np.concatenate([z, ang, u])
        # the stiffness in the angles' own chart, except at pitch +-90 deg, where that chart is singular;
        # a point mass has no angles: the chart's Jacobian at the solution is the square system's
        chart_k = not r.rigid or (r.dim == 3 and abs(math.cos(ang[1])) < 1e-6)
        K = chart.stiffness(J, Lr, Fr) if chart_k else None
        res = self._result(x, p, L0, Lr, Fr, SolverStatus.CONVERGED, it, "newton", describe, K)
        return res if res.solved else None

    def _newton(self, L0, guess: DirectResult, Lr: float, Fr: float, max_iter: int = 12, describe: bool = True):
        """Newton's method from a neighbour's equilibrium (``_newton_x``)."""
        u = guess.forces if guess.forces is not None else np.column_stack(
            [np.array([c.h for c in guess.cables]), [c.V for c in guess.cables]])
        return self._from(L0, guess.position, guess.angles, u, Lr, Fr, max_iter, describe)

    def _from(self, L0, position, angles, forces, Lr: float, Fr: float, max_iter: int = 12, describe: bool = True):
        x = np.concatenate([np.asarray(position, dtype=float) / Lr, np.asarray(angles, dtype=float),
                            np.asarray(forces, dtype=float).ravel() / Fr])
        return self._newton_x(x, np.concatenate([parameters(self.robot, Lr, Fr), L0 / Lr]), L0, Lr, Fr, max_iter,
                              describe)

    def continued(self, L0, position, angles, forces, describe: bool = True) -> DirectResult | None:
        """The equilibrium for lengths L0 [m] by Newton's method alone, from a nearby one: pose
        (position [m], angles [rad]) and per cable (h, V) [N] (``DirectResult.forces``), as
        along a path; verified, or None (then ``solve`` decides)."""
        L0 = self._lengths(L0)
        Lr, Fr = scales(self.robot, L0)
        return self._from(L0, position, angles, forces, Lr, Fr, describe=describe)

    def _lengths(self, L0) -> np.ndarray:
        n = self.robot.n
        L0 = np.asarray(L0, dtype=float)
        if L0.shape != (n,) or not np.all(np.isfinite(L0)) or np.any(L0 <= 0):
            raise UsageError(f"lengths: expected {n} finite values > 0 (one per cable)")
        return L0

    def _newton_x(self, x, p, L0, Lr: float, Fr: float, max_iter: int = 12, describe: bool = True):
        """Newton's method on compatibility and balance (the square system) from the scaled x,
        each step halved until the residual norm falls; the verified result, or None (then IPOPT
        decides)."""
        r = self.robot
        newton = _functions(r, self.compiled)[3]
        g, J = newton(x, p)
        nrm = float(np.linalg.norm(g))
        for it in range(1, max_iter + 1):
            if not math.isfinite(nrm):
                return None
            if np.max(np.abs(g)) < 1e-14:
                break
            try:
                d = np.linalg.solve(J, g)
            except np.linalg.LinAlgError:
                return None
            for _ in range(8):
                g1, J1 = newton(x - d, p)
                n1 = float(np.linalg.norm(g1))
                if n1 < (1 - 1e-4) * nrm or nrm < 1e-13:
                    break
                d = 0.5 * d
            else:
                return None
            x, g, J, nrm = x - d, g1, J1, n1
        else:
            return None
        res = self._result(x, p, L0, Lr, Fr, SolverStatus.CONVERGED, it, "newton", describe)
        return res if res.solved else None

    def _result(self, x, p, L0, Lr, Fr, status, iterations: int, method: str, describe: bool = True,
                K: np.ndarray | None = None) -> DirectResult:
        """The result at the scaled solution x: verified independently, with its stability."""
        r = self.robot
        q = x[:r.dof]
        position, angles = q[:r.dim] * Lr, q[r.dim:]
        u = x[r.dof:].reshape(r.n, r.dim) * Fr
        h, V = u[:, :-1], u[:, -1]
        ver = check(r, position, angles, h, V, L0)
        solved = ver.ok(position_tol(r))
        if K is None or not solved:
            K = stiffness(r, x, p, Lr, Fr, self.compiled) if solved else np.full((r.dof, r.dof), np.nan)
        eig = np.linalg.eigvalsh(K) if solved else np.full(r.dof, np.nan)
        msg = "" if solved else f"no verified equilibrium found from the start pose (IPOPT: {status.value})"
        cables = cable_states(r, position, angles, h, V, L0) if solved and describe else ()
        return DirectResult("solved" if solved else "failed", position, cables, bool(solved and np.all(eig > 0)),
                            eig, ver, iterations, method, msg, r, angles=angles, forces=u if solved else None)
