"""IK latency: cold (DK start) and warm (previous result) over the targets, and warm along a
smooth path (online use)."""
from __future__ import annotations

import math
import time

import numpy as np

from _common import OBJECTIVES, TRAJ_CENTRE, TRAJ_RADIUS, Timer, stats_ms
from cdpm_nlp import InverseSolver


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
