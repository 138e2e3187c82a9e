"""Audit of the inverse solver's verdicts on random robots, against the independent global scan
(tests/reference/global_scan.py) for 2 and 3 cables and against DK equilibria (witnesses) for
every cable count.

    .venv/bin/python benchmarks/audit.py --robots 160 --seed 0 [--targets 8] [--out /tmp/audit.json]

Random robots: 2-6 cables, span 0.5-50 m, EA 1e3-1e7 N, m 1e-4-2 kg/m, M 0.01-100 kg (30 % with
heavy cables whose own weight dominates the payload), lambda_max 1.005-1.3. Targets per robot:
random ones below the anchors, ones on or within 1e-9 .. 1e-2 (relative to the span) of an
anchor's vertical, and DK positions of random lengths (Lambda_i in [0.995, lambda_max] and in
[0.995, 1.3]). The tool solves each with objectives 'sum' and 'max'. Printed: the counts of
verdicts and of each kind of wrong answer; written to --out: every bad case (robot as scenario
data, target, lambda_max, objective, the tool's answer, the reference's), as JSON.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
import traceback
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cdpm_nlp import DirectSolver, InverseSettings, InverseSolver  # noqa: E402
from tests.reference import global_scan as gs  # noqa: E402

SCAN_CATEGORIES = ("failed_feasible", "wrong_unreachable", "required_overstated", "required_understated",
                   "required_missing", "objective_worse", "objective_better_than_scan", "invalid_solution")
WITNESS_CATEGORIES = ("failed_with_witness", "unreachable_with_witness", "required_above_witness",
                      "objective_worse_than_witness")


def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _solve(ik, target, obj):
    """(status, required_lambda, raw or None, reason) of one tool solve; exceptions are answers."""
    try:
        res = ik.solve(target, objective=obj)
        return (res.status.value, res.required_lambda, (res.raw if res.reached else None), getattr(res, "reason", ""),
                getattr(res, "required_lambda_bound", None))
    except Exception as e:
        return "exception", None, None, f"{type(e).__name__}: {e}", None


def make_cases(rng: np.random.Generator, index: int, n_targets: int):
    n = int(rng.integers(2, 7))
    robot = gs.random_robot(rng, n, name=f"audit-{index}")
    lm = float(rng.uniform(1.005, 1.3))
    n_dk = max(1, (3 * n_targets) // 8)
    n_vert = max(1, (3 * n_targets) // 8)
    n_rand = max(0, n_targets - n_dk - n_vert)
    targets = [(k, t, None) for k, t in gs.random_targets(rng, robot, n_random=n_rand, n_vertical=n_vert)]
    dk = DirectSolver(robot)
    for j in range(n_dk):
        hi = lm if j % 3 != 2 else 1.3
        L0 = gs.dk_lengths(rng, robot, 0.995, hi)
        res = dk.solve(L0)
        if res.solved:
            targets.append((f"dk Lambda<={hi:.4g}", tuple(map(float, res.position)), res.arrays()))
    return robot, lm, targets


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=160)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--targets", type=int, default=8, help="targets per robot (about)")
    ap.add_argument("--out", default="/tmp/audit.json")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--no-search", action="store_true", help="no held-cable witness search for 4-6 cables")
    ap.add_argument("--no-fresh", action="store_true", help="do not re-ask a new solver where the tool did not reach")
    args = ap.parse_args(argv)

    t_start = time.perf_counter()
    verdicts = Counter()  # (objective, status)
    problems = Counter()
    bad = []
    ratios = []  # overstated required_lambda / scan lam_star
    n_targets = n_scanned = n_witness = n_searched = 0
    t_tool = t_scan = 0.0
    by_n = Counter()
    for r in range(args.robots):
        rng = np.random.default_rng([args.seed, r])
        robot, lm, targets = make_cases(rng, r, args.targets)
        by_n[robot.n] += 1
        ik = InverseSolver(robot, InverseSettings(lambda_max=lm))
        for kind, target, wit in targets:
            n_targets += 1
            pr = gs.problem(robot, target)
            fam = None
            if robot.n <= 3:
                t0 = time.perf_counter()
                try:
                    fam = gs.scan(robot, target)
                    if fam.note:
                        fam = None
                except Exception:  # the reference must not hide a case
                    bad.append({"robot": gs.robot_data(robot), "target": list(target), "lambda_max": lm, "kind": kind,
                                "error": "reference scan raised: " + traceback.format_exc(limit=3)})
                    fam = None
                t_scan += time.perf_counter() - t0
                n_scanned += fam is not None
            if wit is not None and gs.solution_check(pr, *wit) is None:
                n_witness += 1
            answers = {}
            for obj in ("sum", "max"):
                t0 = time.perf_counter()
                answers[obj] = _solve(ik, target, obj)
                t_tool += time.perf_counter() - t0
            # witnesses: the DK equilibrium, the other objective's verified solution, and for more
            # than 3 cables a search with all but three cables held (where the tool did not reach)
            witnesses = []
            if wit is not None and gs.solution_check(pr, *wit) is None:
                witnesses.append(("DK witness", wit))
            for obj, (status, req, raw, reason, bnd) in answers.items():
                if status == "reached" and gs.solution_check(pr, *raw, lambda_max=lm) is None:
                    witnesses.append((f"the tool's '{obj}' solution", raw))
            if robot.n > 3 and not args.no_search and any(a[0] != "reached" for a in answers.values()):
                t0 = time.perf_counter()
                ub, w = gs.witness_search(robot, target, lm)
                t_scan += time.perf_counter() - t0
                if w is not None:
                    witnesses.append((f"a held-cable search witness (max Lambda {ub:.10g})", w))
                    n_searched += 1
            for obj in ("sum", "max"):
                status, req, raw, reason, bnd = answers[obj]
                verdicts[(obj, status)] += 1
                found = []
                if status == "exception":
                    found.append(("exception", reason))
                if fam is not None:
                    found += gs.judge(fam, lm, obj, status, req, raw, bnd)
                for src, w in witnesses:
                    if src == f"the tool's '{obj}' solution":
                        continue
                    for c, m in gs.judge_witness(pr, lm, obj, status, req, raw, w, bnd):
                        if c == "invalid_solution" and any(x[0] == c for x in found):
                            continue
                        found.append((c, m.replace("a DK witness", src).replace("DK witness", src)))
                if status == "failed" and fam is None and not witnesses:
                    found.append(("failed_unjudged", f"failed ({reason}); no reference for {robot.n} cables here"))
                if status != "reached" and not args.no_fresh:
                    # the same question to a new solver: does the verdict depend on earlier targets?
                    t0 = time.perf_counter()
                    fresh = _solve(InverseSolver(robot, InverseSettings(lambda_max=lm)), target, obj)
                    t_tool += time.perf_counter() - t0
                    if fresh[0] != status:
                        found.append(("history_dependent", f"{status} after the robot's earlier targets, "
                                                           f"{fresh[0]} from a new solver"))
                for cat, _ in found:
                    problems[cat] += 1
                    if cat == "required_overstated" and fam is not None:
                        ratios.append(req / fam.lam_star)
                if found:
                    entry = {"robot": gs.robot_data(robot), "target": list(target), "lambda_max": lm, "objective": obj,
                             "kind": kind, "status": status, "required_lambda": _num(req),
                             "required_lambda_bound": _num(bnd), "reason": reason,
                             "problems": [{"category": c, "message": m} for c, m in found]}
                    if raw is not None:
                        entry["tool"] = {"H": np.asarray(raw[0]).tolist(), "V": np.asarray(raw[1]).tolist(),
                                         "L0": np.asarray(raw[2]).tolist(),
                                         "lambda": (np.asarray(raw[2]) / pr.l).tolist()}
                    if fam is not None:
                        b = fam.best(obj, lm)
                        w = fam.lam_star_witness
                        entry["scan"] = {"lam_star": _num(fam.lam_star),
                                         "lam_star_witness": w.as_dict() if w is not None else None,
                                         "best": _num(b[0]) if b else None,
                                         "best_witness": b[1].as_dict() if b else None}
                    for src, w in witnesses:
                        entry.setdefault("witnesses", []).append(
                            {"source": src, "H": np.asarray(w[0]).tolist(), "V": np.asarray(w[1]).tolist(),
                             "L0": np.asarray(w[2]).tolist(), "lambda": (np.asarray(w[2]) / pr.l).tolist()})
                    bad.append(entry)
                    if not args.quiet:
                        print(f"robot {r} (n={robot.n}) {kind} {obj}: " + "; ".join(f"{c}: {m}" for c, m in found),
                              flush=True)
    elapsed = time.perf_counter() - t_start

    print()
    print(f"audit: {args.robots} robots (cables: " + ", ".join(f"{k}: {by_n[k]}" for k in sorted(by_n))
          + f"), {n_targets} targets, {n_scanned} scanned (2-3 cables), {n_witness} with a valid DK witness, "
          f"{n_searched} with a held-cable search witness, seed {args.seed}")
    print()
    print(f"| {'objective':9} | {'reached':>7} | {'unreachable':>11} | {'failed':>6} | {'exception':>9} |")
    print(f"|{'-' * 11}|{'-' * 9}|{'-' * 13}|{'-' * 8}|{'-' * 11}|")
    for obj in ("sum", "max"):
        print(f"| {obj:9} | {verdicts[(obj, 'reached')]:7d} | {verdicts[(obj, 'unreachable')]:11d} | "
              f"{verdicts[(obj, 'failed')]:6d} | {verdicts[(obj, 'exception')]:9d} |")
    print()
    print("| wrong answer (both objectives) | count |")
    print("|---|---|")
    labels = {
        "failed_feasible": "failed, scan has a solution within the bounds",
        "failed_with_witness": "failed, a witness (DK / other objective / search) exists within the bounds",
        "failed_infeasible": "failed where the scan shows it unreachable (no verdict)",
        "wrong_unreachable": "unreachable, scan reaches it",
        "unreachable_with_witness": "unreachable, a witness reaches it",
        "required_missing": "unreachable without required_lambda, scan reaches it at some Lambda",
        "required_overstated": "required_lambda overstated (> scan lam_star (1+1e-6))",
        "required_above_witness": "required_lambda above a witness's max Lambda",
        "required_understated": "required_lambda below the scan (scan missed?)",
        "objective_worse": "objective worse than the scan's optimum (> 1e-6 rel.)",
        "objective_worse_than_witness": "objective worse than a witness",
        "objective_better_than_scan": "objective better than the scan (scan missed?)",
        "invalid_solution": "reached solution fails re-verification",
        "exception": "exception raised",
        "bound_unsound": "required_lambda_bound above the scan's / a witness's Lambda (unsound proof)",
        "history_dependent": "verdict differs from a new solver's (depends on earlier targets)",
        "failed_unjudged": "(info) failed where no reference applies (4-6 cables, no witness)",
    }
    for cat, label in labels.items():
        print(f"| {label} | {problems[cat]} |")
    if ratios:
        print()
        print(f"overstated required_lambda / scan lam_star: median {np.median(ratios):.6g}, worst {max(ratios):.6g} "
              f"({len(ratios)} cases)")
    print()
    print(f"tool time {t_tool:.1f} s, scan time {t_scan:.1f} s, elapsed {elapsed:.1f} s")
    Path(args.out).write_text(json.dumps({"seed": args.seed, "robots": args.robots, "targets": n_targets,
                                          "verdicts": {f"{o}:{s}": c for (o, s), c in verdicts.items()},
                                          "problems": dict(problems), "overstated_ratios": ratios,
                                          "elapsed_s": elapsed, "bad_cases": bad}, indent=1))
    print(f"{len(bad)} bad cases written to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
