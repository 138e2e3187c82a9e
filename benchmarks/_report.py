"""The benchmark's goals (the issue's targets) and its printed report."""
from __future__ import annotations

import math

from _baseline import DE_BOUNDS, RS_CONFIGS
from _common import ERR_FLOOR_M, OBJECTIVES, SEED, STUDIES, X_RANGE, Y_RANGE

# Goals of the issue
GOAL_WARM_MS = 1.0
GOAL_COLD_MS = 5.0
GOAL_DK_MS = 0.5
GOAL_SWEEP_S = 3.0
GOAL_SWEEP_PPS = 1681 / 3.0  # 41x41 points in 3 s
GOAL_SPEEDUP = 100.0
GOAL_ERR_RATIO = 1e6
GOAL_COMMAND_S = 2.0  # `cdpm-nlp workspace scenarios/csa.yaml --jobs 2`, 41x41, end to end
GOAL_FIGURES_S = 0.4  # its five figures
GOAL_PATH_SPS = 2000.0  # samples/s of a planar path on one core (cdpm-nlp path's solve)


def fmt(v, spec=".3g"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def table(headers, rows) -> str:
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    line = lambda r: "  ".join(c.rjust(w) if k else c.ljust(w) for k, (c, w) in enumerate(zip(r, widths)))  # noqa: E731
    sep = "  ".join("-" * w for w in widths)
    return "\n".join([line(cells[0]), sep] + [line(r) for r in cells[1:]])


def goals(res: dict, sweep_key: str, full_grid: bool) -> list[dict]:
    out = []

    def add(name, value, goal, met):
        out.append({"name": name, "value": value, "goal": goal, "met": met})

    for st in STUDIES:
        for obj in OBJECTIVES:
            v = res["ik"][st][obj]["warm"]["median_ms"]
            add(f"IK warm median {st.upper()} {obj} [ms]", v, f"<= {GOAL_WARM_MS:g}", v <= GOAL_WARM_MS)
    for st in STUDIES:
        for obj in OBJECTIVES:
            v = res["ik"][st][obj]["cold"]["median_ms"]
            add(f"IK cold median {st.upper()} {obj} [ms]", v, f"<= {GOAL_COLD_MS:g}", v <= GOAL_COLD_MS)
    for st in STUDIES:
        v = res["dk"][st]["median_ms"]
        add(f"DK median {st.upper()} [ms]", v, f"<= {GOAL_DK_MS:g}", v <= GOAL_DK_MS)
    pa = res.get("paths")
    if pa:
        add("Path CSB 10 s circle at 100 Hz, as `cdpm-nlp path` solves it, one core [samples/s]",
            pa["path_command"]["median_samples_per_s"], f">= {GOAL_PATH_SPS:g}",
            pa["path_command"]["median_samples_per_s"] >= GOAL_PATH_SPS)
        add("Path, the same without the straight-cable comparison (--no-sag-cost) [samples/s]",
            pa["no_sag_cost"]["median_samples_per_s"], "context", None)
        if "python_chain" in pa:
            add("Path, the same by the Python chain alone (CDPM_NLP_TRACK=0) [samples/s]",
                pa["python_chain"]["median_samples_per_s"], "context", None)
        for key, label in (("ik_only", "the warm IK alone"), ("ik_only_no_global_scan", "the warm IK alone, no global scan")):
            if key in pa:
                add(f"Path, {label} [samples/s]", pa[key]["median_samples_per_s"], "context", None)
    sw = res["sweep"][sweep_key]["jobs2"]
    if full_grid:
        add("CSA 41x41 sweep wall, jobs 2 [s]", sw["wall_s"], f"<= {GOAL_SWEEP_S:g}", sw["wall_s"] <= GOAL_SWEEP_S)
    else:
        add("CSA 41x41 sweep wall, jobs 2 [s]", None, f"<= {GOAL_SWEEP_S:g} (not run in --quick)", None)
    add(f"CSA {sweep_key[4:]} sweep rate, jobs 2 [points/s]", sw["points_per_s"], f">= {GOAL_SWEEP_PPS:.0f}",
        sw["points_per_s"] >= GOAL_SWEEP_PPS)
    e2e = res.get("end_to_end", {}).get(sweep_key)
    if e2e:
        v = e2e["command"]["median_s"]
        if full_grid:
            add("CSA 41x41 workspace command end to end, jobs 2, median [s]", v, f"<= {GOAL_COMMAND_S:g}",
                v <= GOAL_COMMAND_S)
        else:
            add("CSA 41x41 workspace command end to end, jobs 2, median [s]", None,
                f"<= {GOAL_COMMAND_S:g} (not run in --quick)", None)
        f = e2e["figures"]["total_median_s"]
        add(f"CSA {sweep_key[4:]} workspace figures, five, in one process, median [s]", f, "context", None)
        f2 = e2e["figures"].get("jobs2_median_s")
        if f2 is not None:
            add(f"CSA {sweep_key[4:]} workspace figures, five, as `workspace --jobs 2` draws them, median [s]", f2,
                f"<= {GOAL_FIGURES_S:g}", f2 <= GOAL_FIGURES_S)
        imp = e2e["figures"]["matplotlib_import_s"]
        add("matplotlib import, once per command [s]", imp, "context", None)
    for st in STUDIES:
        b = res["baseline"][st]
        for key, label in (("random_search_defaults", "SciPy defaults"), ("random_search", "tuned")):
            sp = b[key]["median_s"] / b["ik_same_targets"]["median_s"]
            add(f"Speed-up IK cold vs random search ({label}) {st.upper()} [x]", sp, f">= {GOAL_SPEEDUP:g}",
                sp >= GOAL_SPEEDUP)
    for st in STUDIES:
        b = res["baseline"][st]
        ik_err = max(b["ik_same_targets"]["median_max_end_error_m"], ERR_FLOOR_M)
        ratio = b["random_search_defaults"]["median_max_end_error_m"] / ik_err
        add(f"End-error ratio random search (SciPy defaults) / IK {st.upper()} [x]", ratio,
            f">= {GOAL_ERR_RATIO:g}", ratio >= GOAL_ERR_RATIO)
        # context, not goals: the tuned search reaches rounding level too (a ratio near 1 is all
        # there is to find), and the search given only the IK's time
        for key, label in (("random_search", "tuned"), ("random_search_equal_time", "at the IK's time")):
            ratio = b[key]["median_max_end_error_m"] / ik_err
            add(f"End-error ratio random search ({label}) / IK {st.upper()} [x]", ratio, "context", None)
    return out


def report(res: dict, sweep_key: str) -> str:
    m = res["machine"]
    s = [f"cdpm_nlp benchmarks ({m['mode']} run)  commit {m['git_commit']}{' (dirty)' if m['git_dirty'] else ''}",
         f"machine: {m['cpu_count']} CPUs ({m['cpu_model']}), {m['platform']}",
         f"python {m['python']}, casadi {m['casadi']}, numpy {m['numpy']}, scipy {m['scipy']}; "
         f"load average start {fmt(m['loadavg_start'][0], '.2f')}, end {fmt(m['loadavg_end'][0], '.2f')}; "
         f"total {m['total_s']:.0f} s; peak memory (RSS) {fmt(m['peak_rss_mb']['self'], '.0f')} MB, "
         f"largest worker {fmt(m['peak_rss_mb']['largest_child'], '.0f')} MB",
         f"noise probe (median DK solve, CSA (0.7, -1.3)): start {m['probe_dk_ms_start']:.3f} ms, "
         f"end {m['probe_dk_ms_end']:.3f} ms; CPU over the run: this benchmark {fmt(m['cpu'].get('own_cores'), '.2f')} "
         f"cores, other processes {fmt(m['cpu'].get('other_cores'), '.2f')} cores (of {m['cpu_count']})"]
    s.append("other processes' CPU use during each part [cores]: " + ", ".join(
        f"{k} {fmt(v.get('other_cores'), '.2f')}" for k, v in res["cpu_load"].items()))
    s.append("")
    ts = res["target_sets"]
    s.append("Targets: seeded (default_rng(%d)) uniform x in [%g, %g], y in [%g, %g], kept when reached "
             "(scenario IK defaults)" % (SEED, *X_RANGE, *Y_RANGE))
    s.append("  " + "; ".join(f"{k.upper()}: {v['n']} kept of {v['drawn']} drawn, NN path {v['path_length_m']:.2f} m "
                              f"(mean step {v['mean_step_m']:.3f} m)" for k, v in ts.items()))
    s += ["", "IK latency per target (InverseSolver.solve, required=False; warm = previous path target's result.warm: Newton fast path, IPOPT fallback)"]
    rows = []
    for st in STUDIES:
        for obj in OBJECTIVES:
            for mode in ("cold", "warm"):
                d = res["ik"][st][obj][mode]
                rows.append([st.upper(), obj, mode, d["n"], d["reached"], d["failed"], fmt(d["median_ms"], ".2f"),
                             fmt(d["p90_ms"], ".2f"), "/".join(fmt(v, ".2f") for v in d["pass_medians_ms"]),
                             fmt(d["median_iterations"], ".0f")])
    s.append(table(["case", "obj", "start", "n (all passes)", "reached", "failed", "median ms", "p90 ms",
                    "pass medians ms", "med iters"], rows))
    s.append("  reached/failed: in the last pass")
    tr = res["trajectory"][STUDIES[0]]
    s += ["", f"IK along a smooth path (circle r = {tr['radius_m']} m around {tuple(tr['centre'])}, "
              f"{tr['step_m'] * 1e3:g} mm steps, {tr['points']} points; warm = previous point's result)"]
    rows = []
    for st in STUDIES:
        for obj in OBJECTIVES:
            d = res["trajectory"][st][obj]
            rows.append([st.upper(), obj, d["n"], d["reached"], d["failed"], d["newton_fast_path"],
                         fmt(d["median_ms"], ".3f"), fmt(d["p90_ms"], ".3f"),
                         "/".join(fmt(v, ".3f") for v in d["pass_medians_ms"]), fmt(d["median_iterations"], ".0f")])
    s.append(table(["case", "obj", "n (all passes)", "reached", "failed", "newton", "median ms", "p90 ms",
                    "pass medians ms", "med iters"], rows))
    s += ["", "DK latency per solve (DirectSolver.solve, L0 = 1.01 * chords, trial = target)"]
    rows = [[st.upper(), d["n"], d["solved"], fmt(d["median_ms"], ".3f"), fmt(d["p90_ms"], ".3f"),
             "/".join(fmt(v, ".3f") for v in d["pass_medians_ms"]), fmt(d["median_iterations"], ".0f")]
            for st, d in res["dk"].items()]
    s.append(table(["case", "n (all passes)", "solved", "median ms", "p90 ms", "pass medians ms", "med iters"], rows))
    pa = res.get("paths")
    if pa:
        p = pa["path"]
        s += ["", f"Path for winch control ({pa['scenario']}: circle r = {p['radius']} m around {tuple(p['centre'])}, "
                  f"{p['speed']} m/s, {p['rate_hz']:g} Hz, {p['samples']} samples over {p['duration_s']:.2f} s; "
                  "path_solve.solve_path on one core: warm chain, exact rates, branch check)"]
        rows = []
        for key, label in (("path_command", "as cdpm-nlp path (with sag cost)"), ("no_sag_cost", "--no-sag-cost"),
                           ("python_chain", "Python chain alone (CDPM_NLP_TRACK=0)"),
                           ("no_sag_cost_local", "--no-sag-cost, local solves only (global_search: never)")):
            if key not in pa:
                continue
            d = pa[key]
            rows.append([label, fmt(d["median_samples_per_s"], ".0f"), fmt(d["best_samples_per_s"], ".0f"),
                         fmt(d["sample_median_ms"], ".2f"), fmt(d["sample_p90_ms"], ".2f"), d["slow_samples_over_5ms"],
                         d["reached"], d["flagged_steps"], d["newton_fast_path"], d.get("c_step_samples", "")])
        for key, label in (("ik_only", "warm IK alone"), ("ik_only_no_global_scan", "warm IK alone, no global scan")):
            if key in pa:
                d = pa[key]
                rows.append([label, fmt(d["median_samples_per_s"], ".0f"), fmt(d["best_samples_per_s"], ".0f"),
                             fmt(d["solve_median_ms"], ".2f"), fmt(d["solve_p90_ms"], ".2f"), "", "", "", "", ""])
        s.append(table(["variant", "samples/s (median)", "best", "median ms", "p90 ms", "> 5 ms", "reached",
                        "flagged", "newton", "C step"], rows))
        if "ik_only" in pa:
            s.append(f"  exact rates (sensitivity.length_rates) per sample, median: {pa['ik_only']['rates_median_ms']:.3f} ms "
                     "(in the first two rows, not in the IK-alone rows)")
        if "write_report_s" in pa:
            s.append(f"  writing path.csv, path.json, five figures and report.md: {pa['write_report_s']:.2f} s")
    s += ["", f"Workspace sweep CSA {sweep_key[4:]} (workspace.sweep, incl. boundary refinement)"]
    rows = []
    for jk, d in res["sweep"][sweep_key].items():
        c = d["counts"]
        rows.append([jk, d["points"], fmt(d["wall_s"], ".2f"), fmt(d["boundary_s"], ".2f"),
                     fmt(d["points_per_s"], ".0f"), c["reached"], c["unreachable"], c["failed"],
                     fmt(d["cpu"].get("own_cores"), ".2f"), fmt(d["cpu"].get("other_cores"), ".2f")])
    s.append(table(["jobs", "points", "wall s", "boundary s", "points/s", "reached", "unreach", "failed",
                    "own cores", "other cores"], rows))
    e2e = res.get("end_to_end", {}).get(sweep_key)
    if e2e:
        c, f = e2e["command"], e2e["figures"]
        sw = [v for v in c["sweep_wall_s"] if v is not None]
        s += ["", f"Workspace command end to end: {c['command']} ({c['runs']} run(s))",
              f"  wall {', '.join(fmt(v, '.2f') for v in c['wall_s'])} s: best {fmt(c['best_s'], '.2f')} s, "
              f"median {fmt(c['median_s'], '.2f')} s; its sweep {', '.join(fmt(v, '.2f') for v in sw) or '-'} s; "
              f"outside the sweep (start, imports, workers, files, figures) median "
              f"{fmt(c['outside_sweep_median_s'], '.2f')} s",
              f"  figures (five, in this process, {f['passes']} warm pass(es)): median "
              f"{fmt(f['total_median_s'], '.3f')} s, best {fmt(f['total_best_s'], '.3f')} s; first pass "
              f"{fmt(f['first_pass_s'], '.3f')} s; matplotlib import {fmt(f['matplotlib_import_s'], '.3f')} s",
              "  per figure (median s): " + ", ".join(f"{k} {fmt(v, '.3f')}"
                                                      for k, v in f["per_figure_median_s"].items())]
    b0 = res["baseline"][STUDIES[0]]
    dd, dt = b0["random_search_defaults"]["settings"], b0["random_search"]["settings"]
    s += ["", f"Paper's approach (Eq. 6 residual, 2n+2 scaled rows) on {b0['targets']}",
          f"  random search = differential_evolution({dd['strategy']}, popsize {dd['popsize']}, vectorized, "
          f"polish off), bounds: {DE_BOUNDS}",
          f"    SciPy defaults: recombination {dd['recombination']}, tol {dd['tol']}, maxiter {dd['maxiter']}; "
          f"tuned: recombination {dt['recombination']}, tol {dt['tol']}, maxiter {dt['maxiter']}; "
          "IK's time: tuned, halted by a callback at the IK's cold time for the target",
          "  least squares = least_squares(trf, ftol=xtol=gtol=1e-15, analytic Jacobian) from the DK start "
          "('lm' needs rows >= unknowns, but 2n+2 < 3n for n >= 3)"]
    rows = []
    methods = (*RS_CONFIGS, ("least_squares", "least squares"))
    for st in STUDIES:
        b = res["baseline"][st]
        for key, label in methods:
            d = b[key]
            rows.append([st.upper(), label, d["n_targets"], fmt(d["median_s"] * 1e3, ".2f"),
                         fmt(d["median_max_end_error_m"], ".2e"), fmt(d["max_max_end_error_m"], ".2e"),
                         fmt(d["median_equilibrium_error_N"], ".1e"), fmt(d["median_residual_norm"], ".1e"),
                         fmt(d["median_nfev"], ".0f")])
        d = b["ik_same_targets"]
        rows.append([st.upper(), "IK cold (sum)", b["n_targets"], fmt(d["median_s"] * 1e3, ".2f"),
                     fmt(d["median_max_end_error_m"], ".2e"), fmt(d["max_max_end_error_m"], ".2e"), "-", "-", "-"])
    s.append(table(["case", "method", "targets", "median ms", "med max end err m", "max max end err m",
                    "med eq err N", "med |res|", "med nfev"], rows))
    for key, label in methods:
        s.append(f"  {label} solutions with every Lambda_i <= Lambda_max: " + ", ".join(
            f"{st.upper()} {res['baseline'][st][key]['n_within_lambda_max']}/{res['baseline'][st]['n_targets']}"
            for st in STUDIES))
    s.append("  (Eq. 6 has an (n-2)-dimensional family of exact solutions and no sag bound or objective: the baselines "
             "land on some member of it,")
    s.append("   not on the sag-optimal one; the IK's own solution lies inside the random-search box for " + ", ".join(
        f"{st.upper()} {res['baseline'][st]['random_search']['n_ik_solution_in_bounds']}/{res['baseline'][st]['n_targets']}"
        for st in STUDIES) + " targets)")
    s.append("  nfev = residual evaluations (population members for the random search; function calls for least squares)")
    s += ["", "Lower bound: one evaluation of the Eq. 6 residual + Jacobian (CasADi SX Function of cable.end_point)"]
    rows = []
    for st in STUDIES:
        lb = res["lower_bound"][st]
        for key, kk, label in (("residual_jacobian_us", "ik_solve_equivalents", "Python call"),
                               ("residual_jacobian_in_c_us", "ik_solve_equivalents_in_c", "in C (map)")):
            k = lb[kk]
            rows.append([st.upper(), f"{lb['rows']}x{lb['unknowns']}", label, fmt(lb[key], ".3g"),
                         fmt(k["sum"]["cold"], ".0f"), fmt(k["sum"]["warm"], ".0f"),
                         fmt(k["max"]["cold"], ".0f"), fmt(k["max"]["warm"], ".0f")])
        k3 = lb["literal_3n"]
        rows.append([st.upper(), f"{k3['rows']}x{lb['unknowns']}", "Python call, paper's 3n rows",
                     fmt(k3["residual_jacobian_us"], ".3g"), "", "", "", ""])
        rows.append([st.upper(), f"{k3['rows']}x{lb['unknowns']}", "in C (map), paper's 3n rows",
                     fmt(k3["residual_jacobian_in_c_us"], ".3g"), "", "", "", ""])
    s.append(table(["case", "J size", "how", "us/eval", "K sum cold", "K sum warm", "K max cold", "K max warm"], rows))
    s.append("  K = IK median / (residual+Jacobian time): one IK solve costs K such evaluations")
    s += ["", "Goals of the issue"]
    rows = [[g["name"], fmt(g["value"], ".4g"), g["goal"],
             ("info" if g["goal"] == "context" else "n/a") if g["met"] is None else ("PASS" if g["met"] else "MISS")]
            for g in res["targets"]]
    s.append(table(["goal", "value", "target", "result"], rows))
    return "\n".join(s)
