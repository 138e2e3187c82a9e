"""``cdpm-nlp run`` of a scenario without the paper's published values (spatial robots, rigid
platforms): its targets (IK, configuration figure, tables), what ignoring sag costs, and its
workspace (``reports.workspace``), as CSV, JSON, Markdown and figures (written atomically,
reproducible bit for bit; wall times go to timings.json)."""
from __future__ import annotations

import math
from pathlib import Path

from cdpm_nlp.inverse.result import InverseResult
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.io import write_json, write_text
from cdpm_nlp.model.rotations import wrapped_degrees
from cdpm_nlp.model.scenario_types import Scenario
from cdpm_nlp.reports.timings import TIMINGS, csv_cell, versions, write_timings
from cdpm_nlp.reports.workspace import AXES, workspace_markdown, write_workspace_files
from cdpm_nlp.straight.cost import SagCost
from cdpm_nlp.straight.solver import SagCostSolver
from cdpm_nlp.workspace.pose_sweep import sweep

RUN_FILES = ("report.md", "run.json", "targets.csv", "sag_cost.csv", "configurations.png", TIMINGS)


def sag_cost_csv(sc: Scenario, costs: list[SagCost]) -> str:
    """One row per target: the straight-cable lengths, the pose they really give, the errors."""
    r = sc.robot
    names = ["theta_deg"] if r.dim == 2 else ["roll_deg", "pitch_deg", "yaw_deg"]
    cols = (["target"] + [f"{a}_m" for a in AXES[:r.dim]] + [f"straight_L0_{i}_m" for i in range(1, r.n + 1)]
            + [f"real_{a}_m" for a in AXES[:r.dim]] + ([f"real_{n}" for n in names] if r.rigid else [])
            + ["sag_error_m"] + (["rotation_error_deg"] if r.rigid else []) + ["reason"])
    lines = [",".join(cols)]
    for k, (t, c) in enumerate(zip(sc.targets, costs), 1):
        row = [str(k)] + [repr(float(v)) for v in t.position]
        row += [""] * r.n if c.lengths is None else [repr(float(v)) for v in c.lengths]
        row += [""] * r.dim if c.position is None else [repr(float(v)) for v in c.position]
        if r.rigid:
            row += [""] * r.n_angles if c.angles is None else [repr(v) for v in wrapped_degrees(c.angles)]
        row += [csv_cell(c.error)] + ([csv_cell(c.rotation_error_deg)] if r.rigid else [])
        lines.append(",".join(row + ['"' + c.reason.replace('"', "'") + '"' if c.reason else ""]))
    return "\n".join(lines) + "\n"


def _sag_markdown(sc: Scenario, costs: list[SagCost]) -> list[str]:
    r = sc.robot
    lines = ["## What ignoring sag costs", "",
             "Where the lengths of a straight-cable model (the same robot with weightless elastic cables, tensions of "
             "its minimum-2-norm distribution) really put the platform: the real robot's direct problem, from those "
             "lengths, started at the target pose (`sag_cost.csv`).", "",
             "| target | position error [mm] |" + (" rotation error [deg] |" if r.rigid else ""),
             "|---:|---:|" + ("---:|" if r.rigid else "")]
    for k, c in enumerate(costs, 1):
        e = "—" if not math.isfinite(c.error) else f"{1e3 * c.error:.4g}"
        rot = None
        if r.rigid:  # below 1e-9 deg the angle is rounding (a target on a symmetry plane)
            rot = ("—" if not math.isfinite(c.rotation_error_deg) else
                   "< 1e-9" if c.rotation_error_deg < 1e-9 else f"{c.rotation_error_deg:.3g}")
        lines.append(f"| {k} | {e} |" + (f" {rot} |" if rot is not None else ""))
    return lines + [""]


def _target_markdown(sc: Scenario, k: int, res: InverseResult) -> list[str]:
    r = sc.robot
    pos = ", ".join(f"{v:g}" for v in res.target)
    ang = ""
    if r.rigid:
        a = res.angles if res.reached else res.target_angles
        names = ("θ",) if r.dim == 2 else ("roll", "pitch", "yaw")
        if a is not None and len(a):
            ang = " " + ", ".join(f"{n} {v:.6g}°" for n, v in zip(names, wrapped_degrees(a)))
    lines = [f"### Target {k}: ({pos}) m{ang}", ""]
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


def run_body_scenario(sc: Scenario, out: Path, *, jobs: int | None = None, workspace: bool = True,
                      say=lambda _m: None) -> tuple[list[str], bool]:
    """Targets (IK, configuration figure, table) and the workspace; returns (summary lines, no
    target or grid point failed)."""
    from cdpm_nlp.plots import configuration_figure

    out = Path(out)
    r = sc.robot
    solver = BodyInverse(r, sc.inverse)
    say(f"{len(sc.targets)} targets...")
    results = [solver.solve(t.position, t.angles) for t in sc.targets]
    sag, costs, warm = SagCostSolver(r, sc.inverse), [], None
    for t in sc.targets:
        c, warm = sag.at(t.position, t.angles, warm)
        costs.append(c)
    ws = None
    if workspace and sc.workspace is not None:
        say(f"workspace sweep: {'x'.join(str(n) for n in sc.workspace.shape)} points...")
        ws = sweep(sc, jobs=jobs, sag_cost=True)
    kind = f"{'spatial' if r.dim == 3 else 'planar'} {'rigid platform' if r.rigid else 'point mass'}"
    md = [f"# {sc.name}", "", sc.description.strip() or "", "",
          f"A {kind} robot: {r.n} cables, {r.dof} degrees of freedom "
          f"({'orientation from equilibrium' if r.orientation_from_equilibrium else f'redundancy {r.redundancy}'}), "
          f"platform {r.mass:g} kg; sag bound Λ_max = {sc.inverse.lambda_max:g}, objective `{sc.inverse.objective}`.",
          "", "Every reported solution is re-evaluated independently (cable ends on the attachment points, forces "
          "and moments balanced) before it is called reached.", "", "## Targets", ""]
    files = []
    if sc.targets:
        md += ["![configurations](configurations.png)", ""]
        for k, res in enumerate(results, 1):
            md += _target_markdown(sc, k, res)
        cases = [{"label": k, "target": res.target, "ik": res.cables if res.reached else None,
                  "note": f"max Λ {res.aspect_ratios.max():.5f}" if res.reached else f"IK {res.status.value}"}
                 for k, res in enumerate(results, 1)]
        files.append(configuration_figure(r, cases, out / "configurations.png",
                                          f"{sc.name}: IK at Λ_max = {sc.inverse.lambda_max:g} (red); chords dashed"))
    else:
        md += ["No targets in the scenario.", ""]
    from cdpm_nlp.paths.pose_targets import targets_run
    from cdpm_nlp.reports.path import targets_csv

    run = targets_run(r, results, costs, objective=sc.inverse.objective, lambda_max=sc.inverse.lambda_max)
    files.append(write_text(out / "targets.csv", targets_csv(run, r)))
    if sc.targets:
        md += _sag_markdown(sc, costs)
    files.append(write_text(out / "sag_cost.csv", sag_cost_csv(sc, costs)))
    if ws is not None:
        md.append(workspace_markdown(sc, ws, level=2))
        files += write_workspace_files(sc, ws, out)
    files.append(write_text(out / "report.md", "\n".join(md).rstrip() + "\n"))
    summary = {"scenario": sc.name, "dimension": r.dim, "platform": r.platform, "settings": {
        "lambda_max": sc.inverse.lambda_max, "objective": sc.inverse.objective},
        "targets": [res.to_dict() for res in results],
        "sag_cost": [c.to_dict() for c in costs],
        "workspace": None if ws is None else {"counts": ws.counts,
                                              "reachable": None if ws.measure is None else ws.measure.to_dict()},
        "versions": versions()}
    for t in summary["targets"]:
        t.pop("solve_time", None)
        t.pop("iterations", None)
    files.append(write_json(out / "run.json", summary))
    files.append(write_timings(out, {"workspace_s": None if ws is None else ws.wall_time,
                                     "jobs": None if ws is None else ws.jobs,
                                     "executor": None if ws is None else ws.executor}))
    reached = sum(res.reached for res in results)
    lines = [f"{sc.name}: {reached} of {len(results)} targets reached"]
    if ws is not None:
        lines.append(ws.summary_line())
    lines.append(f"wrote {len(files)} files to {out}/")
    ok = not any(res.status.value == "failed" for res in results) and (ws is None or ws.counts["failed"] == 0)
    return lines, ok
