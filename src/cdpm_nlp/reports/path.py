"""Path outputs of every robot kind: path.csv, path.json, the figures, report.md and timings.json
(all written atomically); the targets.csv of ``ik --targets`` and of ``run``. A rigid platform's
rows carry its angles [deg] after the position; path.json its dimension and platform.

Column names are generated from the position axes (``model.paths.PLANAR_AXES``: x, y in m) and the cable
count, so a spatial or rigid-body extension adds columns without changing these functions. Every
header carries its unit (``t_s``, ``x_m``, ``L0_1_m``, ``dL0dt_1_m_per_s``, ``tension_end_1_N``;
``lambda_i`` is dimensionless). Rows of samples that were not reached keep their time, position
and status, with every other number empty. The report files hold only what a rerun reproduces;
wall times go to timings.json (as for the workspace report).
"""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from cdpm_nlp.io import write_json, write_text
from cdpm_nlp.model.rotations import path_degrees, wrapped_degrees
from cdpm_nlp.paths.run import BRANCH_RULE, CONFIGURATIONS, JUMP_FACTOR, JUMP_FLOOR_M, PathRun, PointsRun
from cdpm_nlp.model.offsets import has_offsets
from cdpm_nlp.model.scenario_types import Scenario
from cdpm_nlp.reports.timings import TIMINGS, csv_cell, versions, write_timings

FIGURES = {
    "lengths": "path_lengths.png",
    "rates": "path_rates.png",
    "tensions": "path_tensions.png",
    "lambda": "path_lambda.png",
    "robot": "path_robot.png",
}
PATH_FILES = ("path.csv", "path.json", "report.md", *FIGURES.values())


def columns(n: int, axes, *, time: bool = True, rates: bool = True, sag: bool = True, jump: bool = True,
            required: bool = False, commanded: bool = False) -> list[str]:
    """The CSV header: t_s, the position axes with their units, per cable i from 1 L0_i_m,
    (``commanded``: the winch's L_cmd_i_m = L0 - length_offset, ``model.offsets``)
    dL0dt_i_m_per_s, tension_end_i_N, tension_anchor_i_N, lambda_i; then sag_error_m,
    required_lambda, status, branch_jump (each optional as flagged)."""
    cols = (["t_s"] if time else []) + [f"{a}_{_unit(u)}" for a, u in axes]
    for i in range(1, n + 1):
        cols.append(f"L0_{i}_m")
        if commanded:
            cols.append(f"L_cmd_{i}_m")
        if rates:
            cols.append(f"dL0dt_{i}_m_per_s")
        cols += [f"tension_end_{i}_N", f"tension_anchor_{i}_N", f"lambda_{i}"]
    if sag:
        cols.append("sag_error_m")
    if required:
        cols.append("required_lambda")
    cols.append("status")
    if jump:
        cols.append("branch_jump")
    return cols


def _unit(u: str) -> str:
    return u.replace("/", "_per_")


def _rows(run: PointsRun, axes, t=None, rate=None, jump=None, required: bool = False, robot=None) -> str:
    """The CSV text; with a ``robot`` whose cables have length offsets, the commanded lengths too."""
    from cdpm_nlp.model.offsets import has_offsets, offsets

    sag = run.sag_error is not None
    off = offsets(robot) if robot is not None and has_offsets(robot) else None
    lines = [",".join(columns(run.n, axes, time=t is not None, rates=rate is not None, sag=sag,
                              jump=jump is not None, required=required, commanded=off is not None))]
    for k in range(run.status.size):
        ok = run.status[k] == "reached"
        row = [] if t is None else [csv_cell(t[k])]
        row += [csv_cell(v) for v in run.position[k]]
        for i in range(run.n):
            row.append(csv_cell(run.L0[k, i]) if ok else "")
            if off is not None:
                row.append(csv_cell(run.L0[k, i] - off[i]) if ok else "")
            if rate is not None:
                row.append(csv_cell(rate[k, i]) if ok else "")
            row += [csv_cell(run.tension_end[k, i]), csv_cell(run.tension_anchor[k, i]), csv_cell(run.lam[k, i])] if ok \
                else ["", "", ""]
        if sag:
            row.append(csv_cell(run.sag_error[k]) if ok else "")
        if required:  # the smallest Lambda_max found to reach a target not reached (empty: none)
            row.append("" if ok else csv_cell(run.required_lambda[k]))
        row.append(str(run.status[k]))
        if jump is not None:
            row.append(str(int(jump[k])))
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def path_csv(run: PathRun, robot=None) -> str:
    return _rows(run, run.samples.axes, t=run.t, rate=run.rate, jump=run.branch_jump, robot=robot)


def targets_csv(run: PointsRun, axes, robot=None) -> str:
    """One row per target: path.csv's columns without t_s, the rates and branch_jump (there is no
    step between independent targets), with the required_lambda of a target not reached."""
    return _rows(run, axes, required=True, robot=robot)


def _lm(v: float):
    return None if math.isinf(v) else v


def path_metadata(sc: Scenario, run: PathRun) -> dict:
    """path.json: the path, settings, pinned versions and the summary (nothing that varies per run)."""
    s = run.samples
    prof = run.spec.profile() if run.spec is not None else None
    inv = sc.inverse
    return {
        "scenario": sc.name,
        "path": {"name": run.name, "source": run.source,
                 "spec": run.spec.to_dict() if run.spec is not None else None,
                 "length_m": prof.length if prof is not None else s.length,
                 "duration_s": float(s.t[-1] - s.t[0]) if len(s) else 0.0,
                 "peak_speed_m_per_s": prof.peak if prof is not None else None,
                 "profile": None if prof is None else ("triangular" if prof.triangular else "trapezoidal"),
                 "samples": len(s),
                 "velocities": "exact, from the trapezoidal profile" if s.velocity_exact
                 else "estimated from the samples (three-point differences)"},
        "settings": {"objective": run.objective, "lambda_max": _lm(run.lambda_max), "rate_hz": run.rate_hz,
                     "sag_cost": run.sag_error is not None, "fixed": {str(i): v for i, v in inv.fixed},
                     "min_tension_ratio": inv.min_tension_ratio, "max_strain": inv.max_strain,
                     "global_search": inv.global_search,
                     "warm_start": "each sample from the previous sample's answer (cold after a sample not reached)",
                     "branch_rule": BRANCH_RULE, "jump_floor_m": JUMP_FLOOR_M, "jump_factor": JUMP_FACTOR},
        "versions": versions(),
        "columns": columns(run.n, s.axes, sag=run.sag_error is not None, commanded=has_offsets(sc.robot)),
        "summary": run.summary(),
    }


def path_timings(run: PointsRun) -> dict:
    st = run.sample_time
    k = int(st.size)
    return {"wall_s": run.wall_time, "samples": k,
            "samples_per_s": k / run.wall_time if run.wall_time > 0 else None,
            "sample_median_ms": float(np.median(st)) * 1e3 if k else None,
            "sample_p90_ms": float(np.percentile(st, 90)) * 1e3 if k else None,
            "sample_max_ms": float(np.max(st)) * 1e3 if k else None,
            "newton_fast_path": sum(m in ("newton", "c-newton") for m in run.method)}


def spans(t: np.ndarray, stretches: list[dict]) -> list[tuple[float, float, str]]:
    """The time spans [s] to shade for stretches not reached: from half-way to the sample before to
    half-way to the sample after (the path is not followed in between)."""
    out = []
    K = t.size
    for s in stretches:
        k, j = s["first_sample"], s["last_sample"]
        lo = t[k] - 0.5 * (t[k] - t[k - 1]) if k > 0 else t[k]
        hi = t[j] + 0.5 * (t[j + 1] - t[j]) if j + 1 < K else t[j]
        out.append((float(lo), float(hi), s["status"]))
    return out


def write_path_figures(sc: Scenario, run: PathRun, out: Path) -> list[Path]:
    """The four time figures and the path over the robot with the cables at a few samples."""
    from cdpm_nlp import plots

    out = Path(out)
    sh = spans(run.t, run.stretches())
    title = f"{sc.name}: path {run.name}"
    files = [plots.path_lengths_figure(run.t, run.L0, sh, out / FIGURES["lengths"], title),
             plots.path_rates_figure(run.t, run.rate, sh, out / FIGURES["rates"], title,
                                     [run.t[f["sample"]] for f in run.flagged]),
             plots.path_tensions_figure(run.t, run.tension_end, run.tension_anchor, sh, out / FIGURES["tensions"],
                                        title),
             plots.path_lambda_figure(run.t, run.lam, run.lambda_max, sh, out / FIGURES["lambda"], title)]
    configs = _shown(sc.robot, run)
    files.append(plots.path_robot_figure(sc.robot, run.position, run.reached, configs, out / FIGURES["robot"],
                                         f"{title}: the path over the robot, cables at {len(configs)} samples"))
    return files


def _shown(robot, run: PathRun) -> list[tuple[float, tuple]]:
    """(t [s], (h, V, L0)) of the samples whose cables the path figure draws: a planar point mass's
    from the run's arrays (``_configurations``), a body run's from the answers it kept (``shown``)."""
    from cdpm_nlp.plots.robot import cable_arrays

    if robot.planar_point:
        return [(float(run.t[k]), (run.H[k], run.V[k], run.L0[k])) for k in _configurations(run)]
    out = []
    for res in run.shown or []:
        k = int(np.argmin(np.linalg.norm(run.position - np.asarray(res.target, dtype=float), axis=1)))
        out.append((float(run.t[k]), cable_arrays(robot, res.cables)))
    return out


def _configurations(run: PathRun) -> np.ndarray:
    """Up to CONFIGURATIONS reached samples, evenly spread; on a closed path the end (where the
    start is) is left out."""
    ok = np.flatnonzero(run.reached)
    if not ok.size:
        return ok
    closed = ok.size > 1 and np.array_equal(run.position[ok[0]], run.position[ok[-1]])
    m = min(CONFIGURATIONS, ok.size - closed)
    idx = np.linspace(0, ok.size - 1, m + closed)[:m] if closed else np.linspace(0, ok.size - 1, m)
    return ok[np.unique(np.round(idx).astype(int))]


def _g(v, spec=".6g", unit="") -> str:
    return "—" if v is None else f"{v:{spec}}{unit}"


def path_markdown(sc: Scenario, run: PathRun, m: dict | None = None) -> str:
    """report.md from path.json's data ``m`` (default: ``path_metadata``)."""
    m = path_metadata(sc, run) if m is None else m
    p, st, sm = m["path"], m["settings"], m["summary"]
    where = (f"from the scenario's `paths:`: {run.spec.describe()}; trapezoidal speed profile along the arc length "
             f"(speed ≤ {run.spec.speed:g} m/s, acceleration ≤ {run.spec.acceleration:g} m/s², "
             f"{p['profile']}, peak {p['peak_speed_m_per_s']:.6g} m/s), sampled at {run.rate_hz:g} Hz with the last "
             f"sample exactly at the end" if run.spec is not None
             else f"from the CSV file `{run.source}` (its own times; velocities {p['velocities']})")
    lm = "∞" if math.isinf(run.lambda_max) else f"{run.lambda_max:g}"
    lines = [f"# {sc.name}: path {run.name}\n",
             f"Path {where}. Length {p['length_m']:.6g} m, duration {p['duration_s']:.6g} s, {p['samples']} samples.\n",
             f"Settings: objective `{run.objective}`, Λ_max = {lm}, straight-cable comparison "
             f"{'on' if st['sag_cost'] else 'off (--no-sag-cost)'}. Each sample is solved from the previous "
             "sample's answer (the Newton fast path; cold after a sample that was not reached), verified "
             "independently like every answer of this tool (cable ends within 1e-9 m of the target). The rates "
             "dL0/dt are exact (" + st.get("rates", "implicit function theorem on the certified optimum, "
                                            "`inverse.rates.length_rates`") + ").\n",
             "| quantity | value |", "|---|---|",
             f"| samples | {sm['samples']} |", f"| reached | {sm['reached']} |",
             f"| unreachable | {sm['unreachable']} |", f"| failed | {sm['failed']} |",
             f"| reached, verified but optimality not certified | {sm['reached_not_certified_optimal']} |",
             f"| stretches not reached | {len(sm['stretches'])} |",
             f"| steps checked for a branch jump (unchecked: no rate defined) | {sm['checked_steps']} "
             f"({sm['unchecked_steps']}) |",
             f"| steps re-walked in substeps and found connected | {sm.get('joined_steps', 0)} |",
             f"| unavoidable jumps of the optimum | {len(sm.get('jumps') or [])} |",
             f"| flagged steps (possible branch jumps) | {len(sm['flagged_steps'])} |",
             f"| largest \\|dL0/dt\\| | {_g(sm['max_abs_dL0dt_m_per_s'], '.6g', ' m/s')} |",
             f"| largest tension (either end) | {_g(sm['max_tension_N'], '.6g', ' N')} |",
             f"| largest Λ_i | {_g(sm['max_lambda'], '.6g')} |"]
    gaps = (sm.get("sag_error_missing") or []) if st["sag_cost"] else []
    if st["sag_cost"]:
        lines.append(f"| largest position error of straight-cable lengths | {_g(sm['max_sag_error_m'], '.3g', ' m')} |")
    if gaps:
        lines.append(f"| reached samples without a straight-cable comparison | {sum(g['samples'] for g in gaps)} |")
        lines += ["", "Reached samples whose `sag_error_m` is empty (the straight-cable model has no answer there):\n"]
        lines += [f"- {g['samples']} samples, the first at t = {g['first_t_s']:.6g} s: "
                  + " ".join(str(g["reason"]).split()) for g in gaps]
    lines += ["", "## Stretches not reached\n"]
    if sm["stretches"]:
        lines += ["| status | from t [s] | to t [s] | samples | largest Λ* needed | reason |", "|---|---|---|---|---|---|"]
        for s in sm["stretches"]:
            req = "—" if s["largest_required_lambda"] is None else f"{s['largest_required_lambda']:.6g}"
            reason = " ".join(str(s["reason"]).split()).replace("|", "\\|")
            lines.append(f"| {s['status']} | {s['start_t_s']:.6g} | {s['end_t_s']:.6g} | {s['samples']} | {req} | "
                         f"{reason} |")
        lines.append("\nTheir rows in `path.csv` keep time, position and status, with the other numbers empty.")
    else:
        lines.append("None: every sample was reached.")
    lines += ["", "## Branch check\n",
              f"Rule: {BRANCH_RULE}. A kink of L0(t) inside a step (a bound becoming active, a corner) leaves at "
              f"most |Δr| dt / 2; a jump of the solution between branches of the family is not explained by the "
              f"pose change.\n"]
    jumps = sm.get("jumps") or []
    lines.append("A step the rule does not call smooth, or with a rate undefined, is re-walked in substeps "
                 "(`paths.seams`): connected (counted above; its samples are the optimum's continuation), or an "
                 "unavoidable jump of the optimum, listed here with where it happens, its size and the winch "
                 "rate it needs to be made within the step.\n")
    if jumps:
        lines += ["| step [s] | located within t [s] | cable | jump ΔL0 [m] | required rate [m/s] | why |",
                  "|---|---|---|---|---|---|"]
        for jp in jumps[:50]:
            for j, c in enumerate(jp["cables"]):
                lines.append(f"| {jp['from_t_s']:.6g} → {jp['to_t_s']:.6g} | {jp['at_t_s'][0]:.6g} – "
                             f"{jp['at_t_s'][1]:.6g} | {c} | {jp['jump_m'][j]:.4g} | "
                             f"{jp['required_rate_m_per_s'][j]:.4g} | {jp['reason']} |")
        if len(jumps) > 50:
            lines.append(f"\n… and {len(jumps) - 50} more (all in `path.json`).")
        lines.append("")
    fl = [f for f in sm["flagged_steps"] if not f.get("unavoidable")]
    if fl:
        lines += ["| step to t [s] | cable | ΔL0 [m] | predicted [m] | residual [m] | tolerance [m] |",
                  "|---|---|---|---|---|---|"]
        for f in fl[:50]:
            for j, c in enumerate(f["cables"]):
                lines.append(f"| {f['from_t_s']:.6g} → {f['to_t_s']:.6g} | {c} | {f['dL0_m'][j]:.3e} | "
                             f"{f['predicted_dL0_m'][j]:.3e} | {f['residual_m'][j]:.3e} | {f['tolerance_m'][j]:.1e} |")
        if len(fl) > 50:
            lines.append(f"\n… and {len(fl) - 50} more (all in `path.json`; `branch_jump` = 1 in `path.csv`).")
    elif not jumps:
        lines.append("No step flagged.")
    lines += ["", "## Figures\n",
              f"![unstretched lengths]({FIGURES['lengths']})\n", f"![length rates]({FIGURES['rates']})\n",
              f"![tensions]({FIGURES['tensions']})\n", f"![aspect ratios]({FIGURES['lambda']})\n",
              f"![the path over the robot]({FIGURES['robot']})\n",
              "Data: `path.csv` (one row per sample, units in the header), `path.json` (settings, versions, summary). "
              f"Run times are kept in `{TIMINGS}` (not part of the reproducible report).\n"]
    return "\n".join(lines)


def write_path_report(sc: Scenario, run: PathRun, out: Path, *, csv=path_csv, metadata=path_metadata) -> list[Path]:
    """The `path` command's folder: path.csv, path.json, the five figures, report.md, timings.json
    (``csv`` and ``metadata``: the body robots' versions, see ``reports.path``)."""
    out = Path(out)
    meta = metadata(sc, run)
    text = csv(run) if csv is not path_csv else path_csv(run, sc.robot)
    files = [write_text(out / "path.csv", text), write_json(out / "path.json", meta)]
    files += write_path_figures(sc, run, out)
    files.append(write_text(out / "report.md", path_markdown(sc, run, meta)))
    files.append(write_timings(out, {"path": path_timings(run)}))
    return files


# ------------------------------------------------- spatial robots and rigid platforms (``paths.pose``)
ANGLE_AXES = {2: (("theta", "deg"),), 3: (("roll", "deg"), ("pitch", "deg"), ("yaw", "deg"))}


def _angle_axes(robot) -> tuple:
    return ANGLE_AXES[robot.dim] if robot.rigid else ()


def body_path_csv(robot, run) -> str:
    """path.csv: t_s, the position, the platform's angles [deg] (rigid), then the planar columns."""
    axes = tuple(run.samples.axes) + _angle_axes(robot)
    view = run
    if robot.rigid:
        view = replace(run, position=np.hstack([run.position, path_degrees(run.angles)]))
    return _rows(view, axes, t=run.t, rate=run.rate, jump=run.branch_jump, robot=robot)


def body_targets_csv(robot, run) -> str:
    """targets.csv: the position, the platform's angles [deg] (rigid), then the planar columns (one
    row per target, as the planar point mass's targets.csv and path.csv without the time columns)."""
    axes = tuple(("xyz"[k], "m") for k in range(robot.dim)) + _angle_axes(robot)
    view = run
    if robot.rigid:
        deg = np.array([wrapped_degrees(a) if np.all(np.isfinite(a)) else [np.nan] * a.size for a in run.angles])
        view = replace(run, position=np.hstack([run.position, deg.reshape(run.angles.shape)]))
    return _rows(view, axes, required=True, robot=robot)


def body_path_metadata(sc, run) -> dict:
    r = sc.robot
    m = path_metadata(sc, run)
    m.update(dimension=r.dim, platform=r.platform,
             columns=columns(run.n, tuple(run.samples.axes) + _angle_axes(r), sag=run.sag_error is not None,
                             commanded=has_offsets(r)),
             orientation=None if not r.rigid else ("free: found by the solver (from equilibrium or "
                                                   "--free-orientation)" if run.free else "commanded"))
    m["settings"]["rates"] = "implicit function theorem on the certified optimum, `inverse.pose_rates.pose_rates`"
    return m


def write_body_path_report(sc, run, out: Path) -> list[Path]:
    return write_path_report(sc, run, out, csv=lambda r: body_path_csv(sc.robot, r), metadata=body_path_metadata)

