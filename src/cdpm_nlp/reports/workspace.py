"""The workspace report of every robot kind (``workspace``, and the workspace part of ``run``):
workspace.csv (one row per grid point), workspace.json (settings, counts, the reachable measure,
versions), the figures and report.md, written atomically and reproducible bit for bit (wall times
go to timings.json, ``reports.timings``). A planar point mass's sweep adds its boundary
Lambda* = Lambda_max refined along the grid lines (workspace_boundary.csv, the area inside it).
Every kind draws the same maps (``plots.workspace``; a spatial grid's in z-slices)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cdpm_nlp.io import atomic_write, write_json, write_text
from cdpm_nlp.model.scenario_types import Scenario
from cdpm_nlp.reports.timings import TIMINGS, csv_cell, versions, write_timings
from cdpm_nlp.workspace.pool import pmap
from cdpm_nlp.workspace.result import WorkspaceResult

AXES = ("x", "y", "z")
MAPS = {
    "reachability": "workspace_reachability.png",
    "required_lambda": "workspace_required_lambda.png",
    "tension_end": "workspace_tension_end.png",
    "tension_anchor": "workspace_tension_anchor.png",
    "length": "workspace_length.png",
    "sag_error": "workspace_sag_error.png",
}
RETIRED = ("workspace_slices.png", "workspace_reachable.png")  # figures of earlier versions (body robots)
BOUNDARY = "workspace_boundary.csv"
REACHED_MEANS = ("IPOPT Solve_Succeeded or a Newton point certified by first- and second-order conditions, then an "
                 "independent re-evaluation of the equations within tolerance (forces and, for a rigid platform, moments)")
UNREACHABLE_MEANS = {
    True: "the scan of the whole solution family (or an exact proof) finds no solution within Lambda_max",
    False: "the min-max Lambda optimum (multistart with continuation; local, not certified global) exceeds "
           "Lambda_max, or a certificate (the cone of chords, a sag-bounded proof) proves it",
}
AREA_MEANS = ("the area inside the boundary Lambda* = Lambda_max refined along the grid lines (each grid cell's "
              "inside polygon through the refined crossings): never more than the grid box")


def _refined(res: WorkspaceResult) -> bool:
    return res.area is not None


def workspace_files(sc: Scenario) -> tuple[str, ...]:
    """The data and figure files of a workspace report (report.md and timings.json aside)."""
    return ("workspace.csv", *((BOUNDARY,) if sc.robot.planar_point else ()), "workspace.json", *MAPS.values())


def workspace_csv(res: WorkspaceResult, robot=None) -> str:
    """One row per grid point (x outermost): coordinates, status, required_lambda, then per cable
    Lambda, tensions, L0 (and, where ``robot`` has winch offsets, the commanded length L_cmd = L0 -
    length_offset, ``model.offsets``) and the stretched length, and where asked the straight-cable error."""
    from cdpm_nlp.model.offsets import has_offsets, offsets

    n, dim = res.n, len(res.grid.axes)
    off = offsets(robot) if robot is not None and has_offsets(robot) else None
    cols = [f"{a}_m" for a in AXES[:dim]] + ["status", "required_lambda"]
    for i in range(1, n + 1):
        cols += [f"lambda_{i}", f"tension_end_{i}_N", f"tension_anchor_{i}_N", f"L0_{i}_m",
                 *([f"L_cmd_{i}_m"] if off is not None else []), f"length_{i}_m"]
    if res.sag_error is not None:
        cols.append("sag_error_m")  # where straight-cable lengths put the platform, from the target
    lines = [",".join(cols)]
    axes = res.grid.values()
    for idx in np.ndindex(*res.grid.shape):
        row = [repr(float(axes[k][j])) for k, j in enumerate(idx)] + [res.status[idx], csv_cell(res.required_lambda[idx])]
        for i in range(n):
            row += [csv_cell(res.lam[idx][i]), csv_cell(res.tension_end[idx][i]), csv_cell(res.tension_anchor[idx][i]),
                    csv_cell(res.L0[idx][i]), *([csv_cell(res.L0[idx][i] - off[i])] if off is not None else []),
                    csv_cell(res.length[idx][i])]
        if res.sag_error is not None:
            row.append(csv_cell(res.sag_error[idx]))
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def workspace_metadata(sc: Scenario, res: WorkspaceResult) -> dict:
    """workspace.json: the robot, the grid, the solver's settings, counts, the reachable measure
    (and a refined boundary's area), versions; nothing that varies from run to run."""
    r, m = sc.robot, res.measure
    d = {"scenario": sc.name, "robot": r.to_dict(), "dimension": r.dim, "platform": r.platform,
         "grid": {a: list(ax) for a, ax in zip(AXES, res.grid.axes)},
         "orientation_deg": None if res.grid.orientation is None else list(res.grid.orientation),
         "solver": {"lambda_max": None if math.isinf(res.lambda_max) else res.lambda_max,
                    "objective": res.objective, "nlp": "IPOPT via CasADi", "reached_means": REACHED_MEANS,
                    "unreachable_means": UNREACHABLE_MEANS[r.planar_point]},
         "counts": res.counts, "points": res.points, "reachable": None if m is None else m.to_dict()}
    if _refined(res):
        d["boundary"] = {"tol_m": res.boundary_tol, "points": len(res.boundary), "area_m2": res.area,
                         "area_means": AREA_MEANS, "grid_area_m2": res.grid_area,
                         "fraction": res.area_fraction if res.grid_area > 0 else None}
    d["versions"] = versions()
    d["timings"] = f"in {TIMINGS} (not part of the reproducible report)"
    return d


def workspace_timings(res: WorkspaceResult) -> dict:
    """What a rerun does not reproduce: the sweep's times, workers and executor."""
    pt = res.point_time
    return {"wall_s": res.wall_time, "boundary_s": res.boundary_time,
            "points_per_s": res.points / res.wall_time if res.wall_time > 0 else None,
            "point_median_ms": None if pt is None else float(np.median(pt)) * 1e3,
            "point_p90_ms": None if pt is None else float(np.percentile(pt, 90)) * 1e3,
            "jobs": res.jobs, "executor": res.executor}


def figure_calls(sc: Scenario, res: WorkspaceResult, out: Path) -> list[tuple[Path, str, tuple, tuple]]:
    """(file, ``plots`` function, arguments before its path, arguments after it) of the figures."""
    r, lm, obj = sc.robot, res.lambda_max, res.objective
    end = "platform" if r.rigid else "end-effector"
    paper = "; paper Figs. 3/5" if r.planar_point else ""
    calls = [(out / MAPS["reachability"], "reachability_map", (r, res), ()),
             (out / MAPS["required_lambda"], "required_lambda_map", (r, res), ())]
    if res.sag_error is not None:
        calls.append((out / MAPS["sag_error"], "sag_error_map", (r, res), ()))
    calls += [(out / MAPS["tension_end"], "cable_maps", (r, res, "tension_end", f"tension at the {end} N_i [N]"),
               (f"{sc.name}: axial force N_i at the {end} (objective {obj}, Λ_max = {lm:g}{paper})",)),
              (out / MAPS["tension_anchor"], "cable_maps", (r, res, "tension_anchor", "tension at the anchor [N]"),
               (f"{sc.name}: tension at the anchor (the largest along a suspended heavy cable)",)),
              (out / MAPS["length"], "cable_maps", (r, res, "length", "stretched length L_i [m]"),
               (f"{sc.name}: stretched cable lengths L_i" + (" (paper Figs. 3/5)" if paper else ""),))]
    return calls


def _render(call) -> bytes:
    """Worker task: one figure's PNG bytes."""
    from cdpm_nlp import plots

    path, name, before, after = call
    return plots.render(name, *before, path, *after)


def write_workspace_files(sc: Scenario, res: WorkspaceResult, out: Path, jobs: int = 1) -> list[Path]:
    """workspace.csv, workspace.json, a refined boundary's points and the figures; with ``jobs`` > 1
    the figures are drawn by that many worker processes, and written here (atomically, in the
    command's output batch)."""
    from cdpm_nlp import plots

    out = Path(out)
    files = [write_text(out / "workspace.csv", workspace_csv(res, sc.robot))]
    if _refined(res):
        files.append(write_text(out / BOUNDARY, "x_m,y_m\n" + "".join(f"{x!r},{y!r}\n" for x, y in sorted(res.boundary))))
    files.append(write_json(out / "workspace.json", workspace_metadata(sc, res)))
    calls = figure_calls(sc, res, out)
    if jobs > 1 and len(calls) > 1:  # the maps draw to bytes in workers
        for call, png in zip(calls, pmap(_render, calls, jobs)):
            files.append(atomic_write(call[0], lambda tmp, b=png: tmp.write_bytes(b)))
    else:
        files += [getattr(plots, name)(*before, path, *after) for path, name, before, after in calls]
    return files


def _grid_text(res: WorkspaceResult) -> str:
    g = res.grid
    box = " × ".join(f"{a} ∈ [{lo:g}, {hi:g}] m" for a, (lo, hi, _) in zip(AXES, g.axes))
    ori = "" if g.orientation is None else f", orientation {list(g.orientation)} deg"
    return f"Grid {box}{ori}, {' × '.join(map(str, g.shape))} = {res.points} targets; objective `{res.objective}`."


def workspace_markdown(sc: Scenario, res: WorkspaceResult, level: int = 1) -> str:
    """The report's workspace section: the grid, the verdicts' counts and what they mean, the
    reachable measure, Lambda* and tensions over the reached points, the straight-cable error, figures."""
    h = "#" * level
    c = res.counts
    finite = np.isfinite(res.required_lambda)
    reached = res.status == "reached"
    how = ("Each target: the required sag Λ* = min over exact solutions of max_i Λ_i (IPOPT, `max` objective, no "
           "sag bound), then the cables at Λ_max." if sc.robot.planar_point else
           "Each target: the required sag Λ* (the min-max Λ optimum without sag bound, found by multistart with "
           "continuation: a local optimum, not certified global in space), then the cables at Λ_max.")
    m = res.measure
    lines = [f"{h} {sc.name}: workspace at Λ_max = {res.lambda_max:g}\n",
             f"{_grid_text(res)} {how} A target is *reached* only after an independent re-evaluation of the "
             "equations puts the platform on it within tolerance.\n",
             "| quantity | value |", "|---|---|",
             f"| reached (all Λ_i ≤ Λ_max) | {c['reached']} |",
             f"| unreachable, needs a larger Λ_max | {int(np.sum((res.status == 'unreachable') & finite))} |",
             f"| unreachable for every Λ_max | {int(np.sum((res.status == 'unreachable') & ~finite))} |",
             f"| failed | {c['failed']} |",
             f"| reachable measure of the grid | {m.text(markdown=True) if m is not None else '— (a single point)'} |"]
    if _refined(res):
        lines += [(f"| reachable area, inside the refined boundary Λ* = Λ_max | {res.area:.5g} m² "
                   f"({100 * res.area_fraction:.2f}% of the {res.grid_area:.4g} m² grid box) |"
                   if res.grid_area > 0 else "| reachable area | — (the grid is a line or a point: no area) |"),
                  f"| boundary points (Λ* = Λ_max, to {res.boundary_tol:g} m along grid lines) | {len(res.boundary)} |"]
    if np.any(reached):
        lines += [f"| Λ* over reached targets | {np.nanmin(res.required_lambda[reached]):.5f} … "
                  f"{np.nanmax(res.required_lambda[reached]):.5f} |",
                  f"| largest tension at the platform | {np.nanmax(res.tension_end[reached]):.4g} N |",
                  f"| largest anchor tension | {np.nanmax(res.tension_anchor[reached]):.4g} N |"]
    if res.sag_error is not None:
        e = res.sag_error[reached & np.isfinite(res.sag_error)]
        lines.append(f"| position error of straight-cable lengths, reached targets (median / largest) | "
                     + (f"{np.median(e):.3g} / {np.max(e):.3g} m |" if e.size else "— (no straight-cable answer) |"))
    lines.append("")
    names = {"reachability": "reachability", "required_lambda": "required lambda", "tension_end": "tension at the platform",
             "tension_anchor": "tension at the anchor", "length": "stretched lengths", "sag_error": "what ignoring sag costs"}
    lines += [f"![{names[k]}]({v})\n" for k, v in MAPS.items() if k != "sag_error" or res.sag_error is not None]
    data = ", ".join(f"`{f}`" for f in workspace_files(sc) if f.endswith((".csv", ".json")))
    lines.append(f"Data: {data} (one row per target in `workspace.csv`). Run times are printed, and kept in "
                 f"`{TIMINGS}` (not committed).\n")
    return "\n".join(lines)


def write_workspace_report(sc: Scenario, res: WorkspaceResult, out: Path, jobs: int = 1) -> list[Path]:
    """The ``workspace`` command's folder: the files above, report.md and timings.json."""
    files = write_workspace_files(sc, res, out, jobs)
    files.append(write_text(Path(out) / "report.md", workspace_markdown(sc, res)))
    files.append(write_timings(out, {"workspace": workspace_timings(res)}))
    return files
