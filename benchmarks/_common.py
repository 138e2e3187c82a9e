"""Shared by the benchmark modules: this checkout's src/ first on sys.path (so the other modules
import this one before cdpm_nlp), the target box and seeds, timing tools (statistics, a GC-free
timer, CPU and memory meters), the machine description and the noise probe."""
from __future__ import annotations

import gc
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))  # use this checkout even when the package is not installed

import cdpm_nlp  # noqa: E402
from cdpm_nlp import DirectSolver, lengths_from_trial  # noqa: E402

SEED = 12345
X_RANGE = (0.1, 1.9)
Y_RANGE = (-2.1, -0.3)
STUDIES = ("csa", "csb")
OBJECTIVES = ("sum", "max", "tension")  # tension: the issue 13 objective, timed like the others
ERR_FLOOR_M = 1e-16  # floor on an end error when taking ratios (IK errors can round to exactly 0)
IK_PASSES = 3  # passes over the IK and DK targets (samples pooled)
TRAJ_CENTRE, TRAJ_RADIUS = (1.0, -1.2), 0.3  # the smooth path of bench_trajectory [m]


def stats_ms(times_s) -> dict:
    t = np.asarray(times_s, dtype=float) * 1e3
    if t.size == 0:
        return {"median_ms": None, "p90_ms": None, "n": 0}
    return {"median_ms": float(np.median(t)), "p90_ms": float(np.percentile(t, 90)), "n": int(t.size)}


class Timer:
    """Timed region with the garbage collector off (collected before), to cut GC pauses from samples."""

    def __enter__(self):
        gc.collect()
        gc.disable()
        return self

    def __exit__(self, *exc):
        gc.enable()
        return False


def machine_info(quick: bool) -> dict:
    import scipy

    def git(*args):
        try:
            return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10).stdout.strip()
        except Exception:  # noqa: BLE001
            return ""

    return {
        "cpu_count": os.cpu_count(),
        "cpu_model": _cpu_model(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "cdpm_nlp": cdpm_nlp.__version__,
        "git_commit": git("rev-parse", "--short", "HEAD"),
        # uncommitted changes to tracked files other than the generated results/
        "git_dirty": bool(git("status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)results")),
        "loadavg_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "mode": "quick" if quick else "full",
        "timer": "time.perf_counter",
    }


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def noise_probe(sc, reps: int = 40) -> float:
    """Median time [ms] of one DK solve at a fixed point, taken at start and end to flag CPU contention."""
    ds = DirectSolver(sc.robot)
    t = (0.7, -1.3)
    L0 = lengths_from_trial(sc.robot, t, 1.01)
    ds.solve(L0, trial=t)
    times = []
    with Timer():
        for _ in range(reps):
            a = time.perf_counter()
            ds.solve(L0, trial=t)
            times.append(time.perf_counter() - a)
    return float(np.median(times)) * 1e3


class CpuMeter:
    """CPU used on the whole machine vs by this process and its children over a region, from
    /proc/stat and getrusage: 'other_cores' > 0 means other processes competed for the CPUs."""

    def __init__(self):
        self.t0, self.sys0, self.own0 = time.perf_counter(), self._system(), self._own()

    @staticmethod
    def _system():
        try:
            f = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
        except (OSError, ValueError):
            return None
        hz = os.sysconf("SC_CLK_TCK")
        busy = f[0] + f[1] + f[2] + f[5] + f[6]  # user nice system irq softirq
        steal = f[7] if len(f) > 7 else 0
        return busy / hz, steal / hz

    @staticmethod
    def _own():
        import resource

        a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime

    def read(self) -> dict:
        wall = time.perf_counter() - self.t0
        own = self._own() - self.own0
        s1 = self._system()
        if s1 is None or self.sys0 is None or wall <= 0:
            return {"wall_s": wall, "own_cores": own / wall if wall > 0 else None}
        busy = s1[0] - self.sys0[0]
        return {"wall_s": wall, "own_cores": own / wall, "other_cores": max(0.0, (busy - own) / wall),
                "steal_cores": (s1[1] - self.sys0[1]) / wall}


def peak_rss_mb() -> dict:
    """Peak resident memory [MB] of this process and of its largest child (sweep workers)."""
    import resource

    kb = 1024.0 if sys.platform != "darwin" else 1024.0 ** 2  # ru_maxrss: kB on Linux, bytes on macOS
    return {"self": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / kb,
            "largest_child": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / kb}


def say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)
