"""Many direct problems of one body robot at once: the sag column of a path, of a grid column or of
a list of targets, where each sample's lengths are known before any equilibrium is needed.

Newton's method on the square system of ``direct.pose`` (compatibility and balance), for every sample
together: one mapped call of the compiled residual-and-Jacobian function per iteration and stacked
NumPy solves, each sample with its own step halving. The start of each sample is its own (the
target pose, straight-cable forces), refined first with the pose held (the cables alone, whose
shape for given ends is unique), so no sample depends on another. Every answer is verified
independently with the tests of ``statics.verify.check`` (``check_many``: the same closed forms and
tolerances, stacked) and classified by the stiffness of ``direct.pose.stiffness`` (stacked). A sample
that does not converge or verify is marked unsolved: the caller solves it one by one.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdpm_nlp.model.robot import Robot

from cdpm_nlp.model.rotations import rotation
from cdpm_nlp.statics.verify import FORCE_TOL, position_tol
from cdpm_nlp.direct.pose import _functions, parameters
from cdpm_nlp.compiled.fastcall import mapped as _mapped
from cdpm_nlp.statics.verify import end_offsets, spatial_end_offsets

@dataclass
class ManyDK:
    """Per sample k: solved (converged, verified, finite stiffness), stable (stiffness positive
    definite), the pose (position [m], angles [rad]), per cable forces (h, V) [N] (as
    ``DirectResult.forces``) and Newton's iterations."""

    solved: np.ndarray  # (K,) bool
    stable: np.ndarray  # (K,) bool
    position: np.ndarray  # (K, dim)
    angles: np.ndarray  # (K, n_angles)
    forces: np.ndarray  # (K, n, dim)
    iterations: np.ndarray  # (K,) int


def _evaluate(fn, X: np.ndarray, P: np.ndarray, sizes: tuple[int, ...]) -> list[np.ndarray]:
    """The packed outputs of ``fn`` at the columns of X (scaled unknowns) and P (parameters), split
    into (K, *shape) arrays: vectors (K, m), matrices (K, rows, cols)."""
    out = _mapped(fn, X.shape[1])(np.vstack([X, P]))
    parts, k = [], 0
    for shape in sizes:
        size = int(np.prod(shape))
        blk = out[k:k + size]
        parts.append(blk.T.copy() if len(shape) == 1 or shape[1] == 1 else
                     blk.reshape(shape[0], shape[1], -1, order="F").transpose(2, 0, 1))
        k += size
    return parts


def _newton(fn, shapes, X, P, rows, cols, max_iter: int):
    """Newton on the rows ``rows`` in the unknowns ``cols`` (slices of the system) for the
    samples, each step halved until its residual norm falls (at most 8 times); returns
    (X, converged, iterations)."""
    K = X.shape[1]
    g, J = _evaluate(fn, X, P, shapes)
    done = np.zeros(K, bool)
    its = np.zeros(K, int)
    live = np.ones(K, bool)
    nrm = np.linalg.norm(g[:, rows], axis=1)
    for _ in range(max_iter + 1):
        res = np.max(np.abs(g[:, rows]), axis=1)
        done |= live & (res < 1e-14)
        live &= ~done & np.isfinite(nrm)
        if not live.any():
            break
        idx = np.flatnonzero(live)
        A = J[idx, rows, cols]
        try:
            d = np.linalg.solve(A, g[idx][:, rows, None])[..., 0]
        except np.linalg.LinAlgError:  # a singular sample among them: one by one
            d = np.full((idx.size, A.shape[2]), np.nan)
            for j, i in enumerate(idx):
                try:
                    d[j] = np.linalg.solve(A[j], g[i, rows])
                except np.linalg.LinAlgError:
                    pass
        its[idx] += 1
        step = np.ones(idx.size)
        todo = np.isfinite(d).all(axis=1)
        live[idx[~todo]] = False
        for _ in range(9):
            if not todo.any():
                break
            t = idx[todo]
            Xt = X[:, t].copy()
            Xt[cols] -= (d[todo] * step[todo, None]).T
            gt, Jt = _evaluate(fn, Xt, P[:, t], shapes)
            nt = np.linalg.norm(gt[:, rows], axis=1)
            ok = np.isfinite(nt) & ((nt < (1 - 1e-4) * nrm[t]) | (nrm[t] < 1e-13))
            acc = t[ok]
            X[:, acc], g[acc], J[acc], nrm[acc] = Xt[:, ok], gt[ok], Jt[ok], nt[ok]
            pos = np.flatnonzero(todo)
            todo[pos[ok]] = False
            step[todo] *= 0.5
        live[idx[todo]] = False  # no descent within 8 halvings
    return X, done, its


def solve_many(robot: Robot, L0, position, angles, forces, *, compiled: bool = True,
               max_iter: int = 30) -> ManyDK:
    """The equilibria for lengths L0 (K, n) [m] from starts: position (K, dim) [m], angles
    (K, n_angles) [rad], forces (K, n, dim) [N] (per cable (h, V), ``statics.start.cable_guess``)."""
    r = robot
    L0 = np.atleast_2d(np.asarray(L0, dtype=float))
    K, n, dim, dof = L0.shape[0], r.n, r.dim, r.dof
    Lr = r.span
    Fr = r.weight + L0 @ r.weight_per_length
    P = np.vstack([np.stack([parameters(r, Lr, f) for f in Fr], axis=1), (L0 / Lr).T])
    pos = np.asarray(position, dtype=float).reshape(K, dim)
    ang = np.asarray(angles, dtype=float).reshape(K, r.n_angles)
    u = np.asarray(forces, dtype=float).reshape(K, n * dim) / Fr[:, None]
    X = np.vstack([(pos / Lr).T, ang.T, u.T])
    newton = _functions(r, compiled)[3]
    fn, shapes = newton.function, newton.shapes
    nx = X.shape[0]
    comp = slice(0, n * dim)  # compatibility rows come first (direct.pose._dk_problem)
    X, _, _ = _newton(fn, shapes, X, P, comp, slice(dof, nx), 12)  # the cables alone
    X, done, its = _newton(fn, shapes, X, P, slice(0, nx), slice(0, nx), max_iter)
    position = (X[:dim] * Lr).T
    angles = X[dim:dof].T.copy()
    forces = (X[dof:].T * Fr[:, None]).reshape(K, n, dim)
    ok = done & check_many(r, position, angles, forces, L0)
    stable = np.zeros(K, bool)
    if ok.any():
        eig = _stiffness_min(r, X[:, ok], P[:, ok], Lr, Fr[ok], compiled)
        good = np.isfinite(eig)
        ok[np.flatnonzero(ok)[~good]] = False
        stable[np.flatnonzero(ok)] = eig[good] > 0
    return ManyDK(ok, stable, position, angles, forces, its)


def _stiffness_min(r: Robot, X, P, Lr: float, Fr: np.ndarray, compiled: bool) -> np.ndarray:
    """Smallest eigenvalue per sample of ``direct.pose.stiffness`` (NaN where it is not finite)."""
    blocks = _functions(r, compiled)[1]
    Cq, Cu, Qq, Qu = _evaluate(blocks.function, X, P, blocks.shapes)
    Cq, Qq = (a.reshape(a.shape[0], -1, r.dof) for a in (Cq, Qq))
    Qu = Qu.reshape(Qu.shape[0], r.dof, -1)
    with np.errstate(all="ignore"):
        try:
            Ks = -(Qq - Qu @ np.linalg.solve(Cu, Cq))
        except np.linalg.LinAlgError:
            return np.full(X.shape[1], np.nan)
        D = np.array([1 / Lr] * r.dim + [1.0] * r.n_angles)
        Kf = (Fr * Lr)[:, None, None] * D[None, :, None] * Ks * D[None, None, :]
        Kf = 0.5 * (Kf + Kf.transpose(0, 2, 1))
        bad = ~np.isfinite(Kf).all(axis=(1, 2))
        Kf[bad] = 0.0
        eig = np.linalg.eigvalsh(Kf)[:, 0]
    eig[bad] = np.nan
    return eig


def check_many(r: Robot, position, angles, forces, L0) -> np.ndarray:
    """``body_check.check(...).ok(position_tol(r))`` per sample, stacked: cable ends on the
    attachment points, forces (and moments about the centre of mass) balanced."""
    K, n, dim = forces.shape
    h, V = forces[:, :, :-1], forces[:, :, -1]
    w, EA = np.broadcast_to(r.weight_per_length, (K, n)), np.broadcast_to(r.EA, (K, n))
    with np.errstate(all="ignore"):
        if dim == 2:
            off = end_offsets(h[..., 0], V, L0, w, EA)
        else:
            off = spatial_end_offsets(h[..., 0], h[..., 1], V, L0, w, EA)
        ends = r.anchors[None] + off.reshape(K, n, dim)
        if r.rigid:
            R = np.stack([rotation(a, dim) for a in angles])
            arm = np.einsum("kij,nj->kni", R, r.attachments - r.com)
            att = position[:, None, :] + np.einsum("kij,nj->kni", R, r.attachments)
        else:
            att = position[:, None, :] + r.attachments[None]
        err = np.max(np.linalg.norm(ends - att, axis=2), axis=1)
        f = np.concatenate([-h, (V - r.weight_per_length * L0)[..., None]], axis=2)
        scale = r.weight + L0 @ r.weight_per_length
        net = f.sum(axis=1)
        net[:, -1] -= r.weight
        eq = np.linalg.norm(net, axis=1) / scale
        mom = np.zeros(K)
        if r.rigid:
            if dim == 2:
                m = (arm[..., 0] * f[..., 1] - arm[..., 1] * f[..., 0]).sum(axis=1)[:, None]
            else:
                m = np.cross(arm, f).sum(axis=1)
            mom = np.linalg.norm(m, axis=1) / (scale * max(r.size, 1e-300))
    vals = np.stack([err, eq, mom], axis=1)
    return np.isfinite(vals).all(axis=1) & (err <= position_tol(r)) & (eq <= FORCE_TOL) & (mom <= FORCE_TOL)
