"""The paper's approach as a baseline: the residual of its Eq. 6 (NumPy for populations, CasADi
with its Jacobian), solved by a global random search (differential evolution, three settings) and
by local least squares, on the first benchmark targets."""
from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from _common import SEED
from cdpm_nlp import InverseSolver, lengths_from_trial
from cdpm_nlp.statics import cable as cable_mod
from cdpm_nlp.statics.verify import cable_ends, net_force

# Random-search baselines (scipy differential evolution, no local polish: a pure global search)
# - defaults: SciPy's default settings (the search as a user would run it);
# - tuned: recombination 0.9 and no tolerance stop, 800 generations: it reaches rounding level;
# - equal time: the tuned search halted once it has used the IK's cold time for the same target.
DE_DEFAULTS = dict(strategy="best1bin", popsize=15, maxiter=1000, tol=0.01, atol=0.0, mutation=(0.5, 1.0),
                   recombination=0.7, init="latinhypercube", polish=False, updating="deferred",
                   vectorized=True)
DE_SETTINGS = dict(DE_DEFAULTS, maxiter=800, tol=0.0, recombination=0.9)
RS_CONFIGS = (("random_search_defaults", "random search, SciPy defaults"),
              ("random_search", "random search, tuned"),
              ("random_search_equal_time", "random search, IK's time"))
DE_BOUNDS = "H_i, V_i in DK value +- max(100% of |DK value|, 1e-3 W); L0_i in [0.95, 1.3] * chord_i"
LS_SETTINGS = dict(method="trf", ftol=1e-15, xtol=1e-15, gtol=1e-15, max_nfev=2000)


class Residual:
    """The residual of the paper's Eq. 6 at one target, in scaled unknowns u = [H/F, V/F, L0/L].

    Rows: sum H / F; (sum(V - w L0) - M g) / F; then (anchor_i + end_i - target) / L for each cable
    (x_i, y_i). F = M g + sum w_i l_i [N] (weight carried at the chords), L = max chord l_i [m] (the
    inverse solver's own scales). These 2n + 2 rows state the same as the paper's 3n rows (2
    equilibrium, 2(n-1) compatibility end_i = end_1, n targeting |end_i - target|): every cable end on
    the target. (Rows |.| are not differentiable at a solution, so the component form is used.)
    """

    def __init__(self, robot, target):
        self.robot = robot
        self.n = robot.n
        self.target = np.asarray(target, dtype=float)
        self.chord = np.hypot(*(robot.anchors - self.target).T)
        self.L = float(np.max(self.chord))
        self.F = robot.weight + float(np.sum(robot.weight_per_length * self.chord))
        self.scale_u = np.concatenate([np.full(2 * self.n, self.F), np.full(self.n, self.L)])

    def physical(self, u):
        x = np.asarray(u, dtype=float) * (self.scale_u if np.ndim(u) == 1 else self.scale_u[:, None])
        n = self.n
        return x[:n], x[n:2 * n], x[2 * n:3 * n]

    def scaled(self, H, V, L0):
        return np.concatenate([H, V, L0]) / self.scale_u

    def vec(self, U):
        """Residual rows for a population U of shape (3n, S): shape (2n + 2, S), plain NumPy."""
        r = self.robot
        n = self.n
        H, V, L0 = (U[k * n:(k + 1) * n] * s for k, s in enumerate((self.F, self.F, self.L)))
        w, EA = r.weight_per_length[:, None], r.EA[:, None]
        a, b = -V, w * L0 - V
        Na, Nb = np.hypot(H, a), np.hypot(H, b)
        Q = H * H + a * b + Na * Nb
        Q = np.where(Q > 0, Q, 1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = w * L0 * (Na + Nb) / Q
            big = np.abs(z) >= 1e-2
            zs = np.where(big, z, 1.0)
            z2 = z * z
            ac = np.where(big, np.arcsinh(zs) / zs, 1.0 - z2 / 6.0 + 3.0 * z2**2 / 40.0 - 5.0 * z2**3 / 112.0)
            x = H * L0 / EA + H * L0 * (Na + Nb) / Q * ac
            y = L0 * (w * L0 / 2 - V) / EA + L0 * (a + b) / (Na + Nb)
        ex = (r.anchors[:, 0:1] + x - self.target[0]) / self.L
        ey = (r.anchors[:, 1:2] + y - self.target[1]) / self.L
        pos = np.empty((2 * n, U.shape[1]))
        pos[0::2], pos[1::2] = ex, ey
        eq1 = np.sum(H, axis=0) / self.F
        eq2 = (np.sum(V - w * L0, axis=0) - r.weight) / self.F
        res = np.vstack([eq1, eq2, pos])
        return np.where(np.isfinite(res), res, 1e3)

    def sq_norm_vec(self, U):
        return np.sum(self.vec(U) ** 2, axis=0)

    def errors(self, H, V, L0) -> dict:
        """Independent errors of a candidate: max end error [m] with verify.cable_ends, equilibrium."""
        ends = cable_ends(self.robot, H, V, L0)
        err = float(np.max(np.hypot(*(ends - self.target).T)))
        eq = float(np.hypot(*net_force(self.robot, H, V, L0)))
        return {"max_end_error_m": err if math.isfinite(err) else float("inf"),
                "equilibrium_error_N": eq if math.isfinite(eq) else float("inf"),
                "equilibrium_error_rel": eq / self.F if math.isfinite(eq) else float("inf")}


def casadi_residual(robot, literal: bool = False) -> ca.Function:
    """CasADi Function (u [3n], target [2]) -> (residual, Jacobian w.r.t. u), built from
    cdpm_nlp.statics.cable.end_point: the 2n + 2 scaled rows of Residual, or with ``literal`` the paper's
    3n rows of Eq. (6) as printed (equilibrium 2, end_i - end_1 for i >= 2, |end_i - target|)."""
    n = robot.n
    u = ca.SX.sym("u", 3 * n)
    tgt = ca.SX.sym("target", 2)
    anc = robot.anchors
    w, EA = robot.weight_per_length, robot.EA
    d = [ca.sqrt((anc[i, 0] - tgt[0]) ** 2 + (anc[i, 1] - tgt[1]) ** 2) for i in range(n)]
    L = d[0]
    for di in d[1:]:
        L = ca.fmax(L, di)
    F = robot.weight + sum(float(w[i]) * d[i] for i in range(n))
    H, V, L0 = u[:n] * F, u[n:2 * n] * F, u[2 * n:] * L
    rows = [ca.sum1(H) / F, (ca.sum1(V) - sum(float(w[i]) * L0[i] for i in range(n)) - robot.weight) / F]
    ends = []
    for i in range(n):
        x, y = cable_mod.end_point(H[i], V[i], L0[i], float(w[i]), float(EA[i]))
        ends.append(ca.vertcat(anc[i, 0] + x, anc[i, 1] + y))
    if literal:
        rows += [(ends[i] - ends[0]) / L for i in range(1, n)]
        rows += [ca.norm_2(ends[i] - tgt) / L for i in range(n)]
    else:
        rows += [(ends[i] - tgt) / L for i in range(n)]
    r = ca.vertcat(*rows)
    name = "eq6_literal_residual_jacobian" if literal else "eq6_residual_jacobian"
    return ca.Function(name, [u, tgt], [r, ca.jacobian(r, u)], ["u", "target"], ["r", "J"])


def dk_start(ik: InverseSolver, target):
    """The paper's start: DK solution at L0 = 1.01 chords (public API)."""
    ds = ik.direct
    L0 = lengths_from_trial(ik.robot, target, 1.01)
    d = ds.solve(L0, trial=target)
    return d.arrays()


def bench_baselines(sc, targets: np.ndarray, rj: ca.Function, ik_cold_times: np.ndarray,
                    ik_cold_errs: np.ndarray, de_settings: dict) -> dict:
    from scipy.optimize import differential_evolution, least_squares

    robot = sc.robot
    ik = InverseSolver(robot, sc.inverse)
    rs_rows, ls_rows = {key: [] for key, _ in RS_CONFIGS}, []
    for k, t in enumerate(targets):
        R = Residual(robot, t)
        H0, V0, L00 = dk_start(ik, t)
        u0 = R.scaled(H0, V0, L00)
        # cross-check: NumPy population residual == CasADi residual (same rows) at the start
        r_np = R.vec(u0[:, None])[:, 0]
        r_ca = np.asarray(rj(u0, t)[0]).ravel()
        assert np.max(np.abs(r_np - r_ca)) < 1e-12, "NumPy and CasADi residuals disagree"
        # the bounds of the random search around the DK start
        hw = np.maximum(np.abs(u0[:2 * robot.n]), 1e-3 * robot.weight / R.F)
        lo = np.concatenate([u0[:2 * robot.n] - hw, 0.95 * R.chord / R.L])
        hi = np.concatenate([u0[:2 * robot.n] + hw, 1.3 * R.chord / R.L])
        # (a) global random search (differential evolution) on the squared residual norm, in the
        # three configurations of RS_CONFIGS
        ref = ik.solve(t, required=False)  # untimed: is the scenario's IK solution inside the search box?
        inside = bool(ref.reached and np.all((R.scaled(*ref.raw) >= lo) & (R.scaled(*ref.raw) <= hi)))
        for key, _ in RS_CONFIGS:
            count = [0]

            def objective(U, R=R, count=count):
                count[0] += U.shape[1]
                return R.sq_norm_vec(U)

            kw = dict(de_settings[key])
            a = time.perf_counter()
            if key == "random_search_equal_time":
                budget = float(ik_cold_times[k])
                kw["callback"] = lambda intermediate_result, a=a, budget=budget: time.perf_counter() - a >= budget
            de = differential_evolution(objective, list(zip(lo, hi)), seed=SEED + k, **kw)
            t_rs = time.perf_counter() - a
            H, V, L0 = R.physical(de.x)
            lam = L0 / R.chord
            rs_rows[key].append({"time_s": t_rs, "residual_norm": float(math.sqrt(de.fun)), "nfev": count[0],
                                 "nit": int(de.nit), "max_aspect_ratio": float(np.max(lam)),
                                 "within_lambda_max": bool(np.max(lam) <= sc.inverse.lambda_max * (1 + 1e-9)),
                                 "ik_solution_in_bounds": inside, **R.errors(H, V, L0)})
        # (b) local least squares from the DK start, analytic Jacobian (CasADi)
        a = time.perf_counter()
        ls = least_squares(lambda u: np.asarray(rj(u, t)[0]).ravel(), u0,
                           jac=lambda u: np.asarray(rj(u, t)[1]), **LS_SETTINGS)
        t_ls = time.perf_counter() - a
        H, V, L0 = R.physical(ls.x)
        lam = L0 / R.chord
        ls_rows.append({"time_s": t_ls, "residual_norm": float(np.linalg.norm(ls.fun)), "nfev": int(ls.nfev),
                        "status": int(ls.status), "max_aspect_ratio": float(np.max(lam)),
                        "within_lambda_max": bool(np.max(lam) <= sc.inverse.lambda_max * (1 + 1e-9)),
                        **R.errors(H, V, L0)})

    def summary(rows, settings):
        e = np.array([r["max_end_error_m"] for r in rows])
        return {"median_s": float(np.median([r["time_s"] for r in rows])),
                "median_max_end_error_m": float(np.median(e)), "max_max_end_error_m": float(np.max(e)),
                "median_residual_norm": float(np.median([r["residual_norm"] for r in rows])),
                "median_equilibrium_error_N": float(np.median([r["equilibrium_error_N"] for r in rows])),
                "max_equilibrium_error_N": float(np.max([r["equilibrium_error_N"] for r in rows])),
                "median_nfev": float(np.median([r["nfev"] for r in rows])),
                "n_targets": len(rows), "settings": settings, "per_target": rows}

    n = len(targets)
    out = {}
    for key, _ in RS_CONFIGS:
        de_public = {k: (list(v) if isinstance(v, tuple) else v) for k, v in de_settings[key].items()}
        if key == "random_search_equal_time":
            de_public["halted"] = "by a callback once its time reaches the IK's cold time for the target"
        rs = summary(rs_rows[key], {"method": "scipy.optimize.differential_evolution", **de_public,
                                    "population": de_public["popsize"] * 3 * robot.n,
                                    "seed": f"{SEED} + target index", "bounds": DE_BOUNDS,
                                    "objective": "squared norm of the scaled Eq. 6 residual"})
        rs["n_within_lambda_max"] = int(sum(r["within_lambda_max"] for r in rs_rows[key]))
        rs["n_ik_solution_in_bounds"] = int(sum(r["ik_solution_in_bounds"] for r in rs_rows[key]))
        out[key] = rs
    lsq = summary(ls_rows, {"method": "scipy.optimize.least_squares", **LS_SETTINGS,
                            "start": "DK solution at L0 = 1.01 chords", "jacobian": "analytic (CasADi)",
                            "bounds": "none"})
    lsq["n_within_lambda_max"] = int(sum(r["within_lambda_max"] for r in ls_rows))
    ik_err = np.maximum(ik_cold_errs[:n], 0.0)
    ik_ref = {"objective": "sum", "start": "cold (DK)", "median_s": float(np.median(ik_cold_times[:n])),
              "median_max_end_error_m": float(np.nanmedian(ik_err)), "max_max_end_error_m": float(np.nanmax(ik_err))}
    return {"targets": f"the first {n} of the benchmark targets (draw order)", "n_targets": n,
            "residual_units": "dimensionless: force rows / (M g + sum w_i l_i), position rows / max chord l_i",
            **out, "least_squares": lsq, "ik_same_targets": ik_ref}
