"""``cdpm-nlp run``: reproduce the paper's tables and figures for a scenario, then its workspace.

The report files (report.md, run.json, the CSVs, the figures and the workspace files) hold only
what a rerun reproduces bit for bit, so rerunning over committed results leaves ``git status``
clean; times and the machine go to timings.json (see ``reports.timings``), which .gitignore lists.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from cdpm_nlp.direct.paper import DirectSolver, lengths_from_trial
from cdpm_nlp.inverse.scan import InverseSolver
from cdpm_nlp.straight.solver import SagCostSolver
from cdpm_nlp.io import write_json, write_text
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.model.scenario_types import Scenario
from cdpm_nlp.model.scenario import check_reference


@dataclass
class RunSummary:
    lines: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    ok: bool = True


RUN_FILES = ("report.md", "run.json", "positions.csv", "cables.csv", "configurations.png", "timings.json",
             "sag_cost.csv")  # the files of a planar point mass's `run` (the others': reports.run.RUN_FILES)

def _with_mass(robot: Robot, m: float) -> Robot:
    return replace(robot, cables=tuple(replace(c, mass_per_length=m) for c in robot.cables))


def _reference(sc: Scenario) -> dict | None:
    """The scenario's published values, checked as `validate` checks them (a Scenario built in
    Python has not been through the loader)."""
    if sc.reference is None:
        return None
    return check_reference(sc.reference, sc.robot.n, len(sc.targets))


def lambda_star(res) -> float | None:
    """The smallest Lambda_max that reaches the target, from a reached 'max' solve: its
    required_lambda or, with prescribed cables (which leave it unset), its largest aspect ratio."""
    if not res.reached:
        return None
    if res.required_lambda is not None:
        return float(res.required_lambda)
    return float(max(c.aspect_ratio for c in res.cables))


def _reproducible(d: dict | None) -> dict | None:
    """A result's dict without its solve time (which goes to timings.json)."""
    return None if d is None else {k: v for k, v in d.items() if k != "solve_time"}


def dk_position_error(robot: Robot, targets, x_d, y_d, lambda0: float) -> np.ndarray:
    """DK positions at lambda0 minus the published (x_D, y_D) [m], one row per target."""
    dk = DirectSolver(robot)
    out = []
    for t, xd, yd in zip(targets, x_d, y_d):
        res = dk.solve(lengths_from_trial(robot, t, lambda0), trial=t)
        out.append(res.position - np.array([xd, yd]))
    return np.array(out)


def identify_mass_per_length(robot: Robot, targets, x_d, y_d, lambda0: float,
                             bounds=(1e-5, 1e-1)) -> tuple[float, float]:
    """Least-squares fit of the cables' common mass per length [kg/m] to published DK positions.

    A log-spaced scan, then golden-section refinement of the sum of squared position errors.
    Returns (m, rms position error [m]).
    """
    def cost(logm: float) -> float:
        e = dk_position_error(_with_mass(robot, 10.0**logm), targets, x_d, y_d, lambda0)
        return float(np.sum(e**2))

    lo, hi = math.log10(bounds[0]), math.log10(bounds[1])
    grid = np.linspace(lo, hi, 25)
    costs = [cost(g) for g in grid]
    k = int(np.argmin(costs))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    gr = (math.sqrt(5) - 1) / 2
    c, d = b - gr * (b - a), a + gr * (b - a)
    fc, fd = cost(c), cost(d)
    for _ in range(40):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - gr * (b - a)
            fc = cost(c)
        else:
            a, c, fc = c, d, fd
            d = a + gr * (b - a)
            fd = cost(d)
    best = 0.5 * (a + b)
    m = 10.0**best
    rms = math.sqrt(cost(best) / (2 * len(targets)))
    return m, rms


def _csv_text(text: str) -> str:
    """A free-text CSV cell, as every sag_cost.csv writes it: quoted (double quotes inside become
    single ones), empty for no text."""
    return '"' + text.replace('"', "'") + '"' if text else ""


def _f(x, nd=4):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.{nd}g}"


def run_scenario(sc: Scenario, out: Path, *, jobs: int | None = None, workspace: bool = True,
                 progress: bool = True, say: Callable[[str], None] | None = None) -> RunSummary:
    """Write the reproduction report (and the workspace report) for a scenario under ``out``.

    ``progress``: the workspace sweep's progress bar; ``say``: called with a line per stage."""
    say = say or (lambda _msg: None)
    t_start = time.perf_counter()
    summary = RunSummary()
    robot = sc.robot
    n = robot.n
    ref = _reference(sc)
    dk = DirectSolver(robot)
    ik = InverseSolver(robot, sc.inverse)
    sag = SagCostSolver(robot, sc.inverse)
    lam0, lmax = sc.inverse.lambda0, sc.inverse.lambda_max
    k_targets = len(sc.targets)
    labels = [str(v) for v in ref["cases"]] if ref and "cases" in ref else [str(k + 1) for k in range(k_targets)]
    rows, cases, records, times, costs = [], [], [], [], []
    if k_targets:
        say(f"solving {k_targets} target{'s' if k_targets != 1 else ''} (DK, IK sum and max"
            + (", IK with the paper's member)..." if ref else ")..."))
    for k, t in enumerate(tg.position for tg in sc.targets):
        d = dk.solve(lengths_from_trial(robot, t, lam0), trial=t)
        r_sum = ik.solve(t, objective="sum")
        r_max = ik.solve(t, objective="max")  # a one-off solve: scanned (global)
        sag_cost = sag.at(t)[0]
        fixed_res = None
        fixed = ()
        if ref:
            lam = np.array(ref["Lambda"][k], dtype=float)
            # the n-2 most slack cables, by their number from 1 (the API's convention, as the CLI's)
            fixed = tuple((int(i) + 1, float(lam[i])) for i in sorted(np.argsort(-lam)[: n - 2]))
            fixed_res = ik.solve(t, fixed=fixed, lambda_max=math.inf, required=False)
        ik_draw = fixed_res if fixed_res is not None and fixed_res.reached else r_sum
        note = "" if r_sum.reached else f"IK {r_sum.status.value}" + (
            " for every Λ_max" if r_sum.required_lambda is None else f" (needs Λ_max ≥ {r_sum.required_lambda:.3g})")
        cases.append({"label": labels[k], "target": t, "dk": d.cables if d.solved else None,
                      "ik": ik_draw.cables if ik_draw.reached else None, "note": note})
        rec = {"case": labels[k], "target": list(t), "dk": d.to_dict(), "ik_sum": _reproducible(r_sum.to_dict()),
               "ik_max": _reproducible(r_max.to_dict()),
               "ik_fixed": _reproducible(fixed_res.to_dict()) if fixed_res else None,
               "sag_cost": sag_cost.to_dict()}
        records.append(rec)
        times.append({"case": labels[k], "ik_sum_s": r_sum.solve_time, "ik_max_s": r_max.solve_time,
                      "ik_fixed_s": fixed_res.solve_time if fixed_res else None})
        rows.append((labels[k], t, d, r_sum, r_max, fixed_res))
        costs.append(sag_cost)
        if not d.solved or r_sum.status.value == "failed":
            summary.ok = False
        star = lambda_star(r_max)
        summary.lines.append(
            f"case ({labels[k]}) target ({t[0]:g}, {t[1]:g}): DK at ({d.position[0]:.4f}, {d.position[1]:.4f}); "
            f"IK {r_sum.status.value}" + (f", Lambda* = {star:.5g}" if star is not None else f" ({r_sum.reason})"))
    files = summary.files
    pending: list = []
    md = [f"# {sc.name}: reproduction of Ottaviano et al., Sect. 3\n",
          f"Robot: {n} cables, EA = {', '.join(f'{c.EA:g}' for c in robot.cables)} N, "
          f"m = {', '.join(f'{c.mass_per_length:g}' for c in robot.cables)} kg/m, M = {robot.mass:g} kg, "
          f"g = {robot.gravity:g} m/s². DK with Λ⁰ = {lam0:g}; IK with Λ_max = {lmax:g}.\n",
          "Every IK number below was re-evaluated independently (cable ends recomputed from H, V, L0; forces summed) "
          "and is shown only when the target is reached within 1e-9 m.\n"]
    if ref:
        say("identifying the cable mass per length from the published DK positions...")
        m_fit, rms = identify_mass_per_length(robot, [t.position for t in sc.targets], ref["x_D"], ref["y_D"], lam0)
        summary.lines.append(f"identified mass per length m = {m_fit:.4g} kg/m (rms DK position error {rms:.2e} m)")
        md += ["## Identification of the cable mass per length\n",
               f"The paper does not print m. Fitting the DK positions at Λ⁰ = {lam0:g} to the published "
               f"x_D, y_D of {ref.get('table_positions', 'the table')} (least squares, golden section in log m) gives "
               f"**m = {m_fit:.4g} kg/m** (rms position error {rms:.1e} m, i.e. the published 4-digit rounding). "
               f"The scenario uses m = {robot.cables[0].mass_per_length:g} kg/m.\n"]
        md += [f"## {ref.get('table_positions', 'Positions')}: targets, DK and IK positions\n",
               "| case | x_T | y_T | x_D paper | y_D paper | x_D ours | y_D ours | x_I paper | y_I paper | ‖LHS‖ paper | IK ours (Λ ≤ Λ_max) | ours: max end error [m] |",
               "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        csv = ["case,x_T_m,y_T_m,x_D_paper_m,y_D_paper_m,x_D_m,y_D_m,x_I_paper_m,y_I_paper_m,lhs_norm_paper,ik_status,"
               "ik_max_end_error_m,required_lambda"]  # units in the header, as every CSV of the tool
        for k, (lab, t, d, r_sum, r_max, _) in enumerate(rows):
            err = r_sum.verification.max_position_error if r_sum.reached else None
            req = lambda_star(r_max)
            status = r_sum.status.value + ("" if r_sum.reached else (" (no Λ_max reaches it)" if r_sum.required_lambda is None else f" (needs Λ ≥ {r_sum.required_lambda:.4g})"))
            md.append(f"| ({lab}) | {t[0]:g} | {t[1]:g} | {ref['x_D'][k]:g} | {ref['y_D'][k]:g} | {d.position[0]:.4f} | "
                      f"{d.position[1]:.4f} | {ref['x_I'][k]:g} | {ref['y_I'][k]:g} | {ref.get('lhs_norm', ['—'] * k_targets)[k]} | "
                      f"{status} | {_f(err, 2)} |")
            csv.append(",".join(str(v) for v in (lab, t[0], t[1], ref["x_D"][k], ref["y_D"][k], f"{d.position[0]:.10g}",
                                                  f"{d.position[1]:.10g}", ref["x_I"][k], ref["y_I"][k],
                                                  ref.get("lhs_norm", [""] * k_targets)[k], r_sum.status.value,
                                                  "" if err is None else f"{err:.3e}", "" if req is None else f"{req:.10g}")))
        pending.append(lambda csv=csv: write_text(out / "positions.csv", "\n".join(csv) + "\n"))
        md += ["", "Cases (a) lie on the vertical through the leftmost anchor: no cable lengths balance the horizontal "
               "forces there (see README, *Where the paper is wrong*), so the paper's residual of 1e-2 was not a "
               "solution; we report them unreachable for every Λ_max.\n"]
        md += [f"## {ref.get('table_cables', 'Cables')}: tensions N_i [N] at the end-effector, stretched lengths L_i [m], aspect ratios Λ_i\n",
               "The inverse problem has an (n−2)-dimensional family of exact solutions; the paper's random search "
               "picked one. *ours (paper's member)* prescribes the n−2 most slack cables' Λ at the published values "
               "(marked *) and solves for the rest; *ours (min Σ Λ)* is this tool's default optimum.\n"]
        hdr = " | ".join([f"N{i + 1}" for i in range(n)] + [f"L{i + 1}" for i in range(n)] + [f"Λ{i + 1}" for i in range(n)])
        md += [f"| case | source | {hdr} |", "|---|---|" + "---|" * (3 * n)]
        ccsv = ["case,source," + ",".join([f"N_{i + 1}_N" for i in range(n)] + [f"L_{i + 1}_m" for i in range(n)]
                                          + [f"lambda_{i + 1}" for i in range(n)])]
        for k, (lab, t, d, r_sum, r_max, fx) in enumerate(rows):
            paper = list(ref["N"][k]) + list(ref["L"][k]) + list(ref["Lambda"][k])
            md.append(f"| ({lab}) | paper | " + " | ".join(f"{v:g}" for v in paper) + " |")
            ccsv.append(f"{lab},paper," + ",".join(f"{v:g}" for v in paper))
            for name, res in (("ours (paper's member)", fx), ("ours (min Σ Λ)", r_sum)):
                if res is not None and res.reached:
                    fixed_idx = {i for i, _ in res.fixed}
                    vals = ([f"{c.tension_end:.4f}" for c in res.cables] + [f"{c.length:.4f}" for c in res.cables] +
                            [f"{c.aspect_ratio:.4f}" + ("*" if i in fixed_idx else "")
                             for i, c in enumerate(res.cables, 1)])  # res.fixed: cable numbers from 1
                    ccsv.append(f"{lab},{name.replace(',', ';')}," + ",".join(v.rstrip("*") for v in vals))
                else:
                    vals = ["—"] * (3 * n)
                    ccsv.append(f"{lab},{name}," + ",".join("" for _ in vals))
                md.append(f"| ({lab}) | {name} | " + " | ".join(vals) + " |")
        pending.append(lambda: write_text(out / "cables.csv", "\n".join(ccsv) + "\n"))
        md.append("")
    if costs:
        md += _sag_cost_markdown(labels, costs, n)
        # the columns of every kind's sag_cost.csv (``reports.run.sag_cost_csv``); the target is the case label
        scsv = ["target,x_m,y_m," + ",".join(f"straight_L0_{i + 1}_m" for i in range(n))
                + ",real_x_m,real_y_m,sag_error_m,reason"]
        for lab, c in zip(labels, costs):
            L = [""] * n if c.lengths is None else [f"{v:.10g}" for v in c.lengths]
            pos = ["", ""] if c.position is None else [f"{v:.10g}" for v in c.position]
            scsv.append(",".join([lab, f"{c.target[0]:g}", f"{c.target[1]:g}", *L, *pos,
                                  "" if not math.isfinite(c.error) else f"{c.error:.6e}", _csv_text(c.reason)]))
        pending.append(lambda: write_text(out / "sag_cost.csv", "\n".join(scsv) + "\n"))
    notes = [f"- ({lab}) target ({t[0]:g}, {t[1]:g}): {r.cap_note()}" for lab, t, _, r, _, _ in rows
             if r.reached and r.cap_note()]
    if notes:
        md += ["## Tension caps\n"] + notes + [""]
    if cases:  # a figure of no configurations has no axes to draw (a scenario without targets)
        from cdpm_nlp.plots import configuration_figure

        pending.append(lambda: configuration_figure(robot, cases, out / "configurations.png",
                                                    f"{sc.name}: DK at Λ⁰ = {lam0:g} (blue) vs IK (red); chords dashed"))
        md += ["## Configurations (paper Fig. 2 / Fig. 4)\n", "![configurations](configurations.png)\n"]
    else:
        md += ["The scenario lists no `targets`: no DK/IK configurations to compare.\n"]
    timings: dict = {"targets": times}
    if workspace and sc.workspace is not None:
        from cdpm_nlp.reports.workspace import workspace_markdown, workspace_timings, write_workspace_files
        from cdpm_nlp.workspace.grid_sweep import sweep

        g = sc.workspace
        say(f"workspace sweep: {' x '.join(map(str, g.shape))} = {math.prod(g.shape)} targets...")
        from cdpm_nlp import plots

        result = sweep(sc, g, jobs=jobs, progress=progress, sag_cost=True, while_waiting=plots.preload)
        pending.append(lambda: write_workspace_files(sc, result, out, result.jobs))
        md.append(workspace_markdown(sc, result, level=2))
        summary.lines.append(result.summary_line())
        timings["workspace"] = workspace_timings(result)
        if result.counts.get("failed", 0):
            summary.ok = False
    meta = {"scenario": sc.name, "targets": records, "timings": "in timings.json (not part of the reproducible report)"}
    pending.append(lambda: write_json(out / "run.json", meta))
    pending.append(lambda: write_text(out / "report.md", "\n".join(md) + "\n"))
    # Everything is computed before anything is written: an interrupted run leaves the previous
    # results as they were; each file is itself written atomically.
    say(f"writing report to {out}/...")
    timings["wall_s"] = time.perf_counter() - t_start
    from cdpm_nlp.reports.timings import write_timings

    pending.append(lambda: write_timings(out, timings))
    for write in pending:
        written = write()
        files.extend(written if isinstance(written, list) else [written])
    return summary


def _sag_cost_markdown(labels, costs, n: int) -> list[str]:
    """The report's section on what ignoring sag costs, one row per target."""
    md = ["## What ignoring sag costs\n",
          "The lengths a straight-cable model commands (weightless elastic cables, minimum-2-norm tensions: "
          "this tool's IK on the robot with massless cables, objective `tension`), given to the real robot's "
          "winches: where its DK puts the end-effector, and how far that is from the target.\n",
          "| case | target [m] | " + " | ".join(f"L0_{i + 1} straight [m]" for i in range(n))
          + " | where it goes [m] | error [m] |",
          "|---|---|" + "---|" * n + "---|---|"]
    for lab, c in zip(labels, costs):
        L = ["—"] * n if c.lengths is None else [f"{v:.5f}" for v in c.lengths]
        pos = "—" if c.position is None else f"({c.position[0]:.5f}, {c.position[1]:.5f})"
        err = f"{c.error:.3e}" if math.isfinite(c.error) else f"— ({c.reason})"
        md.append(f"| ({lab}) | ({c.target[0]:g}, {c.target[1]:g}) | " + " | ".join(L) + f" | {pos} | {err} |")
    md.append("")
    return md
