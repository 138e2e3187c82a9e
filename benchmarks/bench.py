#!/usr/bin/env python
"""Benchmarks of cdpm_nlp: IK and DK latency, workspace sweeps, the paper's approach as baseline,
and a lower bound (one evaluation of the residual of the paper's Eq. 6 and its Jacobian).

    python benchmarks/bench.py            # full run (a few minutes on 2 cores)
    python benchmarks/bench.py --quick    # ~30 s smoke run (fewer targets, 11x11 sweep)
    python benchmarks/bench.py --out PATH # JSON destination (default results/benchmarks.json)

Everything is measured in one process run on one machine with time.perf_counter, through the public
API only (InverseSolver.solve, DirectSolver.solve, workspace.sweep, verify.cable_ends,
cable.end_point). Prints a table and writes the JSON atomically (temp file + os.replace).
"""
from __future__ import annotations

import argparse
import gc
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))  # use this checkout even when the package is not installed

import cdpm_nlp  # noqa: E402
from cdpm_nlp import DirectSolver, InverseSolver, WorkspaceGrid, lengths_from_trial, load_scenario  # noqa: E402
from cdpm_nlp import cable as cable_mod  # noqa: E402
from cdpm_nlp.io import write_json  # noqa: E402
from cdpm_nlp.verify import cable_ends, net_force  # noqa: E402
from cdpm_nlp.workspace import sweep  # noqa: E402

SEED = 12345
X_RANGE = (0.1, 1.9)
Y_RANGE = (-2.1, -0.3)
STUDIES = ("csa", "csb")
OBJECTIVES = ("sum", "max")
ERR_FLOOR_M = 1e-16  # floor on an end error when taking ratios (IK errors can round to exactly 0)
IK_PASSES = 3  # passes over the IK and DK targets (samples pooled)
TRAJ_CENTRE, TRAJ_RADIUS = (1.0, -1.2), 0.3  # the smooth path of bench_trajectory [m]

# Goals of the issue
GOAL_WARM_MS = 1.0
GOAL_COLD_MS = 5.0
GOAL_DK_MS = 0.5
GOAL_SWEEP_S = 3.0
GOAL_SWEEP_PPS = 1681 / 3.0  # 41x41 points in 3 s
GOAL_SPEEDUP = 100.0
GOAL_ERR_RATIO = 1e6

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


# ---------------------------------------------------------------------------------------- helpers
def stats_ms(times_s) -> dict:
    t = np.asarray(times_s, dtype=float) * 1e3
    if t.size == 0:
        return {"median_ms": None, "p90_ms": None, "n": 0}
    return {"median_ms": float(np.median(t)), "p90_ms": float(np.percentile(t, 90)), "n": int(t.size)}


class Timer:
    """Timed region with the garbage collector off (collected before), to cut GC pauses from samples."""

    def __enter__(self):
        gc.collect()
        gc.disable()
        return self

    def __exit__(self, *exc):
        gc.enable()
        return False


def machine_info(quick: bool) -> dict:
    import scipy

    def git(*args):
        try:
            return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10).stdout.strip()
        except Exception:  # noqa: BLE001
            return ""

    return {
        "cpu_count": os.cpu_count(),
        "cpu_model": _cpu_model(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "cdpm_nlp": cdpm_nlp.__version__,
        "git_commit": git("rev-parse", "--short", "HEAD"),
        # uncommitted changes to tracked files other than the generated results/
        "git_dirty": bool(git("status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)results")),
        "loadavg_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "mode": "quick" if quick else "full",
        "timer": "time.perf_counter",
    }


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def noise_probe(sc, reps: int = 40) -> float:
    """Median time [ms] of one DK solve at a fixed point, taken at start and end to flag CPU contention."""
    ds = DirectSolver(sc.robot)
    t = (0.7, -1.3)
    L0 = lengths_from_trial(sc.robot, t, 1.01)
    ds.solve(L0, trial=t)
    times = []
    with Timer():
        for _ in range(reps):
            a = time.perf_counter()
            ds.solve(L0, trial=t)
            times.append(time.perf_counter() - a)
    return float(np.median(times)) * 1e3


class CpuMeter:
    """CPU used on the whole machine vs by this process and its children over a region, from
    /proc/stat and getrusage: 'other_cores' > 0 means other processes competed for the CPUs."""

    def __init__(self):
        self.t0, self.sys0, self.own0 = time.perf_counter(), self._system(), self._own()

    @staticmethod
    def _system():
        try:
            f = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
        except (OSError, ValueError):
            return None
        hz = os.sysconf("SC_CLK_TCK")
        busy = f[0] + f[1] + f[2] + f[5] + f[6]  # user nice system irq softirq
        steal = f[7] if len(f) > 7 else 0
        return busy / hz, steal / hz

    @staticmethod
    def _own():
        import resource

        a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime

    def read(self) -> dict:
        wall = time.perf_counter() - self.t0
        own = self._own() - self.own0
        s1 = self._system()
        if s1 is None or self.sys0 is None or wall <= 0:
            return {"wall_s": wall, "own_cores": own / wall if wall > 0 else None}
        busy = s1[0] - self.sys0[0]
        return {"wall_s": wall, "own_cores": own / wall, "other_cores": max(0.0, (busy - own) / wall),
                "steal_cores": (s1[1] - self.sys0[1]) / wall}


def peak_rss_mb() -> dict:
    """Peak resident memory [MB] of this process and of its largest child (sweep workers)."""
    import resource

    kb = 1024.0 if sys.platform != "darwin" else 1024.0 ** 2  # ru_maxrss: kB on Linux, bytes on macOS
    return {"self": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / kb,
            "largest_child": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / kb}


def say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------- targets
def select_targets(sc, count: int) -> dict:
    """Seeded uniform draws in the box, kept when the scenario's own IK (default settings) reaches them."""
    rng = np.random.default_rng(SEED)
    ik = InverseSolver(sc.robot, sc.inverse)
    kept, drawn = [], 0
    t0 = time.perf_counter()
    while len(kept) < count:
        t = (float(rng.uniform(*X_RANGE)), float(rng.uniform(*Y_RANGE)))
        drawn += 1
        if ik.solve(t).reached:
            kept.append(t)
        if drawn > 50 * count:
            raise RuntimeError(f"{sc.name}: only {len(kept)} of {drawn} drawn targets reached")
    return {"points": np.array(kept), "drawn": drawn, "select_s": time.perf_counter() - t0}


def nearest_neighbour_path(points: np.ndarray) -> np.ndarray:
    """Greedy nearest-neighbour order, from the point nearest the box's top-left corner."""
    n = len(points)
    left = np.ones(n, bool)
    cur = int(np.argmin(np.hypot(points[:, 0] - X_RANGE[0], points[:, 1] - Y_RANGE[1])))
    order = [cur]
    left[cur] = False
    for _ in range(n - 1):
        d = np.hypot(*(points - points[cur]).T)
        d[~left] = np.inf
        cur = int(np.argmin(d))
        order.append(cur)
        left[cur] = False
    return np.array(order)


# ---------------------------------------------------------------------------------------- IK and DK
def bench_ik(sc, targets: np.ndarray, path: np.ndarray, n_warmup: int, passes: int) -> tuple[dict, dict]:
    """Cold and warm IK latency; each is measured in ``passes`` passes over the targets (the same
    solves each time), and the statistics pool every pass's samples (the machine's speed drifts
    over seconds; per-pass medians are recorded too)."""
    ik = InverseSolver(sc.robot, sc.inverse)
    for obj in OBJECTIVES:  # untimed warm-up (first calls, caches)
        for t in targets[:n_warmup]:
            ik.solve(t, objective=obj, required=False)
    out, extra = {}, {}
    for obj in OBJECTIVES:
        # cold: DK warm start at lambda0, every target in draw order
        times, per_pass = [], []
        for k in range(passes):
            reached, iters, errs, tk = 0, [], [], []
            with Timer():
                for t in targets:
                    a = time.perf_counter()
                    r = ik.solve(t, objective=obj, required=False)
                    tk.append(time.perf_counter() - a)
                    reached += r.reached
                    iters.append(r.iterations)
                    errs.append(r.verification.max_position_error if r.reached else np.nan)
            if k == 0:
                extra[(obj, "cold_times")] = np.array(tk)
                extra[(obj, "cold_err")] = np.array(errs)
            times += tk
            per_pass.append(float(np.median(tk)) * 1e3)
        cold = {**stats_ms(times), "passes": passes, "pass_medians_ms": per_pass, "reached": reached,
                "failed": len(targets) - reached, "median_iterations": float(np.median(iters))}
        # warm: previous target's result along the path (the first path target primes the chain)
        warmd = warm_chain(ik, targets[path], obj, passes)
        out[obj] = {"cold": cold, "warm": warmd}
    return out, extra


def warm_chain(ik: InverseSolver, points: np.ndarray, obj: str, passes: int) -> dict:
    """Latency of IK solves along ``points``, each warm-started from the previous result (its
    ``warm``: the Newton fast path, IPOPT as fallback), in ``passes`` passes pooled."""
    times, per_pass = [], []
    for _ in range(passes):
        prev = ik.solve(points[0], objective=obj, required=False)
        reached, iters, fallback, newton, tk = 0, [], 0, 0, []
        with Timer():
            for t in points[1:]:
                warm = prev.warm if prev.reached else None
                fallback += warm is None
                a = time.perf_counter()
                r = ik.solve(t, objective=obj, required=False, warm=warm)
                tk.append(time.perf_counter() - a)
                reached += r.reached
                newton += r.method == "newton"
                iters.append(r.iterations)
                prev = r
        times += tk
        per_pass.append(float(np.median(tk)) * 1e3)
    return {**stats_ms(times), "passes": passes, "pass_medians_ms": per_pass, "reached": reached,
            "failed": len(points) - 1 - reached, "median_iterations": float(np.median(iters)),
            "no_warm_start": fallback, "newton_fast_path": newton}


def bench_trajectory(sc, passes: int, step_m: float = 1e-3) -> dict:
    """Warm IK along a smooth path, as in online use: a circle of radius 0.3 m around (1.0, -1.2)
    sampled every ``step_m``, each solve warm-started from the previous one."""
    ik = InverseSolver(sc.robot, sc.inverse)
    k = int(round(2 * math.pi * TRAJ_RADIUS / step_m))
    th = np.linspace(0.0, 2 * math.pi, k + 1)
    pts = np.column_stack([TRAJ_CENTRE[0] + TRAJ_RADIUS * np.cos(th), TRAJ_CENTRE[1] + TRAJ_RADIUS * np.sin(th)])
    out = {"centre": TRAJ_CENTRE, "radius_m": TRAJ_RADIUS, "step_m": step_m, "points": len(pts)}
    for obj in OBJECTIVES:
        out[obj] = warm_chain(ik, pts, obj, passes)
    return out


def bench_dk(sc, targets: np.ndarray, passes: int) -> dict:
    ds = DirectSolver(sc.robot)
    L0s = [lengths_from_trial(sc.robot, t, 1.01) for t in targets]
    for L0, t in list(zip(L0s, targets))[:5]:
        ds.solve(L0, trial=t)
    times, per_pass = [], []
    for _ in range(passes):
        solved, iters, tk = 0, [], []
        with Timer():
            for L0, t in zip(L0s, targets):
                a = time.perf_counter()
                d = ds.solve(L0, trial=t)
                tk.append(time.perf_counter() - a)
                solved += d.solved
                iters.append(d.iterations)
        times += tk
        per_pass.append(float(np.median(tk)) * 1e3)
    return {**stats_ms(times), "passes": passes, "pass_medians_ms": per_pass, "solved": solved,
            "failed": len(targets) - solved, "median_iterations": float(np.median(iters)), "lambda0": 1.01}


def bench_sweep(sc, grid: WorkspaceGrid, jobs_list=(1, 2)) -> dict:
    out = {}
    for jobs in jobs_list:
        gc.collect()
        meter = CpuMeter()
        res = sweep(sc, grid, jobs=jobs)
        cpu = meter.read()
        out[f"jobs{jobs}"] = {"wall_s": res.wall_time, "points_per_s": res.points / res.wall_time,
                              "points": res.points, "counts": res.counts,
                              "boundary_s": res.boundary_time, "boundary_points": len(res.boundary),
                              "cpu": cpu}
    return out


# ---------------------------------------------------------------------------------------- Eq. 6 residual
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
    cdpm_nlp.cable.end_point: the 2n + 2 scaled rows of Residual, or with ``literal`` the paper's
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


def _eval_times(f: ca.Function, u: np.ndarray, t: np.ndarray, calls: int, batch: int = 1000) -> tuple[float, float]:
    """Time [s] of one call of f(u, t) from Python, and per evaluation inside one f.map(batch) call."""
    for _ in range(200):
        f(u, t)
    with Timer():
        a = time.perf_counter()
        for _ in range(calls):
            f(u, t)
        dt = (time.perf_counter() - a) / calls
    fmap = f.map(batch, "serial")
    U, T = np.tile(u[:, None], (1, batch)), np.tile(t[:, None], (1, batch))
    fmap(U, T)
    with Timer():
        per = []
        for _ in range(max(3, calls // batch)):
            a = time.perf_counter()
            fmap(U, T)
            per.append((time.perf_counter() - a) / batch)
    return dt, float(np.median(per))


def bench_lower_bound(sc, rj: ca.Function, targets: np.ndarray, calls: int) -> dict:
    ik = InverseSolver(sc.robot, sc.inverse)
    t = np.asarray(targets[0], dtype=float)
    R = Residual(sc.robot, t)
    u = R.scaled(*dk_start(ik, t))
    dt, dc = _eval_times(rj, u, t, calls)
    lt, lc = _eval_times(casadi_residual(sc.robot, literal=True), u, t, calls)
    n = sc.robot.n
    return {"residual_jacobian_us": dt * 1e6, "calls": calls, "residual_jacobian_in_c_us": dc * 1e6,
            "in_c_batch": 1000, "in_c_reps": max(3, calls // 1000), "rows": 2 * n + 2, "unknowns": 3 * n,
            "literal_3n": {"rows": 3 * n, "residual_jacobian_us": lt * 1e6, "residual_jacobian_in_c_us": lc * 1e6},
            "note": "residual_jacobian_us: one call of ca.Function(u, target) -> (r, dr/du) (SX, from Python, "
                    "NumPy in/out); residual_jacobian_in_c_us: the same per evaluation inside one "
                    "Function.map(1000) call (no Python overhead). The 2n + 2 smooth rows are the ones the "
                    "baselines solve; literal_3n: the paper's 3n rows as printed (|end_i - target| rows are "
                    "not differentiable at a solution; timed at the DK start)"}


# ---------------------------------------------------------------------------------------- report
def fmt(v, spec=".3g"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def table(headers, rows) -> str:
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    line = lambda r: "  ".join(c.rjust(w) if k else c.ljust(w) for k, (c, w) in enumerate(zip(r, widths)))  # noqa: E731
    sep = "  ".join("-" * w for w in widths)
    return "\n".join([line(cells[0]), sep] + [line(r) for r in cells[1:]])


def goals(res: dict, sweep_key: str, full_grid: bool) -> list[dict]:
    out = []

    def add(name, value, goal, met):
        out.append({"name": name, "value": value, "goal": goal, "met": met})

    for st in STUDIES:
        for obj in OBJECTIVES:
            v = res["ik"][st][obj]["warm"]["median_ms"]
            add(f"IK warm median {st.upper()} {obj} [ms]", v, f"<= {GOAL_WARM_MS:g}", v <= GOAL_WARM_MS)
    for st in STUDIES:
        for obj in OBJECTIVES:
            v = res["ik"][st][obj]["cold"]["median_ms"]
            add(f"IK cold median {st.upper()} {obj} [ms]", v, f"<= {GOAL_COLD_MS:g}", v <= GOAL_COLD_MS)
    for st in STUDIES:
        v = res["dk"][st]["median_ms"]
        add(f"DK median {st.upper()} [ms]", v, f"<= {GOAL_DK_MS:g}", v <= GOAL_DK_MS)
    sw = res["sweep"][sweep_key]["jobs2"]
    if full_grid:
        add("CSA 41x41 sweep wall, jobs 2 [s]", sw["wall_s"], f"<= {GOAL_SWEEP_S:g}", sw["wall_s"] <= GOAL_SWEEP_S)
    else:
        add("CSA 41x41 sweep wall, jobs 2 [s]", None, f"<= {GOAL_SWEEP_S:g} (not run in --quick)", None)
    add(f"CSA {sweep_key[4:]} sweep rate, jobs 2 [points/s]", sw["points_per_s"], f">= {GOAL_SWEEP_PPS:.0f}",
        sw["points_per_s"] >= GOAL_SWEEP_PPS)
    for st in STUDIES:
        b = res["baseline"][st]
        for key, label in (("random_search_defaults", "SciPy defaults"), ("random_search", "tuned")):
            sp = b[key]["median_s"] / b["ik_same_targets"]["median_s"]
            add(f"Speed-up IK cold vs random search ({label}) {st.upper()} [x]", sp, f">= {GOAL_SPEEDUP:g}",
                sp >= GOAL_SPEEDUP)
    for st in STUDIES:
        b = res["baseline"][st]
        ik_err = max(b["ik_same_targets"]["median_max_end_error_m"], ERR_FLOOR_M)
        ratio = b["random_search_defaults"]["median_max_end_error_m"] / ik_err
        add(f"End-error ratio random search (SciPy defaults) / IK {st.upper()} [x]", ratio,
            f">= {GOAL_ERR_RATIO:g}", ratio >= GOAL_ERR_RATIO)
        # context, not goals: the tuned search reaches rounding level too (a ratio near 1 is all
        # there is to find), and the search given only the IK's time
        for key, label in (("random_search", "tuned"), ("random_search_equal_time", "at the IK's time")):
            ratio = b[key]["median_max_end_error_m"] / ik_err
            add(f"End-error ratio random search ({label}) / IK {st.upper()} [x]", ratio, "context", None)
    return out


def report(res: dict, sweep_key: str) -> str:
    m = res["machine"]
    s = [f"cdpm_nlp benchmarks ({m['mode']} run)  commit {m['git_commit']}{' (dirty)' if m['git_dirty'] else ''}",
         f"machine: {m['cpu_count']} CPUs ({m['cpu_model']}), {m['platform']}",
         f"python {m['python']}, casadi {m['casadi']}, numpy {m['numpy']}, scipy {m['scipy']}; "
         f"load average start {fmt(m['loadavg_start'][0], '.2f')}, end {fmt(m['loadavg_end'][0], '.2f')}; "
         f"total {m['total_s']:.0f} s; peak memory (RSS) {fmt(m['peak_rss_mb']['self'], '.0f')} MB, "
         f"largest worker {fmt(m['peak_rss_mb']['largest_child'], '.0f')} MB",
         f"noise probe (median DK solve, CSA (0.7, -1.3)): start {m['probe_dk_ms_start']:.3f} ms, "
         f"end {m['probe_dk_ms_end']:.3f} ms; CPU over the run: this benchmark {fmt(m['cpu'].get('own_cores'), '.2f')} "
         f"cores, other processes {fmt(m['cpu'].get('other_cores'), '.2f')} cores (of {m['cpu_count']})"]
    s.append("other processes' CPU use during each part [cores]: " + ", ".join(
        f"{k} {fmt(v.get('other_cores'), '.2f')}" for k, v in res["cpu_load"].items()))
    s.append("")
    ts = res["target_sets"]
    s.append("Targets: seeded (default_rng(%d)) uniform x in [%g, %g], y in [%g, %g], kept when reached "
             "(scenario IK defaults)" % (SEED, *X_RANGE, *Y_RANGE))
    s.append("  " + "; ".join(f"{k.upper()}: {v['n']} kept of {v['drawn']} drawn, NN path {v['path_length_m']:.2f} m "
                              f"(mean step {v['mean_step_m']:.3f} m)" for k, v in ts.items()))
    s += ["", "IK latency per target (InverseSolver.solve, required=False; warm = previous path target's result.warm: Newton fast path, IPOPT fallback)"]
    rows = []
    for st in STUDIES:
        for obj in OBJECTIVES:
            for mode in ("cold", "warm"):
                d = res["ik"][st][obj][mode]
                rows.append([st.upper(), obj, mode, d["n"], d["reached"], d["failed"], fmt(d["median_ms"], ".2f"),
                             fmt(d["p90_ms"], ".2f"), "/".join(fmt(v, ".2f") for v in d["pass_medians_ms"]),
                             fmt(d["median_iterations"], ".0f")])
    s.append(table(["case", "obj", "start", "n (all passes)", "reached", "failed", "median ms", "p90 ms",
                    "pass medians ms", "med iters"], rows))
    s.append("  reached/failed: in the last pass")
    tr = res["trajectory"][STUDIES[0]]
    s += ["", f"IK along a smooth path (circle r = {tr['radius_m']} m around {tuple(tr['centre'])}, "
              f"{tr['step_m'] * 1e3:g} mm steps, {tr['points']} points; warm = previous point's result)"]
    rows = []
    for st in STUDIES:
        for obj in OBJECTIVES:
            d = res["trajectory"][st][obj]
            rows.append([st.upper(), obj, d["n"], d["reached"], d["failed"], d["newton_fast_path"],
                         fmt(d["median_ms"], ".3f"), fmt(d["p90_ms"], ".3f"),
                         "/".join(fmt(v, ".3f") for v in d["pass_medians_ms"]), fmt(d["median_iterations"], ".0f")])
    s.append(table(["case", "obj", "n (all passes)", "reached", "failed", "newton", "median ms", "p90 ms",
                    "pass medians ms", "med iters"], rows))
    s += ["", "DK latency per solve (DirectSolver.solve, L0 = 1.01 * chords, trial = target)"]
    rows = [[st.upper(), d["n"], d["solved"], fmt(d["median_ms"], ".3f"), fmt(d["p90_ms"], ".3f"),
             "/".join(fmt(v, ".3f") for v in d["pass_medians_ms"]), fmt(d["median_iterations"], ".0f")]
            for st, d in res["dk"].items()]
    s.append(table(["case", "n (all passes)", "solved", "median ms", "p90 ms", "pass medians ms", "med iters"], rows))
    s += ["", f"Workspace sweep CSA {sweep_key[4:]} (workspace.sweep, incl. boundary refinement)"]
    rows = []
    for jk, d in res["sweep"][sweep_key].items():
        c = d["counts"]
        rows.append([jk, d["points"], fmt(d["wall_s"], ".2f"), fmt(d["boundary_s"], ".2f"),
                     fmt(d["points_per_s"], ".0f"), c["reached"], c["unreachable"], c["failed"],
                     fmt(d["cpu"].get("own_cores"), ".2f"), fmt(d["cpu"].get("other_cores"), ".2f")])
    s.append(table(["jobs", "points", "wall s", "boundary s", "points/s", "reached", "unreach", "failed",
                    "own cores", "other cores"], rows))
    b0 = res["baseline"][STUDIES[0]]
    dd, dt = b0["random_search_defaults"]["settings"], b0["random_search"]["settings"]
    s += ["", f"Paper's approach (Eq. 6 residual, 2n+2 scaled rows) on {b0['targets']}",
          f"  random search = differential_evolution({dd['strategy']}, popsize {dd['popsize']}, vectorized, "
          f"polish off), bounds: {DE_BOUNDS}",
          f"    SciPy defaults: recombination {dd['recombination']}, tol {dd['tol']}, maxiter {dd['maxiter']}; "
          f"tuned: recombination {dt['recombination']}, tol {dt['tol']}, maxiter {dt['maxiter']}; "
          "IK's time: tuned, halted by a callback at the IK's cold time for the target",
          "  least squares = least_squares(trf, ftol=xtol=gtol=1e-15, analytic Jacobian) from the DK start "
          "('lm' needs rows >= unknowns, but 2n+2 < 3n for n >= 3)"]
    rows = []
    methods = (*RS_CONFIGS, ("least_squares", "least squares"))
    for st in STUDIES:
        b = res["baseline"][st]
        for key, label in methods:
            d = b[key]
            rows.append([st.upper(), label, d["n_targets"], fmt(d["median_s"] * 1e3, ".2f"),
                         fmt(d["median_max_end_error_m"], ".2e"), fmt(d["max_max_end_error_m"], ".2e"),
                         fmt(d["median_equilibrium_error_N"], ".1e"), fmt(d["median_residual_norm"], ".1e"),
                         fmt(d["median_nfev"], ".0f")])
        d = b["ik_same_targets"]
        rows.append([st.upper(), "IK cold (sum)", b["n_targets"], fmt(d["median_s"] * 1e3, ".2f"),
                     fmt(d["median_max_end_error_m"], ".2e"), fmt(d["max_max_end_error_m"], ".2e"), "-", "-", "-"])
    s.append(table(["case", "method", "targets", "median ms", "med max end err m", "max max end err m",
                    "med eq err N", "med |res|", "med nfev"], rows))
    for key, label in methods:
        s.append(f"  {label} solutions with every Lambda_i <= Lambda_max: " + ", ".join(
            f"{st.upper()} {res['baseline'][st][key]['n_within_lambda_max']}/{res['baseline'][st]['n_targets']}"
            for st in STUDIES))
    s.append("  (Eq. 6 has an (n-2)-dimensional family of exact solutions and no sag bound or objective: the baselines "
             "land on some member of it,")
    s.append("   not on the sag-optimal one; the IK's own solution lies inside the random-search box for " + ", ".join(
        f"{st.upper()} {res['baseline'][st]['random_search']['n_ik_solution_in_bounds']}/{res['baseline'][st]['n_targets']}"
        for st in STUDIES) + " targets)")
    s.append("  nfev = residual evaluations (population members for the random search; function calls for least squares)")
    s += ["", "Lower bound: one evaluation of the Eq. 6 residual + Jacobian (CasADi SX Function of cable.end_point)"]
    rows = []
    for st in STUDIES:
        lb = res["lower_bound"][st]
        for key, kk, label in (("residual_jacobian_us", "ik_solve_equivalents", "Python call"),
                               ("residual_jacobian_in_c_us", "ik_solve_equivalents_in_c", "in C (map)")):
            k = lb[kk]
            rows.append([st.upper(), f"{lb['rows']}x{lb['unknowns']}", label, fmt(lb[key], ".3g"),
                         fmt(k["sum"]["cold"], ".0f"), fmt(k["sum"]["warm"], ".0f"),
                         fmt(k["max"]["cold"], ".0f"), fmt(k["max"]["warm"], ".0f")])
        k3 = lb["literal_3n"]
        rows.append([st.upper(), f"{k3['rows']}x{lb['unknowns']}", "Python call, paper's 3n rows",
                     fmt(k3["residual_jacobian_us"], ".3g"), "", "", "", ""])
        rows.append([st.upper(), f"{k3['rows']}x{lb['unknowns']}", "in C (map), paper's 3n rows",
                     fmt(k3["residual_jacobian_in_c_us"], ".3g"), "", "", "", ""])
    s.append(table(["case", "J size", "how", "us/eval", "K sum cold", "K sum warm", "K max cold", "K max warm"], rows))
    s.append("  K = IK median / (residual+Jacobian time): one IK solve costs K such evaluations")
    s += ["", "Goals of the issue"]
    rows = [[g["name"], fmt(g["value"], ".4g"), g["goal"],
             ("info" if g["goal"] == "context" else "n/a") if g["met"] is None else ("PASS" if g["met"] else "MISS")]
            for g in res["targets"]]
    s.append(table(["goal", "value", "target", "result"], rows))
    return "\n".join(s)


# ---------------------------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="~30 s smoke run: 20 targets, 3 baseline targets, 11x11 sweep")
    ap.add_argument("--out", default=str(ROOT / "results" / "benchmarks.json"), help="JSON output path")
    args = ap.parse_args(argv)
    quick = args.quick
    n_targets = 20 if quick else 200
    n_base = 3 if quick else 20
    lb_calls = 2000 if quick else 10000
    de_settings = {"random_search_defaults": dict(DE_DEFAULTS), "random_search": dict(DE_SETTINGS),
                   "random_search_equal_time": dict(DE_SETTINGS)}
    if quick:
        de_settings = {k: dict(v, maxiter=300) for k, v in de_settings.items()}
    t_start = time.perf_counter()
    res: dict = {"machine": machine_info(quick), "target_sets": {}, "ik": {}, "trajectory": {}, "dk": {}, "sweep": {},
                 "baseline": {}, "lower_bound": {}, "cpu_load": {}}
    scen = {st: load_scenario(ROOT / "scenarios" / f"{st}.yaml") for st in STUDIES}
    meter = CpuMeter()
    res["machine"]["probe_dk_ms_start"] = noise_probe(scen["csa"])
    extras = {}
    for st, sc in scen.items():
        say(f"[{st}] selecting {n_targets} reachable targets ...")
        sel = select_targets(sc, n_targets)
        pts = sel["points"]
        path = nearest_neighbour_path(pts)
        steps = np.hypot(*np.diff(pts[path], axis=0).T)
        res["target_sets"][st] = {"seed": SEED, "x_range": X_RANGE, "y_range": Y_RANGE, "n": len(pts),
                                  "drawn": sel["drawn"], "select_s": sel["select_s"],
                                  "path_length_m": float(steps.sum()), "mean_step_m": float(steps.mean()),
                                  "max_step_m": float(steps.max()), "points": pts.tolist(), "path_order": path.tolist()}
        say(f"[{st}] IK latency ...")
        m = CpuMeter()
        res["ik"][st], extras[st] = bench_ik(sc, pts, path, n_warmup=3 if quick else 5,
                                              passes=1 if quick else IK_PASSES)
        res["cpu_load"][f"{st}_ik"] = m.read()
        say(f"[{st}] IK along a smooth path ...")
        res["trajectory"][st] = bench_trajectory(sc, passes=1 if quick else IK_PASSES,
                                                 step_m=1e-2 if quick else 1e-3)
        say(f"[{st}] DK latency ...")
        m = CpuMeter()
        res["dk"][st] = bench_dk(sc, pts, passes=1 if quick else IK_PASSES)
        res["cpu_load"][f"{st}_dk"] = m.read()
    # workspace sweep
    sc = scen["csa"]
    grid = sc.workspace if not quick else WorkspaceGrid(sc.workspace.x0, sc.workspace.x1, 11,
                                                        sc.workspace.y0, sc.workspace.y1, 11)
    sweep_key = f"csa_{grid.nx}x{grid.ny}"
    say(f"[csa] workspace sweep {grid.nx}x{grid.ny}, jobs 1 and 2 ...")
    res["sweep"][sweep_key] = bench_sweep(sc, grid)
    # baselines and lower bound
    for st, sc in scen.items():
        rj = casadi_residual(sc.robot)
        pts = np.array(res["target_sets"][st]["points"])
        say(f"[{st}] paper's approach on {n_base} targets (random search, least squares) ...")
        m = CpuMeter()
        res["baseline"][st] = bench_baselines(sc, pts[:n_base], rj, extras[st][("sum", "cold_times")],
                                              extras[st][("sum", "cold_err")], de_settings)
        res["cpu_load"][f"{st}_baseline"] = m.read()
        say(f"[{st}] lower bound (residual + Jacobian, {lb_calls} calls) ...")
        lb = bench_lower_bound(sc, rj, pts, lb_calls)
        t_us = lb["residual_jacobian_us"]
        lb["ik_solve_equivalents"] = {obj: {mode: res["ik"][st][obj][mode]["median_ms"] * 1e3 / t_us
                                            for mode in ("cold", "warm")} for obj in OBJECTIVES}
        lb["ik_solve_equivalents_in_c"] = {
            obj: {mode: res["ik"][st][obj][mode]["median_ms"] * 1e3 / lb["residual_jacobian_in_c_us"]
                  for mode in ("cold", "warm")} for obj in OBJECTIVES}
        res["lower_bound"][st] = lb
    res["targets"] = goals(res, sweep_key, full_grid=(grid.nx, grid.ny) == (41, 41))
    res["machine"]["loadavg_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    res["machine"]["probe_dk_ms_end"] = noise_probe(scen["csa"])
    res["machine"]["total_s"] = time.perf_counter() - t_start
    res["machine"]["cpu"] = meter.read()
    res["machine"]["peak_rss_mb"] = peak_rss_mb()
    print(report(res, sweep_key))
    out = Path(args.out)
    write_json(out, res)
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
