"""Slow corners (issue 23, items 4 and 5), printed, never asserted:

- a one-off IK next to an anchor's vertical (CSB, 1 mm right of the first anchor, Lambda_max 1.01:
  unreachable, Lambda* 91) against an ordinary target of the same robot (0.3 m right of it): CPU
  and wall time of ``InverseSolver.solve`` (the CLI's default, Lambda* included) and the number of
  local NLP solves;
- a free-orientation path of a planar rigid platform on 3 cables (``scenarios/planar_rigid4.yaml``
  without its lower-left cable, 3 DOF): ``body_path.solve_body_path`` with and without the
  straight-cable comparison (the sag_error_m column), and the cost of its unreachable samples
  (poses beside the frame).

It imports only cdpm_nlp, so it also times another checkout (``PYTHONPATH=other/src``):
``python benchmarks/_corners.py [--quick] [--rate HZ]``.
"""
from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
NEAR, ORDINARY, LAMBDA_MAX = (1e-3, -1.2125), (0.3, -1.2125), 1.01
LINE = ((1.6, 1.3), (2.4, 1.7))  # the free-orientation path [m], inside the frame
OUTSIDE = ((2.0, 1.5), (-0.6, 1.0))  # ... and one that leaves it beside the left posts


def _timed(fn, passes: int):
    """(median CPU s, median wall s, last result) of ``passes`` calls of fn()."""
    cpu, wall, out = [], [], None
    for _ in range(passes):
        c, w = time.process_time(), time.perf_counter()
        out = fn()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
    return float(np.median(cpu)), float(np.median(wall)), out


def bench_near_vertical(passes: int) -> dict:
    from cdpm_nlp import InverseSolver, load_scenario

    sc = load_scenario(SCENARIOS / "csb.yaml")
    out = {}
    for key, target in (("ordinary", ORDINARY), ("near_vertical", NEAR)):
        count = [0]

        def solve():
            ik = InverseSolver(sc.robot, sc.inverse)  # a fresh solver: no scan or start cached
            verified = ik.local.verified

            def counted(*a, **k):
                count[0] += 1
                return verified(*a, **k)

            ik.local.verified = counted
            count[0] = 0
            return ik.solve(target, lambda_max=LAMBDA_MAX)

        InverseSolver(sc.robot, sc.inverse).solve(target, lambda_max=LAMBDA_MAX)  # functions loaded
        cpu, wall, r = _timed(solve, passes)
        out[key] = {"target": list(target), "status": r.status.value, "required_lambda": r.required_lambda,
                    "cpu_s": cpu, "wall_s": wall, "local_solves": count[0]}
    out["cpu_ratio"] = out["near_vertical"]["cpu_s"] / out["ordinary"]["cpu_s"]
    return out


def three_cable_platform():
    """(robot, settings): planar_rigid4 without its lower-left cable."""
    from cdpm_nlp import load_scenario

    sc = load_scenario(SCENARIOS / "planar_rigid4.yaml")
    return replace(sc.robot, cables=sc.robot.cables[:3]), sc.inverse


def bench_free_orientation(passes: int, rate_hz: float) -> dict:
    from cdpm_nlp.paths.pose import solve_body_path
    from cdpm_nlp.model.paths import PathSpec, sample_path

    robot, settings = three_cable_platform()
    out = {"robot": "planar_rigid4 without cable 4 (3 cables, 3 DOF)", "rate_hz": rate_hz}
    for key, pts in (("inside", LINE), ("leaving_the_frame", OUTSIDE)):
        spec = PathSpec(key, "line", 0.5, 1.0, points=pts)
        samples = sample_path(spec, rate_hz)
        solve_body_path(robot, settings, sample_path(spec, 2.0), spec=spec, sag_cost=True, free_orientation=True,
                        compiled=True)  # untimed: functions compiled (or loaded), caches warm
        row = {"samples": len(samples), "line": [list(p) for p in pts]}
        for variant, sag in (("no_sag_cost", False), ("with_sag_cost", True)):
            cpu, wall, run = _timed(lambda: solve_body_path(robot, settings, samples, spec=spec, sag_cost=sag,
                                                            free_orientation=True, compiled=True), passes)
            st = run.status
            d = {"cpu_s": cpu, "wall_s": wall, **{s: int(np.sum(st == s)) for s in ("reached", "unreachable", "failed")}}
            bad = st != "reached"
            d["unreached_sample_median_ms"] = float(np.median(run.sample_time[bad]) * 1e3) if bad.any() else None
            if sag:
                ok = st == "reached"
                d["sag_filled"] = int(np.sum(np.isfinite(run.sag_error[ok])))
                d["max_sag_error_m"] = run.summary()["max_sag_error_m"]
            row[variant] = d
        row["sag_cost_cpu_s"] = row["with_sag_cost"]["cpu_s"] - row["no_sag_cost"]["cpu_s"]
        out[key] = row
    return out


def bench_corners(quick: bool = False, rate_hz: float | None = None) -> dict:
    return {"near_vertical_ik": bench_near_vertical(1 if quick else 3),
            "free_orientation_path": bench_free_orientation(1, rate_hz or (20.0 if quick else 100.0))}


def corners_report(c: dict) -> str:
    nv = c["near_vertical_ik"]
    s = ["", f"Slow corners: one-off IK on CSB at Lambda_max {LAMBDA_MAX:g} (InverseSolver.solve, Lambda* included; "
             "fresh solver; median CPU)"]
    for key in ("ordinary", "near_vertical"):
        d = nv[key]
        s.append(f"  {key:13s} {tuple(d['target'])}: {d['status']}, Lambda* {d['required_lambda']:.6g}; "
                 f"CPU {d['cpu_s']:.3f} s, wall {d['wall_s']:.3f} s, {d['local_solves']} local solves")
    s.append(f"  near-vertical / ordinary CPU: {nv['cpu_ratio']:.2f}")
    fo = c["free_orientation_path"]
    s.append(f"Free-orientation path, {fo['robot']}, {fo['rate_hz']:g} Hz (solve_body_path, compiled)")
    for key in ("inside", "leaving_the_frame"):
        row = fo[key]
        a, b = row["no_sag_cost"], row["with_sag_cost"]
        un = a["unreached_sample_median_ms"]
        s.append(f"  {key:17s} {row['samples']} samples ({a['reached']} reached, {a['unreachable']} unreachable, "
                 f"{a['failed']} failed): CPU {a['cpu_s']:.2f} s, with the straight-cable comparison "
                 f"{b['cpu_s']:.2f} s (sag_error_m filled at {b['sag_filled']} of {b['reached']}); "
                 f"an unreached sample {'-' if un is None else f'{un:.1f} ms'} (median wall)")
    return "\n".join(s)


if __name__ == "__main__":
    rate = float(sys.argv[sys.argv.index("--rate") + 1]) if "--rate" in sys.argv else None
    print(corners_report(bench_corners("--quick" in sys.argv, rate)))
