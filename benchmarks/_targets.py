"""The benchmark targets: seeded draws kept when the scenario's IK reaches them, and a
nearest-neighbour path through them (the order of the warm-started IK runs)."""
from __future__ import annotations

import time

import numpy as np

from _common import SEED, X_RANGE, Y_RANGE
from cdpm_nlp import InverseSolver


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
