"""The C export for a controller (``cdpm-nlp export``): the compiled step per sample on CSB, and
(``bench_export_body``) on the spatial 8-cable robot CoGiRo (a circle of radius 0.5 m around
(0, 0, 2) m at orientation zero, the same step lengths and runs).

The export (objective sum, the scenario's sag bound) is compiled with the system C compiler
(``cc -O2 -std=c99``) together with a small driver that steps 10,000 times along a circle of radius
0.15 m around (0.9, -1.3) (inside the workspace, off every anchor's vertical; the active set stays
the same all along) and prints the time per sample: wall clock (CLOCK_MONOTONIC) and this
process's CPU time (CLOCK_PROCESS_CPUTIME_ID, which leaves out the time other processes held the
core). Two step lengths: 0.1 mm (1 kHz at 0.1 m/s) and 1 mm (1 kHz at 1 m/s). Median of 3 runs each.
"""
from __future__ import annotations

import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from cdpm_nlp.export import build as export

GOAL_US = 20.0  # per sample, CSB (the goal)
CIRCLE = dict(centre=(0.9, -1.3), radius=0.15)
SAMPLES = 10_000
STEPS_M = (1e-4, 1e-3)
FLAGS = ("-O2", "-std=c99")

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "@P@.h"
#define NS @NS@
#define NQ @NQ@ /* a target's (planar point mass) or a pose's entries */

static double elapsed(struct timespec a, struct timespec b) { return (b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec); }

int main(int argc, char **argv) {
  static double tg[NS + 1][NQ];
  double cx, cy, r, step, L0[@M@_N], te[@M@_N], ta[@M@_N];
  struct timespec w0, w1, c0, c1;
  long its = 0;
  int k, failed = 0;
  @P@_state s;
  if (argc != 5) return 2;
  cx = atof(argv[1]); cy = atof(argv[2]); r = atof(argv[3]); step = atof(argv[4]);
  @P@_init(&s);
  for (k = 0; k <= NS; ++k) { /* from the export's start (cx + r, cy, ...), counter-clockwise */
    memcpy(tg[k], @START@, sizeof tg[k]);
    tg[k][0] = cx + r * cos(k * step / r);
    tg[k][1] = cy + r * sin(k * step / r);
  }
  for (k = 1; k <= 200 && k <= NS; ++k) @P@_step(tg[k], &s, L0, te, ta); /* warm-up: caches, branch predictors */
  @P@_init(&s);
  clock_gettime(CLOCK_MONOTONIC, &w0);
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
  for (k = 1; k <= NS; ++k) {
    if (@P@_step(tg[k], &s, L0, te, ta) != @M@_OK) { failed++; @P@_init(&s); }
    its += s.iterations;
  }
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
  clock_gettime(CLOCK_MONOTONIC, &w1);
  printf("%.1f %.1f %d %.4f\n", elapsed(w0, w1) / NS, elapsed(c0, c1) / NS, failed, (double)its / NS);
  return 0;
}
"""


BODY_GOAL_US = 100.0  # per sample, the spatial 8-cable scenario (the goal)
BODY_CIRCLE = dict(centre=(0.0, 0.0, 2.0), radius=0.5)

def _compiler() -> str | None:
    import os

    return shutil.which(os.environ.get("CDPM_NLP_CC") or os.environ.get("CC") or "cc")


def bench_export(sc, runs: int = 3) -> dict:
    """ns per sample of the compiled step (median of ``runs`` runs per step length), or a note
    when no C compiler is found."""
    cx, cy = CIRCLE["centre"]
    r = CIRCLE["radius"]
    return _bench(sc, lambda: export.build_export(sc, objective="sum", start=(cx + r, cy)), "2", "s.target",
                  CIRCLE, GOAL_US, runs)


def bench_export_body(sc, runs: int = 3) -> dict:
    """The same on a spatial robot or a rigid platform (CoGiRo in ``make bench``)."""
    cx, cy, cz = BODY_CIRCLE["centre"]
    r = BODY_CIRCLE["radius"]
    return _bench(sc, lambda: export.build_export(sc, objective="sum", start=(cx + r, cy, cz),
                                                  orientation=[0.0] * sc.robot.n_angles if sc.robot.rigid else None),
                  "@M@_NQ", "s.pose", BODY_CIRCLE, BODY_GOAL_US, runs)


def _bench(sc, build, nq: str, start: str, circle: dict, goal: float, runs: int) -> dict:
    """The timing of an export: ``nq`` a target's or pose's entries (C), ``start`` the state's field
    holding the start's (the circle's other coordinates)."""
    cc = _compiler()
    out = {"scenario": sc.name, "objective": "sum", "samples": SAMPLES, "circle": circle, "flags": " ".join(FLAGS),
           "goal_us_per_sample": goal, "runs": runs}
    if cc is None:
        out["skipped"] = "no C compiler"
        return out
    cx, cy = circle["centre"][:2]
    r = circle["radius"]
    t0 = time.perf_counter()
    ex = build()
    out["generate_s"] = time.perf_counter() - t0
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()
    out["compiler"] = version[0] if version else cc
    out["iterations_max"] = ex.iterations
    with tempfile.TemporaryDirectory(prefix="cdpm-export-bench-") as tmp:
        d = Path(tmp)
        for name, text in ex.files.items():
            (d / name).write_text(text)
        (d / "bench.c").write_text(DRIVER.replace("@NQ@", nq).replace("@START@", start).replace("@P@", ex.prefix)
                                   .replace("@M@", ex.prefix.upper()).replace("@NS@", str(SAMPLES)))
        t0 = time.perf_counter()
        subprocess.run([cc, *FLAGS, str(d / "bench.c"), str(d / f"{ex.prefix}.c"), "-o", str(d / "bench"), "-lm"],
                       check=True, capture_output=True, text=True, timeout=600)
        out["compile_s"] = time.perf_counter() - t0
        for step in STEPS_M:
            walls, cpus, failed, iters = [], [], [], []
            for _ in range(runs):
                run = subprocess.run([str(d / "bench"), repr(cx), repr(cy), repr(r), repr(step)], check=True,
                                     capture_output=True, text=True, timeout=600)
                w, c, f, it = run.stdout.split()
                walls.append(float(w) / 1e3)
                cpus.append(float(c) / 1e3)
                failed.append(int(f))
                iters.append(float(it))
            key = f"step_{step * 1e3:g}mm"
            out[key] = {"step_m": step, "us_per_sample_median": statistics.median(walls),
                        "cpu_us_per_sample_median": statistics.median(cpus), "us_per_sample_runs": walls,
                        "cpu_us_per_sample_runs": cpus, "not_certified_samples": max(failed),
                        "mean_iterations": statistics.median(iters)}
    steps = [out[f"step_{s * 1e3:g}mm"] for s in STEPS_M]
    out["us_per_sample"] = max(v["us_per_sample_median"] for v in steps)
    out["cpu_us_per_sample"] = max(v["cpu_us_per_sample_median"] for v in steps)
    out["goal_met"] = out["cpu_us_per_sample"] <= goal
    out["note"] = ("time per sample of the generated <prefix>_step (certified Newton step on the previous active "
                   "set) in a C loop, no Python; us_per_sample: the larger wall-clock median of the two step "
                   "lengths; cpu_us_per_sample: the same in this process's CPU time, which leaves out the time "
                   "other processes held the core (on a dedicated core the two agree); the goal is judged on it")
    return out


if __name__ == "__main__":  # python benchmarks/_export.py: this part alone
    import json
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import ROOT  # noqa: F401  (this checkout's src/ first)
    from cdpm_nlp import load_scenario

    scen = Path(__file__).resolve().parents[1] / "scenarios"
    print(json.dumps(bench_export(load_scenario(scen / "csb.yaml")), indent=2))
    print(json.dumps(bench_export_body(load_scenario(scen / "cogiro8.yaml")), indent=2))
