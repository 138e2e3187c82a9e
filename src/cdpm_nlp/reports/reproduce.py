"""The paper's reproduction, the section ``cdpm-nlp run`` (``reports.run``) adds for a scenario
with published values (``reference``): DK at the paper's Λ⁰, the paper's member of the IK solution
family, the smallest Λ_max, the cable mass per length identified from the published DK positions,
and the paper's tables (positions.csv, cables.csv), each compared with the published values."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from cdpm_nlp.direct.paper import DirectSolver, lengths_from_trial
from cdpm_nlp.io import write_text
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.model.scenario_types import Scenario
from cdpm_nlp.model.scenario import check_reference


REFERENCE_FILES = ("positions.csv", "cables.csv")  # added to `run`'s files where there are published values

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


def _f(x, nd=4):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.{nd}g}"


@dataclass
class Reproduction:
    """The paper's reproduction of a scenario with published values, computed before anything is
    written: its report section, its files, its figure panels, its run.json and timings entries."""

    markdown: list[str]
    writes: list[Callable[[], Path]]
    cases: list[dict]
    title: str
    lines: list[str]
    record: dict
    times: list[dict]
    ok: bool


def has_reference(sc: Scenario) -> bool:
    """Whether ``run`` adds the reproduction: published values of the paper's kind of robot, a planar
    point mass (the only one its DK at Λ⁰ and its tables describe)."""
    return sc.reference is not None and sc.robot.planar_point


def case_labels(sc: Scenario) -> list[str]:
    """The targets' labels: the paper's case letters where published, else their numbers from 1."""
    ref = _reference(sc) if has_reference(sc) else None
    if ref and "cases" in ref:
        return [str(v) for v in ref["cases"]]
    return [str(k + 1) for k in range(len(sc.targets))]


def reproduce(sc: Scenario, ik, results, out: Path, say: Callable[[str], None]) -> Reproduction:
    """The comparison with the published values ``sc.reference``: DK at the paper's Λ⁰, the smallest
    Λ_max (a 'max' solve), the paper's member of the solution family (the n−2 most slack cables'
    published Λ prescribed), the identified mass per length and the paper's tables. ``ik``: the
    scenario's ``InverseSolver``; ``results``: its answers at the targets."""
    robot, ref = sc.robot, _reference(sc)
    n, k_targets = robot.n, len(sc.targets)
    dk = DirectSolver(robot)
    lam0, lmax = sc.inverse.lambda0, sc.inverse.lambda_max
    labels = case_labels(sc)
    rows, cases, records, times, lines, ok = [], [], [], [], [], True
    if k_targets:
        say("DK at the paper's Λ⁰, IK max and IK with the paper's member...")
    for k, (t, res) in enumerate(zip((tg.position for tg in sc.targets), results)):
        d = dk.solve(lengths_from_trial(robot, t, lam0), trial=t)
        r_sum = res if res.objective == "sum" else ik.solve(t, objective="sum")
        r_max = ik.solve(t, objective="max")  # a one-off solve: scanned (global)
        lam = np.array(ref["Lambda"][k], dtype=float)
        # the n-2 most slack cables, by their number from 1 (the API's convention, as the CLI's)
        fixed = tuple((int(i) + 1, float(lam[i])) for i in sorted(np.argsort(-lam)[: n - 2]))
        fixed_res = ik.solve(t, fixed=fixed, lambda_max=math.inf, required=False)
        ik_draw = fixed_res if fixed_res.reached else r_sum
        note = "" if r_sum.reached else f"IK {r_sum.status.value}" + (
            " for every Λ_max" if r_sum.required_lambda is None else f" (needs Λ_max ≥ {r_sum.required_lambda:.3g})")
        cases.append({"label": labels[k], "target": t, "dk": d.cables if d.solved else None,
                      "ik": ik_draw.cables if ik_draw.reached else None, "note": note})
        records.append({"case": labels[k], "dk": d.to_dict(), "ik_sum": None if r_sum is res else _reproducible(r_sum.to_dict()),
                        "ik_max": _reproducible(r_max.to_dict()), "ik_fixed": _reproducible(fixed_res.to_dict())})
        times.append({"case": labels[k], "ik_max_s": r_max.solve_time, "ik_fixed_s": fixed_res.solve_time})
        rows.append((labels[k], t, d, r_sum, r_max, fixed_res))
        ok = ok and d.solved and r_sum.status.value != "failed"
        star = lambda_star(r_max)
        lines.append(
            f"case ({labels[k]}) target ({t[0]:g}, {t[1]:g}): DK at ({d.position[0]:.4f}, {d.position[1]:.4f}); "
            f"IK {r_sum.status.value}" + (f", Lambda* = {star:.5g}" if star is not None else f" ({r_sum.reason})"))
    md = ["## Reproduction of Ottaviano et al., Sect. 3\n",
          f"Robot: {n} cables, EA = {', '.join(f'{c.EA:g}' for c in robot.cables)} N, "
          f"m = {', '.join(f'{c.mass_per_length:g}' for c in robot.cables)} kg/m, M = {robot.mass:g} kg, "
          f"g = {robot.gravity:g} m/s². DK with Λ⁰ = {lam0:g}; IK with Λ_max = {lmax:g}.\n",
          "Every IK number below was re-evaluated independently (cable ends recomputed from H, V, L0; forces summed) "
          "and is shown only when the target is reached within 1e-9 m.\n"]
    say("identifying the cable mass per length from the published DK positions...")
    m_fit, rms = identify_mass_per_length(robot, [t.position for t in sc.targets], ref["x_D"], ref["y_D"], lam0)
    lines.append(f"identified mass per length m = {m_fit:.4g} kg/m (rms DK position error {rms:.2e} m)")
    md += ["### Identification of the cable mass per length\n",
           f"The paper does not print m. Fitting the DK positions at Λ⁰ = {lam0:g} to the published "
           f"x_D, y_D of {ref.get('table_positions', 'the table')} (least squares, golden section in log m) gives "
           f"**m = {m_fit:.4g} kg/m** (rms position error {rms:.1e} m, i.e. the published 4-digit rounding). "
           f"The scenario uses m = {robot.cables[0].mass_per_length:g} kg/m.\n"]
    pos_md, pos_csv = _positions_table(ref, rows, k_targets)
    cab_md, cab_csv = _cables_table(ref, rows, n)
    md += pos_md + cab_md
    writes = [lambda: write_text(out / "positions.csv", pos_csv), lambda: write_text(out / "cables.csv", cab_csv)]
    record = {"mass_per_length": {"identified_kg_per_m": m_fit, "rms_position_error_m": rms}, "targets": records}
    return Reproduction(md, writes, cases, f"{sc.name}: DK at Λ⁰ = {lam0:g} (blue) vs IK (red); chords dashed",
                        lines, record, times, ok)


def _positions_table(ref: dict, rows, k_targets: int) -> tuple[list[str], str]:
    md = [f"### {ref.get('table_positions', 'Positions')}: targets, DK and IK positions\n",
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
    md += ["", "Cases (a) lie on the vertical through the leftmost anchor: no cable lengths balance the horizontal "
           "forces there (see README, *Where the paper is wrong*), so the paper's residual of 1e-2 was not a "
           "solution; we report them unreachable for every Λ_max.\n"]
    return md, "\n".join(csv) + "\n"


def _cables_table(ref: dict, rows, n: int) -> tuple[list[str], str]:
    md = [f"### {ref.get('table_cables', 'Cables')}: tensions N_i [N] at the end-effector, stretched lengths L_i [m], aspect ratios Λ_i\n",
          "The inverse problem has an (n−2)-dimensional family of exact solutions; the paper's random search "
          "picked one. *ours (paper's member)* prescribes the n−2 most slack cables' Λ at the published values "
          "(marked *) and solves for the rest; *ours (min Σ Λ)* is this tool's default optimum.\n"]
    hdr = " | ".join([f"N{i + 1}" for i in range(n)] + [f"L{i + 1}" for i in range(n)] + [f"Λ{i + 1}" for i in range(n)])
    md += [f"| case | source | {hdr} |", "|---|---|" + "---|" * (3 * n)]
    csv = ["case,source," + ",".join([f"N_{i + 1}_N" for i in range(n)] + [f"L_{i + 1}_m" for i in range(n)]
                                     + [f"lambda_{i + 1}" for i in range(n)])]
    for k, (lab, t, d, r_sum, r_max, fx) in enumerate(rows):
        paper = list(ref["N"][k]) + list(ref["L"][k]) + list(ref["Lambda"][k])
        md.append(f"| ({lab}) | paper | " + " | ".join(f"{v:g}" for v in paper) + " |")
        csv.append(f"{lab},paper," + ",".join(f"{v:g}" for v in paper))
        for name, res in (("ours (paper's member)", fx), ("ours (min Σ Λ)", r_sum)):
            if res is not None and res.reached:
                fixed_idx = {i for i, _ in res.fixed}
                vals = ([f"{c.tension_end:.4f}" for c in res.cables] + [f"{c.length:.4f}" for c in res.cables] +
                        [f"{c.aspect_ratio:.4f}" + ("*" if i in fixed_idx else "")
                         for i, c in enumerate(res.cables, 1)])  # res.fixed: cable numbers from 1
                csv.append(f"{lab},{name.replace(',', ';')}," + ",".join(v.rstrip("*") for v in vals))
            else:
                vals = ["—"] * (3 * n)
                csv.append(f"{lab},{name}," + ",".join("" for _ in vals))
            md.append(f"| ({lab}) | {name} | " + " | ".join(vals) + " |")
    return md + [""], "\n".join(csv) + "\n"
