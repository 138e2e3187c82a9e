"""The solution family of the inverse problem at one target, searched globally (NumPy only).

At a fixed target each cable's unstretched length L0_i fixes its (H_i, V_i) uniquely (Eq. 5 for one
cable: the gradient of a strictly convex complementary energy), so its force on the end-effector,
f_i = (-H_i, V_i - w_i L0_i), traces a curve as L0_i varies: from a large pull along the chord
(short, stretched cable) to a large pull straight down (long cable hanging below the end-effector).
A solution of the inverse problem is one point per curve with sum f_i = (0, M g) (Eq. 4).

Parameterised by log|H_i| the horizontal balance is linear, H_k = -sum_{i != k} H_i, and the vertical
balance is one scalar equation whose roots are bracketed by sign changes on a grid of the other
parameters: an exhaustive scan of the (n - 2)-dimensional family, dense for few cables. A cable on
its anchor's vertical (H = 0) is parameterised by its vertical force instead, both branches: hanging
(pulling up) and folded (hanging below the end-effector, pulling it down, V - w L0 < 0).

The roots are approximate (tables, linear interpolation; each bracketed root of the balance is
refined on them by the Illinois method): each is a start for the exact NLP, so that
the best local optimum over the family's branches is the global one up to the scan's resolution.
The curves themselves (the catenary solved per cable along them) are in ``inverse.family_curves``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cdpm_nlp.inverse import family_curves

BUDGET = 80_000  # grid points of one scan
ZOOM_NEAR = 1.5  # a member within this factor of a tension bound is rescanned around (``_zoomed``)
ZOOM_STEPS = 2.0  # ... over this many grid spacings either side
ZOOM_BRANCHES = 3  # ... at most this many members (the nearest to a bound, one per branch)
ZOOM_PROMISE = 1e-4  # ... and around a change of branch that may hold a better member by this (relative)
PER_BRANCH = 3  # starts per branch at most (``pick``)
DISTINCT = 0.05  # ... each differing from the others in some log Lambda by more than this
ROOT_STEPS = 40  # Illinois steps refining each bracketed root of the vertical balance (``_bracketed``)
ROOT_TOL = 1e-10  # ... to this residual, relative to the force scale


@dataclass(frozen=True)
class Candidates:
    """Approximate members of the solution family: (m, n) arrays H, V [N], L0 [m]."""

    H: np.ndarray
    V: np.ndarray
    L0: np.ndarray

    @property
    def size(self) -> int:
        return self.H.shape[0]


def scan(anchors, target, w, EA, weight, tmin, tmax, vertical, fixed=(), force=None, zoom: bool = False,
         ranges: dict | None = None, reuse: list | None = None) -> Candidates | None:
    """Approximate solutions of the inverse problem at ``target`` [m] on a grid of the family.

    anchors (n, 2) [m], w [N/m], EA [N], weight M g [N], tmin/tmax per cable [N], vertical: cables
    on their anchor's vertical; fixed: (cable index from 0, L0 [m]) pairs. Returns the roots that
    satisfy the tension bounds within 10 % (starts, not answers), or None when the scan does not
    apply (a curve could not be tabulated). ``zoom``: rescan around the members nearest a tension
    bound (``_zoomed``); ``ranges``: the log|H| windows of such a rescan, ``reuse``: the curves of
    the first scan, kept for the cables without a window.
    """
    a = np.asarray(anchors, dtype=float)
    n = a.shape[0]
    d = np.asarray(target, dtype=float) - a
    l = np.hypot(d[:, 0], d[:, 1])
    F = float(force if force is not None else weight + np.sum(w * l))
    cap = np.minimum(np.where(np.isfinite(tmax), tmax, np.inf), 1e6 * F)
    vertical = np.asarray(vertical, bool)
    curves = family_curves.curves(d, np.asarray(w, float), np.asarray(EA, float), F, cap, vertical, ranges, reuse)
    if any(c is None for c in curves):
        return None
    fixed = dict(fixed)
    # parameters of the fixed cables
    const_t = {}
    for i, L in fixed.items():
        ts = curves[i].param_of_length(L)
        if ts.size == 0:
            return Candidates(np.empty((0, n)), np.empty((0, n)), np.empty((0, n)))
        const_t[i] = ts[:1]
    free = [i for i in range(n) if i not in fixed]
    nonv = [i for i in free if not vertical[i]]
    vert = [i for i in free if vertical[i]]
    if not nonv and any(not vertical[i] for i in range(n)):
        return None  # horizontal balance by prescribed cables alone: not scanned
    k = None
    if nonv:  # the dependent H: a cable of the side with fewer cables
        k = _dependent(nonv, [curves[i].sign for i in nonv])
    j = vert[0] if vert else None  # the dependent vertical force
    params = [i for i in free if i != k and i != j]
    roots_along = j is None  # the vertical balance is solved by bracketing along the last axis
    if roots_along and not params:
        return None
    P = len(params)
    if roots_along:
        n_last = min(curves[params[-1]].t.size, 500)
        n_other = max(int((BUDGET / n_last) ** (1 / (P - 1))), 3) if P > 1 else 1
        sizes = [n_other] * (P - 1) + [n_last]
    else:
        # every grid point is a member here (no bracketing): a coarser grid does
        sizes = [max(int((BUDGET / 3) ** (1 / P)), 3)] * P if P else []
    axes = []
    for i, m in zip(params, sizes):
        t = curves[i].t
        axes.append(t[np.unique(np.linspace(0, t.size - 1, min(m, t.size)).astype(int))])
    mesh = np.meshgrid(*axes, indexing="ij") if P else []

    def evaluate(tp):
        """(H, V, L0) per cable, each (n, ...) for parameter arrays tp (one per param)."""
        shape = tp[0].shape if tp else (1,)
        H, V, L = np.zeros((n,) + shape), np.zeros((n,) + shape), np.zeros((n,) + shape)
        for i, t in zip(params, tp):
            H[i], V[i], L[i] = curves[i].at(t)
        for i, t in const_t.items():
            H[i], V[i], L[i] = (np.broadcast_to(x, shape) for x in curves[i].at(t))
        if k is not None:
            hk = -(H.sum(axis=0) - H[k])
            with np.errstate(all="ignore"):
                tk = np.where(np.sign(hk) == curves[k].sign, np.log(np.abs(hk)), np.nan)
            H[k], V[k], L[k] = curves[k].at(tk)
            H[k] = np.where(np.isfinite(tk), hk, np.nan)
        if j is not None:
            fj = weight - (V - w.reshape((n,) + (1,) * len(shape)) * L).sum(axis=0)  # row j is 0 here
            H[j], V[j], L[j] = curves[j].at(fj)
        return H, V, L

    if roots_along:
        H, V, L = evaluate(mesh)
        r = (V - w.reshape((n,) + (1,) * P) * L).sum(axis=0) - weight
        pts = []
        for ax in range(P):
            r0 = np.moveaxis(r, ax, -1)
            s0, s1 = r0[..., :-1], r0[..., 1:]
            hit = np.isfinite(s0) & np.isfinite(s1) & (np.sign(s0) != np.sign(s1))
            if not hit.any():
                continue
            tp = [np.moveaxis(mesh[q], ax, -1)[..., :-1][hit] for q in range(P)]

            def resid(t_ax, tp=tp, ax=ax):
                H, V, L = evaluate(tp[:ax] + [t_ax] + tp[ax + 1:])
                return (V - w[:, None] * L).sum(axis=0) - weight

            # the root itself, not the chord's: along a coarse axis the balance is far from linear
            # (near a vertical, members 7 weights off balance ranked best and were polished in vain)
            tp[ax] = _bracketed(resid, tp[ax], np.moveaxis(mesh[ax], ax, -1)[..., 1:][hit], s0[hit], s1[hit],
                                ROOT_TOL * F)
            pts.append(tp)
        if not pts:
            return Candidates(np.empty((0, n)), np.empty((0, n)), np.empty((0, n)))
        tp = [np.concatenate([p[q] for p in pts]) for q in range(P)]
    else:
        tp = [m.ravel() for m in mesh]
    H, V, L = evaluate(tp)
    H, V, L = (x.reshape(n, -1).T for x in (H, V, L))
    with np.errstate(all="ignore"):
        te = np.hypot(H, w * L - V)
        tm = np.maximum(np.hypot(H, V), te)
        keep = np.all(np.isfinite(H) & np.isfinite(V) & np.isfinite(L), axis=1)
        keep &= np.all(te >= 0.9 * np.asarray(tmin), axis=1) & np.all(tm <= 1.1 * np.asarray(tmax), axis=1)
    out = Candidates(H[keep], V[keep], L[keep])
    if not zoom or out.size == 0:
        return out
    spacing = {i: (ax[-1] - ax[0]) / max(ax.size - 1, 1) for i, ax in zip(params, axes) if not vertical[i]}
    return _zoomed(out, spacing, w, np.asarray(tmin, float), np.asarray(tmax, float),
                   lambda r: scan(anchors, target, w, EA, weight, tmin, tmax, vertical, tuple(fixed.items()), F,
                                  zoom=False, ranges=r, reuse=curves), l)


def _bracketed(fun, a, b, fa, fb, ftol: float, steps: int = ROOT_STEPS) -> np.ndarray:
    """Roots of ``fun`` (vectorised; continuous on each bracket [a, b], fa and fb of opposite signs)
    by the Illinois method, to |fun| <= ftol; where an evaluation is not finite, the last finite
    estimate."""
    a, b, fa, fb = (np.array(x, dtype=float) for x in (a, b, fa, fb))
    c = b - fb * (b - a) / (fb - fa)
    done = np.zeros(c.shape, bool)
    for _ in range(steps):
        fc = fun(c)
        lost = ~done & ~np.isfinite(fc)
        c = np.where(lost, b, c)  # b: the last iterate (or end) with a finite value
        done |= lost | (np.abs(fc) <= ftol) | (np.abs(b - a) <= 1e-14 * np.maximum(1.0, np.abs(c)))
        ok = ~done
        if not ok.any():
            break
        flip = ok & (np.sign(fc) != np.sign(fb))
        a, fa = np.where(flip, b, a), np.where(flip, fb, np.where(ok, 0.5 * fa, fa))
        b, fb = np.where(ok, c, b), np.where(ok, fc, fb)
        c = np.where(ok, b - fb * (b - a) / (fb - fa), c)
    return c


def _dependent(nonv: list[int], signs) -> int:
    """The cable whose H the horizontal balance gives: one of the side with fewer cables."""
    sides = np.asarray(signs, dtype=float)
    minority = 1.0 if (sides > 0).sum() <= (sides < 0).sum() else -1.0
    return next((i for i, s in zip(nonv, sides) if s == minority), nonv[0])


def _zoomed(c: Candidates, spacing: dict, w, tmin, tmax, rescan, chords) -> Candidates:
    """The members plus those of finer rescans around, per branch, the member nearest a tension
    bound (end tension within ZOOM_NEAR of its floor, or the largest within ZOOM_NEAR of its cap):
    where the optimum lies on a bound, between two members of a branch so steep that a local solve
    from the nearer one can end elsewhere (a light, very slack cable: its H changes by a few % while
    its length halves). Each rescan tabulates the parameter cables on +-ZOOM_STEPS grid spacings
    around the member (about 100 times finer). With one parameter (a cable on its anchor's vertical),
    also around each change of branch between neighbouring members (a cable's end force through
    zero), up to ZOOM_BRANCHES of them. ``chords``: the cables' chords [m] (the members' Lambdas)."""
    with np.errstate(all="ignore"):
        te = np.hypot(c.H, w * c.L0 - c.V)
        tm = np.maximum(np.hypot(c.H, c.V), te)
        near = np.minimum(np.where(tmin > 0, te / np.where(tmin > 0, tmin, 1.0), np.inf),
                          np.where(np.isfinite(tmax), tmax / tm, np.inf)).min(axis=1)
    branch = np.sign(c.V - w * c.L0)
    parts = [c]
    picked = []
    for key in {tuple(b) for b in branch}:
        rows = np.flatnonzero(np.all(branch == np.array(key), axis=1))
        q = rows[np.argmin(near[rows])]
        if near[q] < ZOOM_NEAR:
            picked.append((near[q], q))
    windows = []
    for _, q in sorted(picked)[:ZOOM_BRANCHES]:
        ranges = {}
        for i, h in spacing.items():
            t = math.log(abs(c.H[q, i])) if c.H[q, i] != 0 else None
            if t is not None and np.isfinite(t):
                ranges[i] = (t - ZOOM_STEPS * h, t + ZOOM_STEPS * h)
        windows.append(ranges)
    if len(spacing) == 1:  # one parameter (a cable on its vertical): the family is a chain of members
        (i, h), = spacing.items()
        with np.errstate(divide="ignore"):
            t = np.log(np.abs(c.H[:, i]))
        order = np.argsort(t, kind="stable")
        change = np.flatnonzero(np.any(branch[order[1:]] != branch[order[:-1]], axis=1))
        # where the branch changes between neighbours (a cable's end force through zero: the
        # vertical cable from hanging to folded) the family is steep; rescanned where the 'max' or
        # 'sum' of the Lambdas between the two could beat the best member's by ZOOM_PROMISE (a bound
        # from each Lambda's smaller end value, as if each were monotone between them; the polish
        # of the best member itself refines a smaller gain)
        lam = c.L0 / chords
        best_max, best_sum = lam.max(axis=1).min(), lam.sum(axis=1).min()
        for k in change:
            lo = np.minimum(lam[order[k]], lam[order[k + 1]])
            a, b = t[order[k]], t[order[k + 1]]
            promise = 1 - ZOOM_PROMISE
            if np.isfinite(a) and np.isfinite(b) and (lo.max() < best_max * promise or lo.sum() < best_sum * promise):
                windows.append({i: (a - 0.5 * h, b + 0.5 * h)})
            if len(windows) >= 2 * ZOOM_BRANCHES:
                break
    for ranges in windows:
        if ranges:
            z = rescan(ranges)
            if z is not None and z.size:
                parts.append(z)
    if len(parts) == 1:
        return c
    return Candidates(*(np.vstack([getattr(p, f) for p in parts]) for f in ("H", "V", "L0")))


def pick(c: Candidates, chords: np.ndarray, w: np.ndarray, score: str, lambda_max: float = np.inf,
         count: int = 3, end_higher: np.ndarray | None = None, weight: float = 1.0, tmin=None,
         tmax=None, per_branch: int = PER_BRANCH) -> list[tuple[tuple[np.ndarray, np.ndarray, np.ndarray], float]]:
    """Starts from the candidates, each with its (approximate) score, best first: the best by
    ``score`` ('sum', 'max' or 'tension' of the aspect ratios, among those within lambda_max) of
    each of ``count`` branches (signs of the cables' vertical end forces), and up to ``per_branch`` - 1
    more of a branch: the best of another part of it (some Lambda differing by more than DISTINCT
    in log from every member picked there: a branch can hold several local optima), and where the
    best breaks a tension bound (``tmin``, ``tmax`` [N]: members are kept within 10 % of them),
    the best that does not (the optimum may sit on the bound, and a local solve from beyond it can
    end elsewhere)."""
    if c is None or c.size == 0:
        return []
    lam = c.L0 / chords
    if score == "tension":  # sum (T_i / M g)^2, T_i at the higher end (``end_higher``)
        eh = np.zeros(chords.size, bool) if end_higher is None else end_higher
        val = (np.hypot(c.H, np.where(eh, w * c.L0 - c.V, c.V)) ** 2).sum(axis=1) / weight**2
    else:
        val = lam.sum(axis=1) if score == "sum" else lam.max(axis=1)
    ok = lam.max(axis=1) <= lambda_max * (1 + 1e-3)
    if not ok.any():
        return []
    inside = np.ones(c.size, bool)
    with np.errstate(all="ignore"):
        te = np.hypot(c.H, w * c.L0 - c.V)
        if tmin is not None:
            inside &= np.all(te >= np.asarray(tmin, dtype=float), axis=1)
        if tmax is not None:
            inside &= np.all(np.maximum(np.hypot(c.H, c.V), te) <= np.asarray(tmax, dtype=float), axis=1)
    idx = np.nonzero(ok)[0]
    idx = idx[np.argsort(val[idx], kind="stable")]
    branch = np.sign(c.V - w * c.L0)
    log_lam = np.log(np.where(lam > 0, lam, np.nan))
    groups: dict[tuple, list[int]] = {}
    picked = []
    for q in idx:
        key = tuple(branch[q])
        if key not in groups:
            if len(groups) == count:
                if all(len(g) >= per_branch for g in groups.values()):
                    break
                continue
            groups[key] = []
        g = groups[key]
        if len(g) >= per_branch:
            continue
        # another part of the branch (a branch can hold several local optima), or its best member
        # within the bounds after one beyond them
        distinct = all(np.nanmax(np.abs(log_lam[q] - log_lam[p])) > DISTINCT for p in g)
        if distinct or (inside[q] and not any(inside[p] for p in g)):
            g.append(q)
            picked.append(q)
    picked.sort(key=lambda q: val[q])
    return [((c.H[q].copy(), c.V[q].copy(), c.L0[q].copy()), float(val[q])) for q in picked]
