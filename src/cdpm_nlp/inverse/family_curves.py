"""The force curves of the solution family (``inverse.family``): one cable's force on the
end-effector at a fixed target as its unstretched length varies, tabulated (NumPy only).

At a fixed target each cable's unstretched length L0_i fixes its (H_i, V_i) uniquely (Eq. 5 for one
cable: the gradient of a strictly convex complementary energy), so its force on the end-effector,
f_i = (-H_i, V_i - w_i L0_i), traces a curve as L0_i varies: from a large pull along the chord
(short, stretched cable) to a large pull straight down (long cable hanging below the end-effector).
A cable off its anchor's vertical is parameterised by log|H|, one on it (H = 0) by its vertical
force, both branches: hanging (pulling up) and folded (hanging below the end-effector, pulling it
down, V - w L0 < 0).

For a cable parameterised by H the catenary is solved in closed form for an inextensible cable,
    kappa = w X/H, mu = w Y/H, s = sinh(kappa/2), A = asinh(mu/(2 s)),
    V = H sinh(kappa/2 - A),  L0 = sqrt((2 H s/w)^2 + Y^2),
(X = |dx|, Y = dy; from cosh p - cosh q = 2 sinh((p+q)/2) sinh((p-q)/2)), then corrected for the
elastic stretch by Newton's method on Eq. (3).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdpm_nlp.statics.verify import end_offsets

LAMBDA_CAP = 1e4  # aspect ratios beyond this are not scanned
COARSE, FINE = 120, 600  # table points per cable: range finding, then the table itself


@dataclass(frozen=True)
class Curve:
    """One cable's force curve at a target, tabulated along an increasing parameter ``t``
    (log|H| for a cable off its anchor's vertical, the vertical force f_y [N] on it)."""

    vertical: bool
    sign: float  # sign of H
    t: np.ndarray
    H: np.ndarray
    V: np.ndarray
    L0: np.ndarray

    def at(self, t: np.ndarray):
        """(H, V, L0) interpolated at parameters t (nan outside the table)."""
        out = [np.interp(t, self.t, y, left=np.nan, right=np.nan) for y in (self.V, self.L0)]
        H = np.zeros_like(out[0]) if self.vertical else self.sign * np.exp(t)
        return H, out[0], out[1]

    def fy(self, w: float) -> np.ndarray:
        return self.V - w * self.L0

    def param_of_length(self, L0: float) -> np.ndarray:
        """Parameters where the tabulated length crosses L0 (usually one: L0 falls as t rises)."""
        d = self.L0 - L0
        k = np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) <= 0)[0]
        th = d[k] / np.where(d[k] == d[k + 1], 1.0, d[k] - d[k + 1])
        return self.t[k] + th * (self.t[k + 1] - self.t[k])


def _solve_given_h(H, X, Y, w, EA, refine: bool = True):
    """(V, L0, ok) of cables with horizontal tension H > 0 spanning (X > 0, Y), elementwise over
    arrays of equal size (H, X, Y [m], w [N/m], EA [N]); without ``refine`` the better of the two
    closed-form starts (for finding a table's range)."""
    l = np.hypot(X, Y)
    with np.errstate(all="ignore"):
        # start A: the inextensible closed form for the span less the elastic stretch (fixed point)
        V, L0 = np.zeros_like(H), np.zeros_like(H)
        ws = np.where(w > 0, w, 1.0)
        for _ in range(3):
            Xe = X - H * L0 / EA
            Ye = Y - L0 * (w * L0 / 2 - V) / EA
            kap = np.clip(ws * Xe / H, 1e-300, 1400.0)
            s = np.sinh(kap / 2)
            A = np.arcsinh(ws * Ye / H / (2 * s))
            V = H * np.sinh(kap / 2 - A)
            L0 = np.where(Xe > 0, np.hypot(2 * H * s / ws, Ye), np.nan)
        # start B: a taut bar carrying half its weight at each end (exact for a weightless cable)
        T = H * l / X
        LB = l / (1 + T / EA)
        VB = T * (-Y) / l + w * LB / 2
        eA, eB = end_offsets(H, V, L0, w, EA), end_offsets(H, VB, LB, w, EA)
        ra = np.hypot(eA[:, 0] - X, eA[:, 1] - Y)
        rb = np.hypot(eB[:, 0] - X, eB[:, 1] - Y)
        pick_b = ~(ra <= rb) | (w == 0)
        V, L0 = np.where(pick_b, VB, V), np.where(pick_b, LB, L0)
        r = np.where(pick_b, rb, ra)
        rx = np.where(pick_b, eB[:, 0], eA[:, 0]) - X
        ry = np.where(pick_b, eB[:, 1], eA[:, 1]) - Y
        if not refine:
            return V, L0, np.isfinite(r) & (L0 > 0)
        tol = 1e-11 * l
        # beyond the scanned aspect ratios a point is of no use: not refined. Nor is one whose H
        # cannot span X with any L0 up to that cap: X = H L0/EA + (H/w)(asinh(V/H) - asinh((V - w L0)/H))
        # (Eq. 3) is at most H L0/EA + (2 H/w) asinh(w L0/(2 H)) (the asinh difference over an
        # interval of length w L0/H is largest centred on 0), increasing in L0. (Such points, the
        # low end of a table's range, took most of a scan's Newton iterations without converging.)
        cap = 2 * LAMBDA_CAP * l
        reach = H * cap / EA + 2 * H / ws * np.arcsinh(ws * cap / (2 * H))
        act = np.nonzero((r > tol) & (w > 0) & np.isfinite(r) & ~(L0 > cap) & ~(reach < X * (1 - 1e-6)))[0]
        for _ in range(12):
            if act.size == 0:
                break
            h, x_, y_, w_, ea = H[act], X[act], Y[act], w[act], EA[act]
            v, L, qx, qy, q = V[act], L0[act], rx[act], ry[act], r[act]
            b = w_ * L - v
            Na, Nb = np.hypot(h, v), np.hypot(h, b)
            j11 = h / w_ * (1 / Na - 1 / Nb)
            j12 = h / ea + h / Nb
            j21 = -L / ea - (b / Nb + v / Na) / w_
            j22 = b / ea + b / Nb
            det = j11 * j22 - j12 * j21
            dV = -(j22 * qx - j12 * qy) / det
            dL = -(-j21 * qx + j11 * qy) / det
            t = np.where(dL < -0.9 * L, -0.9 * L / np.where(dL == 0, 1.0, dL), 1.0)
            done = np.zeros(act.size, bool)
            for _ in range(8):  # backtracking on the residual norm
                vn, Ln = v + t * dV, L + t * dL
                e = end_offsets(h, vn, Ln, w_, ea)
                nx, ny = e[:, 0] - x_, e[:, 1] - y_
                rn = np.hypot(nx, ny)
                good = ~done & (rn < q)
                v, L, qx, qy, q = (np.where(good, a, c) for a, c in ((vn, v), (Ln, L), (nx, qx), (ny, qy), (rn, q)))
                done |= good
                if done.all():
                    break
                t = np.where(done, t, 0.5 * t)
            V[act], L0[act], rx[act], ry[act], r[act] = v, L, qx, qy, q
            act = act[done & (q > tol[act])]

        ok = np.isfinite(r) & (r <= 1e-8 * l) & (L0 > 0)
    return V, L0, ok


def _vertical_lengths(f, Y, w, EA):
    """(V, L0, ok) of a cable on its anchor's vertical (span Y) whose end pulls with f [N] upward:
    hanging (f >= 0, the whole cable below its anchor in tension) or folded (f < 0, its lowest
    point below the end-effector, 0 <= V <= w L0); Eq. (3) at H = 0, a quadratic in L0."""
    with np.errstate(all="ignore"):
        a = w / (2 * EA)
        b = 1 + f / EA
        c = np.where(f >= 0, Y, Y + (2 * f / w if w > 0 else np.nan))
        if Y > 0:  # anchor below the end-effector: only a cable hanging from it down to the anchor
            b = f / EA - 1
            c = np.full_like(f, Y)
            disc = b * b - 4 * a * c
            L0 = 2 * c / (-b + np.sqrt(disc))
            V = f + w * L0
            ok = (disc >= 0) & (V <= 0) & (L0 > 0)
            return V, L0, ok
        disc = b * b - 4 * a * c
        L0 = 2 * (-c) / (b + np.sqrt(disc))
        V = f + w * L0
        ok = (disc >= 0) & (L0 > 0) & (b > 0) & ((f >= 0) | (V >= 0))
    return V, L0, ok


def curves(d: np.ndarray, w: np.ndarray, EA: np.ndarray, force: float, tcap: np.ndarray,
           vertical: np.ndarray, ranges: dict | None = None, reuse: list | None = None) -> list[Curve | None]:
    """The force curves of cables spanning d (n, 2) [m] from their anchors; ``force`` is the
    problem's force scale [N], ``tcap`` the largest tension worth tabulating per cable [N];
    ``ranges``: {cable: (lo, hi)} windows of log|H| to tabulate instead of the whole curve;
    ``reuse``: the curves of the same target to keep for the cables without a window."""
    n = d.shape[0]
    l = np.hypot(d[:, 0], d[:, 1])
    out: list[Curve | None] = [None] * n
    nv = np.nonzero(~vertical)[0]
    if reuse is not None:
        out = [None if ranges and i in ranges else reuse[i] for i in range(n)]
        nv = np.array([i for i in nv if ranges and i in ranges], dtype=int)
        vertical = np.zeros(n, bool)  # the vertical cables' curves are reused

    def table(u, refine=True):  # u: (m, k) log H for the cables nv
        m = u.shape[0]
        rep = lambda x: np.broadcast_to(x[nv], (m, nv.size)).ravel()  # noqa: E731
        H = np.exp(u).ravel()
        V, L0, ok = _solve_given_h(H, rep(np.abs(d[:, 0])), rep(d[:, 1]), rep(w), rep(EA), refine)
        with np.errstate(all="ignore"):
            tm = np.maximum(np.hypot(H, V), np.hypot(H, rep(w) * L0 - V))
        ok &= (L0 <= LAMBDA_CAP * rep(l)) & (tm <= rep(tcap))
        return V.reshape(m, -1), L0.reshape(m, -1), ok.reshape(m, -1)

    if nv.size:
        u = np.linspace(np.log(1e-16 * force), np.log(tcap[nv]), COARSE)
        _, _, ok = table(u, refine=False)
        lo = np.empty(nv.size)
        hi = np.empty(nv.size)
        good = np.ones(nv.size, bool)
        for q in range(nv.size):
            idx = np.nonzero(ok[:, q])[0]
            if idx.size == 0:
                good[q] = False
                lo[q] = hi[q] = u[0, q]
                continue
            lo[q], hi[q] = u[max(idx[0] - 1, 0), q], u[min(idx[-1] + 1, COARSE - 1), q]
        for q, i in enumerate(nv):
            if ranges and i in ranges:
                lo[q], hi[q] = ranges[i]
        u = np.linspace(lo, hi, FINE)
        V, L0, ok = table(u)
        for q, i in enumerate(nv):
            m = ok[:, q]
            if good[q] and m.sum() >= 2:
                out[i] = Curve(False, float(np.sign(d[i, 0])), u[m, q], np.exp(u[m, q]), V[m, q], L0[m, q])
    for i in np.nonzero(vertical)[0]:
        mags = np.geomspace(1e-12 * force, tcap[i], FINE // 2)
        f = np.concatenate([-mags[::-1], mags])
        V, L0, ok = _vertical_lengths(f, d[i, 1], float(w[i]), float(EA[i]))
        ok &= L0 <= LAMBDA_CAP * l[i]
        if ok.sum() >= 2:
            out[i] = Curve(True, 0.0, f[ok], np.zeros(int(ok.sum())), V[ok], L0[ok])
    return out
