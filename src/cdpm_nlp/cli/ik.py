"""The command ``ik`` for every robot kind: one target (``--target``) or a file of them
(``--targets``); exit codes as in ``cli.main``."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from cdpm_nlp.cli.args import EXIT_FAILED, EXIT_OK, EXIT_UNREACHABLE
from cdpm_nlp.cli.common import _announce_compiling, _check_files, _check_out, _exit_of, _say
from cdpm_nlp.cli.dk import coordinates
from cdpm_nlp.cli.poses import read_targets
from cdpm_nlp.cli.text import (AXES, commanded_fields, pose_line, pose_title, print_cables, verification_line,
                               write_solution_files)
from cdpm_nlp.compiled.status import IKStatus
from cdpm_nlp.errors import UsageError
from cdpm_nlp.io import to_json


def fixed_flags(pairs, robot) -> dict[int, float] | None:
    """--fix I=LAMBDA flags (accumulated over repeated flags) as {cable number from 1: Lambda}: at
    most the redundancy n - DOF of them (the rest balance the end-effector)."""
    if pairs is None:
        return None
    fixed: dict[int, float] = {}
    for i, lam in pairs:
        if not 1 <= i <= robot.n:
            raise UsageError(f"--fix: cable number must be in 1..{robot.n}, got {i}")
        if i in fixed:
            raise UsageError(f"--fix: cable {i} given twice")
        fixed[i] = lam
    room = max(robot.redundancy, 0)
    if len(fixed) > room:
        raise UsageError(f"--fix: at most n - DOF = {room} of the {robot.n} cables can be prescribed for this "
                         f"robot ({robot.dof} degrees of freedom balance the end-effector), got {len(fixed)}")
    return fixed


def _orientation_flags(args, r) -> tuple[bool, float | None]:
    """(free orientation, its bound [rad] or None), the flags checked against the robot."""
    free = bool(args.free_orientation)
    if free and not r.rigid:
        raise UsageError("--free-orientation: a point-mass end-effector has no orientation")
    if args.orientation_bound is not None and not (free or r.orientation_from_equilibrium):
        raise UsageError("--orientation-bound: goes with --free-orientation")
    return free, None if args.orientation_bound is None else math.radians(args.orientation_bound)


def _targets(args, sc, fixed) -> int:
    """ik --targets FILE.csv: targets.csv in --out, else on stdout; the counts on one line."""
    from cdpm_nlp.io import write_text
    from cdpm_nlp.paths.any_kind import solve_targets
    from cdpm_nlp.reports.path import targets_csv

    for flag, given in (("--json", args.json), ("--plot", args.plot is not None), ("--csv", args.csv is not None),
                        ("--orientation", args.orientation is not None)):
        if given:
            raise UsageError(f"{flag}: not with --targets (its output is one CSV row per target)")
    r = sc.robot
    free, bound = _orientation_flags(args, r)
    targets = read_targets(args.targets, r)  # every row checked before anything is solved
    out = None
    if args.out is not None:
        out = Path(args.out)
        _check_out(out, ("targets.csv",))
    say = _say(args)
    _announce_compiling(args)
    say(f"solving {len(targets)} targets...")
    options = dict(objective=args.objective, lambda_max=args.lambda_max, fixed=fixed, sag_cost=not args.no_sag_cost)
    if r.rigid:
        options.update(free_orientation=free, orientation_bound=bound)
    run = solve_targets(sc, targets, say=say, **options)
    text = targets_csv(run, sc.robot)
    for g in run.sag_gaps() or []:
        say(f"sag_error_m empty at {g['samples']} reached targets (the first in row {g['first_sample'] + 1}): "
            f"{g['reason']}")
    c = run.counts
    line = f"{len(targets)} targets: {c['reached']} reached, {c['unreachable']} unreachable, {c['failed']} failed"
    if out is not None:
        write_text(out / "targets.csv", text)
        if not args.quiet:
            print(f"{sc.name}: {line}; wrote {out / 'targets.csv'}")
    else:
        sys.stdout.write(text)
        say(line)
    return _exit_of(c)


def cmd_ik(args) -> int:
    from cdpm_nlp.inverse import InverseSolver
    from cdpm_nlp.model.scenario import load_scenario

    sc = load_scenario(args.scenario)
    r = sc.robot
    fixed = fixed_flags(args.fix, r)
    if args.targets is not None:
        return _targets(args, sc, fixed)
    for flag, given in (("--out", args.out is not None), ("--no-sag-cost", args.no_sag_cost)):
        if given:
            raise UsageError(f"{flag}: goes with --targets FILE.csv")
    target = coordinates(args.target, r, "--target")
    free, bound = _orientation_flags(args, r)
    if free and args.orientation is not None:
        raise UsageError("--orientation: the orientation is free (--free-orientation); give one or the other")
    if args.orientation is not None and not r.rigid:
        raise UsageError("--orientation: a point-mass end-effector has no orientation")
    _check_files(args)
    _announce_compiling(args)
    options = dict(lambda_max=args.lambda_max, objective=args.objective, fixed=fixed)
    if r.rigid:
        options["orientation_bound"] = bound
    res = InverseSolver(r, sc.inverse).solve(target, args.orientation, free_orientation=free, **options)
    angles = getattr(res, "angles", None)
    if res.reached:
        write_solution_files(args, r, res, f"{sc.name}: IK at {pose_title(r, res.position, angles)}, "
                                           f"objective {res.objective}")
    if args.json:
        print(to_json({**res.to_dict(), **commanded_fields(r, res.cables)}))
    else:
        _print_answer(sc, r, res, target, free)
    return {IKStatus.REACHED: EXIT_OK, IKStatus.UNREACHABLE: EXIT_UNREACHABLE}.get(res.status, EXIT_FAILED)


def _print_answer(sc, r, res, target, free: bool) -> None:
    commanded = getattr(res, "target_angles", None)
    shown = res.angles if res.reached and r.rigid else (commanded if commanded is not None else np.zeros(r.n_angles))
    where = pose_line(r, target, shown)
    if free and not res.reached:
        where = ", ".join(f"{a.lower()} = {v:.9g}" for a, v in zip(AXES, target)) + " m (orientation free)"
    if res.reached:
        req = "" if res.required_lambda is None else f", required Lambda* = {res.required_lambda:.6g}"
        print(f"{sc.name}: target {where} reached with Lambda <= {res.lambda_max:g} (objective {res.objective}{req})")
        print_cables(r, res.cables)
        print(verification_line(r, res.verification))
        for a in res.active:
            print(f"  active bound: {a}")
        if res.cap_note():
            print(f"  note: {res.cap_note()}")
        if not res.optimal:
            print("  note: every equation and bound holds (verified), but no solver certified this point optimal "
                  "for the objective")
    elif res.status is IKStatus.UNREACHABLE and res.required_lambda is None:
        print(f"{sc.name}: target {where} UNREACHABLE: {res.reason}")
    elif res.status is IKStatus.UNREACHABLE:
        proof = getattr(res, "proof", "")
        print(f"{sc.name}: target {where} UNREACHABLE with Lambda <= {res.lambda_max:g}: the smallest Lambda_max "
              f"found to reach it is {res.required_lambda:.6g}" + (f" ({proof})" if proof else ""))
    else:
        status = f" (solver: {res.solver_status.value})" if res.solver_status else ""
        print(f"{sc.name}: target {where} FAILED: {res.reason}{status}")
