"""DK latency over the targets (L0 = 1.01 chords, trial = target)."""
from __future__ import annotations

import time

import numpy as np

from _common import Timer, stats_ms
from cdpm_nlp import DirectSolver, lengths_from_trial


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
