"""``cdpm-nlp run``: the report of a scenario of any robot kind, written by one pipeline: its
targets (``InverseSolver``: targets.csv, a section per target, the configuration figure), what
ignoring sag costs (sag_cost.csv), its workspace (``reports.workspace``) and, for a scenario with
the paper's published values, the reproduction (``reports.reproduce``: DK at Λ⁰, the paper's
tables, the identified mass per length). Everything is computed before anything is written (an
interrupted run leaves the previous results as they were; each file is written atomically); the
files hold only what a rerun reproduces bit for bit; times go to timings.json."""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Callable

from cdpm_nlp.inverse.result import InverseResult
from cdpm_nlp.inverse.solver import InverseSolver
from cdpm_nlp.io import write_json, write_text
from cdpm_nlp.model.rotations import wrapped_degrees
from cdpm_nlp.model.scenario_types import Scenario
from cdpm_nlp.reports.reproduce import REFERENCE_FILES, case_labels, has_reference, reproduce
from cdpm_nlp.reports.timings import TIMINGS, csv_cell, versions, write_timings
from cdpm_nlp.reports.workspace import AXES, workspace_markdown, workspace_timings, write_workspace_files
from cdpm_nlp.straight.cost import SagCost
from cdpm_nlp.straight.solver import SagCostSolver

RUN_FILES = ("report.md", "run.json", "targets.csv", "sag_cost.csv", "configurations.png", TIMINGS)


def run_files(sc: Scenario) -> tuple[str, ...]:
    """The files of ``run``'s own report (without the workspace's)."""
    return (*RUN_FILES, *(REFERENCE_FILES if has_reference(sc) else ()))


def sag_cost_csv(sc: Scenario, costs: list[SagCost], labels: list[str] | None = None) -> str:
    """One row per target (``labels``: its label, default its number from 1): the straight-cable
    lengths, the pose they really give, the errors."""
    r = sc.robot
    labels = labels or [str(k) for k in range(1, len(costs) + 1)]
    names = ["theta_deg"] if r.dim == 2 else ["roll_deg", "pitch_deg", "yaw_deg"]
    cols = (["target"] + [f"{a}_m" for a in AXES[:r.dim]] + [f"straight_L0_{i}_m" for i in range(1, r.n + 1)]
            + [f"real_{a}_m" for a in AXES[:r.dim]] + ([f"real_{n}" for n in names] if r.rigid else [])
            + ["sag_error_m"] + (["rotation_error_deg"] if r.rigid else []) + ["reason"])
    lines = [",".join(cols)]
    for lab, t, c in zip(labels, sc.targets, costs):
        row = [lab] + [repr(float(v)) for v in t.position]
        row += [""] * r.n if c.lengths is None else [repr(float(v)) for v in c.lengths]
        row += [""] * r.dim if c.position is None else [repr(float(v)) for v in c.position]
        if r.rigid:
            row += [""] * r.n_angles if c.angles is None else [repr(v) for v in wrapped_degrees(c.angles)]
        row += [csv_cell(c.error)] + ([csv_cell(c.rotation_error_deg)] if r.rigid else [])
        lines.append(",".join(row + ['"' + c.reason.replace('"', "'") + '"' if c.reason else ""]))
    return "\n".join(lines) + "\n"


def _sag_markdown(sc: Scenario, costs: list[SagCost], labels: list[str]) -> list[str]:
    r = sc.robot
    lines = ["## What ignoring sag costs", "",
             "Where the lengths of a straight-cable model (the same robot with weightless elastic cables, tensions of "
             "its minimum-2-norm distribution) really put the end-effector: the real robot's direct problem, from "
             "those lengths, started at the target pose (`sag_cost.csv`).", "",
             "| target | position error [mm] |" + (" rotation error [deg] |" if r.rigid else ""),
             "|---:|---:|" + ("---:|" if r.rigid else "")]
    for lab, c in zip(labels, costs):
        e = f"— ({c.reason})" if not math.isfinite(c.error) else f"{1e3 * c.error:.4g}"
        rot = None
        if r.rigid:  # below 1e-9 deg the angle is rounding (a target on a symmetry plane)
            rot = ("—" if not math.isfinite(c.rotation_error_deg) else
                   "< 1e-9" if c.rotation_error_deg < 1e-9 else f"{c.rotation_error_deg:.3g}")
        lines.append(f"| {lab} | {e} |" + (f" {rot} |" if rot is not None else ""))
    return lines + [""]


def _target_markdown(sc: Scenario, label: str, res: InverseResult) -> list[str]:
    r = sc.robot
    pos = ", ".join(f"{v:g}" for v in res.target)
    ang = ""
    if r.rigid:
        a = res.angles if res.reached else res.target_angles
        names = ("θ",) if r.dim == 2 else ("roll", "pitch", "yaw")
        if a is not None and len(a):
            ang = " " + ", ".join(f"{n} {v:.6g}°" for n, v in zip(names, wrapped_degrees(a)))
    lines = [f"### Target {label}: ({pos}) m{ang}", ""]
    if not res.reached:
        why = res.reason + (f" ({res.proof})" if res.proof else "")
        return lines + [f"**{res.status.value}**: {why}", ""]
    v = res.verification
    lines += [f"Reached (objective `{res.objective}`, Λ ≤ {res.lambda_max:g}; "
              f"{'stable' if res.stable else 'NOT stable'}); verification: position error "
              f"{v.max_position_error:.1e} m, force error {v.equilibrium_error:.1e}, moment error "
              f"{v.moment_error:.1e}.", "",
              "| cable | L0 [m] | L [m] | T_end [N] | T_anchor [N] | Λ |", "|---:|---:|---:|---:|---:|---:|"]
    for i, c in enumerate(res.cables, 1):
        lines.append(f"| {i} | {c.L0:.6f} | {c.length:.6f} | {c.tension_end:.4g} | {c.tension_anchor:.4g} | "
                     f"{c.aspect_ratio:.6f} |")
    if res.active:
        lines += ["", "Active bounds: " + "; ".join(res.active) + "."]
    note = res.cap_note()
    if note:
        lines += ["", f"Note: {note}."]
    return lines + [""]


def _header(sc: Scenario) -> list[str]:
    r = sc.robot
    kind = f"{'spatial' if r.dim == 3 else 'planar'} {'rigid platform' if r.rigid else 'point mass'}"
    return [f"# {sc.name}", "", sc.description.strip() or "", "",
            f"A {kind} robot: {r.n} cables, {r.dof} degrees of freedom "
            f"({'orientation from equilibrium' if r.orientation_from_equilibrium else f'redundancy {r.redundancy}'}), "
            f"end-effector {r.mass:g} kg; sag bound Λ_max = {sc.inverse.lambda_max:g}, objective "
            f"`{sc.inverse.objective}`.", "",
            "Every reported solution is re-evaluated independently (cable ends on the attachment points, forces "
            "and moments balanced) before it is called reached.", "", "## Targets", ""]


def _sweep(sc: Scenario, jobs: int | None, progress: bool, say):
    from cdpm_nlp import plots
    from cdpm_nlp.workspace.any_kind import sweep

    say(f"workspace sweep: {' x '.join(map(str, sc.workspace.shape))} = {math.prod(sc.workspace.shape)} targets...")
    return sweep(sc, jobs=jobs, progress=progress, sag_cost=True, while_waiting=plots.preload)


def run_scenario(sc: Scenario, out: Path, *, jobs: int | None = None, workspace: bool = True,
                 progress: bool = True, say: Callable[[str], None] | None = None) -> tuple[list[str], bool]:
    """Write the scenario's report under ``out``; returns (summary lines, no target, reproduction or
    grid point failed). ``progress``: the workspace sweep's progress bar (where it draws one);
    ``say``: called with a line per stage."""
    from cdpm_nlp.paths.pose_targets import targets_run
    from cdpm_nlp.plots import configuration_figure
    from cdpm_nlp.reports.path import targets_csv

    say = say or (lambda _msg: None)
    t_start = time.perf_counter()
    out, r, k_targets = Path(out), sc.robot, len(sc.targets)
    labels = case_labels(sc)
    ik = InverseSolver(r, sc.inverse)
    if k_targets:
        say(f"solving {k_targets} target{'s' if k_targets != 1 else ''}...")
    results = [ik.solve(t.position, t.orientation) for t in sc.targets]
    sag, costs, warm = SagCostSolver(r, sc.inverse), [], None
    for t in sc.targets:  # each from the previous target's answer
        c, warm = sag.at(t.position, t.angles, warm)
        costs.append(c)
    paper = reproduce(sc, ik, results, out, say) if has_reference(sc) else None
    ws = _sweep(sc, jobs, progress, say) if workspace and sc.workspace is not None else None
    md = _header(sc)
    pending: list[Callable] = []
    if k_targets:
        md += ["![configurations](configurations.png)", ""]
        for lab, res in zip(labels, results):
            md += _target_markdown(sc, lab, res)
        cases = paper.cases if paper else [
            {"label": lab, "target": res.target, "ik": res.cables if res.reached else None,
             "note": f"max Λ {res.aspect_ratios.max():.5f}" if res.reached else f"IK {res.status.value}"}
            for lab, res in zip(labels, results)]
        title = paper.title if paper else f"{sc.name}: IK at Λ_max = {sc.inverse.lambda_max:g} (red); chords dashed"
        pending.append(lambda: configuration_figure(r, cases, out / "configurations.png", title))
        md += _sag_markdown(sc, costs, labels)
    else:
        md += ["The scenario lists no `targets`: no configurations to draw.", ""]
    run = targets_run(r, results, costs, objective=sc.inverse.objective, lambda_max=sc.inverse.lambda_max)
    pending.append(lambda: write_text(out / "targets.csv", targets_csv(run, r)))
    pending.append(lambda: write_text(out / "sag_cost.csv", sag_cost_csv(sc, costs, labels)))
    if paper:
        md += paper.markdown
        pending += paper.writes
    if ws is not None:
        md.append(workspace_markdown(sc, ws, level=2))
        pending.append(lambda: write_workspace_files(sc, ws, out, ws.jobs))
    targets = [res.to_dict() for res in results]
    for lab, t in zip(labels, targets):
        t.pop("solve_time", None)
        t.pop("iterations", None)
        t["label"] = lab
    meta = {"scenario": sc.name, "dimension": r.dim, "platform": r.platform,
            "settings": {"lambda_max": sc.inverse.lambda_max, "lambda0": sc.inverse.lambda0,
                         "objective": sc.inverse.objective},
            "targets": targets, "sag_cost": [c.to_dict() for c in costs],
            "reproduction": paper.record if paper else None,
            "workspace": None if ws is None else {"counts": ws.counts,
                                                  "reachable": None if ws.measure is None else ws.measure.to_dict()},
            "versions": versions(), "timings": f"in {TIMINGS} (not part of the reproducible report)"}
    pending.append(lambda: write_json(out / "run.json", meta))
    pending.append(lambda: write_text(out / "report.md", "\n".join(md).rstrip() + "\n"))
    timings = {"targets": [{"target": lab, "ik_s": res.solve_time} for lab, res in zip(labels, results)],
               "reproduction": paper.times if paper else None,
               "workspace": None if ws is None else workspace_timings(ws)}
    say(f"writing report to {out}/...")
    timings["wall_s"] = time.perf_counter() - t_start
    pending.append(lambda: write_timings(out, timings))
    files: list[Path] = []
    for write in pending:
        written = write()
        files.extend(written if isinstance(written, list) else [written])
    reached = sum(res.reached for res in results)
    lines = [f"{sc.name}: {reached} of {k_targets} targets reached", *(paper.lines if paper else [])]
    if ws is not None:
        lines.append(ws.summary_line())
    lines.append(f"wrote {len(files)} files to {out}/")
    ok = (not any(res.status.value == "failed" for res in results) and (paper is None or paper.ok)
          and (ws is None or ws.counts.get("failed", 0) == 0))
    return lines, ok
