"""Paths for winch control: samples per second of ``path_solve.solve_path`` on one core, on a
10 s path at 100 Hz (about 1,000 samples): a circle of radius 0.3 m around (1.0, -1.2) on CSB at
0.19 m/s, as ``cdpm-nlp path`` solves it (each sample warm-started from the previous one, exact
rates, branch check, straight-cable comparison), and without the straight-cable comparison
(``--no-sag-cost``), the same with local solves only (``inverse.global_search: never``: no rival
branches scanned, the path follows its branch; like for like with releases before the one-off
optimum was held along paths), and by the Python chain alone (``CDPM_NLP_TRACK=0``: without the exported C
step in the loop, ``ctrack``). The first pass loads (on a fresh cache: builds) the C step's
library. For context, the IK alone along the same samples, and with the global scan of the
solution family switched off (``inverse.global_search: never``). Also the time to write
the report files (CSV, JSON, five figures, report.md)."""
from __future__ import annotations

import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from _common import Timer
from cdpm_nlp import InverseSolver
from cdpm_nlp.paths.follow import solve_path
from cdpm_nlp.model.paths import PathSpec, sample_path
from cdpm_nlp.inverse.rates import length_rates

PATH = dict(centre=(1.0, -1.2), radius=0.3, speed=0.19, acceleration=2.0, rate_hz=100.0)


def bench_paths(sc, passes: int, context: bool = True) -> dict:
    """The measurements above, ``passes`` passes each; ``context``: also the IK-alone chains."""
    spec = PathSpec("bench_circle", "circle", PATH["speed"], PATH["acceleration"], centre=PATH["centre"],
                    radius=PATH["radius"])
    samples = sample_path(spec, PATH["rate_hz"])
    k = len(samples)
    out = {"scenario": sc.name, "path": {**PATH, "type": "circle", "duration_s": float(samples.t[-1]), "samples": k},
           "one_core": True}
    ik = InverseSolver(sc.robot, sc.inverse)
    ik.solve(samples.position[0], required=False)  # functions loaded, caches warm
    variants = {"path_command": dict(sag_cost=True), "no_sag_cost": dict(sag_cost=False),
                "python_chain": dict(sag_cost=True, track="0"), "no_sag_cost_local": dict(sag_cost=False, local=True)}
    local = replace(sc.inverse, global_search="never")
    for key, kw in variants.items():
        walls, runs = [], []
        track = kw.pop("track", "1")
        settings, solver = (local, InverseSolver(sc.robot, local)) if kw.pop("local", False) else (sc.inverse, ik)
        saved = os.environ.get("CDPM_NLP_TRACK")
        os.environ["CDPM_NLP_TRACK"] = track  # "0": every sample by the Python chain (no C step)
        try:
            for _ in range(passes):
                with Timer():
                    a = time.perf_counter()
                    run = solve_path(sc.robot, settings, samples, spec=spec, rate_hz=PATH["rate_hz"], solver=solver,
                                     **kw)
                    walls.append(time.perf_counter() - a)
                runs.append(run)
        finally:
            if saved is None:
                os.environ.pop("CDPM_NLP_TRACK", None)
            else:
                os.environ["CDPM_NLP_TRACK"] = saved
        run = runs[-1]
        st = run.sample_time * 1e3
        out[key] = {"samples_per_s": [k / w for w in walls], "best_samples_per_s": k / min(walls),
                    "median_samples_per_s": k / float(np.median(walls)), "wall_s": walls,
                    "sample_median_ms": float(np.median(st)), "sample_p90_ms": float(np.percentile(st, 90)),
                    "sample_max_ms": float(np.max(st)), "slow_samples_over_5ms": int(np.sum(st > 5.0)),
                    **run.counts, "flagged_steps": len(run.flagged), "unchecked_steps": int(run.unchecked.size),
                    "newton_fast_path": sum(m in ("newton", "c-newton") for m in run.method),
                    "c_step_samples": sum(m == "c-newton" for m in run.method)}
        if key == "path_command":
            with tempfile.TemporaryDirectory() as d:
                from cdpm_nlp.reports.path import write_path_report

                a = time.perf_counter()
                write_path_report(sc, run, Path(d))
                out["write_report_s"] = time.perf_counter() - a
    # context: the warm IK chain alone, with and without the global scan where a cable is near its
    # anchor's vertical or its minimum end tension (the scan is the solver's, per sample)
    for key, settings in (("ik_only", sc.inverse), ("ik_only_no_global_scan", replace(sc.inverse, global_search="never"))
                          ) if context else ():
        solver = InverseSolver(sc.robot, settings)
        walls, solve_ms, rates_ms = [], [], []
        for _ in range(passes):
            with Timer():
                a = time.perf_counter()
                prev = None
                for p, v in zip(samples.position, samples.velocity):
                    b = time.perf_counter()
                    prev = solver.solve(p, warm=None if prev is None else prev.warm, required=False)
                    c = time.perf_counter()
                    if prev.reached:  # the exact rates, timed apart (not part of the wall time's samples/s)
                        length_rates(solver, prev, v)
                    solve_ms.append((c - b) * 1e3)
                    rates_ms.append((time.perf_counter() - c) * 1e3)
                walls.append(time.perf_counter() - a - sum(rates_ms[-k:]) / 1e3)
        out[key] = {"best_samples_per_s": k / min(walls), "median_samples_per_s": k / float(np.median(walls)),
                    "wall_s": walls, "solve_median_ms": float(np.median(solve_ms)),
                    "solve_p90_ms": float(np.percentile(solve_ms, 90)), "rates_median_ms": float(np.median(rates_ms))}
    return out
