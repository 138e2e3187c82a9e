"""Paths through the exported C step: the certified Newton step that ``cdpm-nlp export`` writes for
a controller (``export.build`` with the planar point mass's strategy ``export.scan``), compiled for the
robot and problem of a path and called from Python.

The C step is the Python warm chain's Newton fast path (the same secant predictor, KKT system,
convergence test and certification as ``compiled.newton.solve``) without Python's per-sample overhead: a
stretch of samples costs one call (``<prefix>_track``). It is valid on one domain of the problem,
the sides of the anchors' verticals and the anchors' hull (``export.scan_bake.bake``); a library is built per
domain a path meets (``compiled.jit.shared_library``: about a second at -Og on first use, then loaded from
the cache). A sample the C step does not certify (status 1-3: the active set changed, no
certificate, another domain) is solved by the Python chain from the last certified state, and the
chain goes on in C from that answer.

Every certified sample is verified independently, as ``inverse.scan_local.check`` does (the closed forms of
``statics.verify`` re-evaluated in NumPy, stacked over the samples, and every bound); one that fails is
solved in Python. The exact rates dL0/dt are those of ``inverse.rates.length_rates``, stacked
(``inverse.rates.rates_many``), with the NLP's parameters at each target from the library's own
copy of ``ProblemData.data`` (``<prefix>_prep_many``).

Off with ``CDPM_NLP_TRACK=0``, and wherever compilation is (``compiled.jit.enabled``).
"""
from __future__ import annotations

import ctypes
import functools
import hashlib
import os
from pathlib import Path

import numpy as np

from cdpm_nlp.export import scan as export
from cdpm_nlp.export.core import DEFAULT_ITERATIONS
from cdpm_nlp.export.source import generate, state_fields
from cdpm_nlp.compiled import jit
from cdpm_nlp.compiled import newton
from cdpm_nlp.errors import UsageError
from cdpm_nlp.inverse.scan_local import BOUND_TOL, FORCE_TOL
from cdpm_nlp.inverse.scan_nlp import POSITION_TOL
from cdpm_nlp.inverse.result import WarmStart
from cdpm_nlp.statics.verify import end_offsets

PREFIX = "cdpm_track"
MIN_SAMPLES = 200  # a shorter chain is solved in Python alone (a first build costs about a second)

TRACK_C = r"""
/* ctrack: a stretch of steps (each certified state copied out; stops at the first other status,
 * the state left at the last certified one), and the NLP's data at many targets. */
int @P@_track(int count, const double *targets, @P@_state *state, @P@_state *out) {
  int k;
  for (k = 0; k < count; ++k) {
    if (@P@_step(targets + 2 * k, state, 0, 0, 0) != 0) return k;
    out[k] = *state;
  }
  return count;
}

void @P@_prep_many(int count, const double *targets, double *p, double *lbx, double *ubx, double *sc) {
  int k;
  for (k = 0; k < count; ++k)
    @P@_prep(targets + 2 * k, p + k * XNP, lbx + k * XNX, ubx + k * XNX, sc + k * (2 + XN));
}
"""


def enabled() -> bool:
    """Is the C step used in Python chains (``CDPM_NLP_TRACK`` not 0/false/no/off, a compiler)?"""
    if os.environ.get("CDPM_NLP_TRACK", "1").strip().lower() in ("0", "false", "no", "off"):
        return False
    return jit.enabled()


def _state_type(n: int, nx: int, ng: int) -> type:
    """The generated ``<prefix>_state`` struct (``export.text.header_text`` with ``export.scan.STATE``)."""
    d, c = ctypes.c_double, ctypes.c_byte

    class State(ctypes.Structure):
        _fields_ = [("target", d * 2), ("H", d * n), ("V", d * n), ("L0", d * n), ("lam_g", d * ng),
                    ("x_at", c * nx), ("g_at", c * ng), ("has_prev", ctypes.c_int), ("prev_target", d * 2),
                    ("prev_H", d * n), ("prev_V", d * n), ("prev_L0", d * n), ("prev_lam_g", d * ng),
                    ("residual", d), ("iterations", ctypes.c_int), ("status", ctypes.c_int)]
    return State


@functools.lru_cache(maxsize=1)
def _package_digest() -> str:
    """A hash of this package's sources: a changed expression or C text never loads a stale build."""
    h = hashlib.sha256()
    for path in sorted(Path(__file__).parent.glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def _key(b: export.Baked, iterations: int) -> str:
    """What determines the library's source: every constant of the export and the code itself."""
    parts = [b.n, b.objective, b.lambda_max, b.fixed, b.weight, b.hull, b.check_hull, b.nx, b.ng, iterations]
    arrays = [b.anchors, b.w, b.EA, b.tmax, b.tmin, b.side, b.lbg, b.ubg]
    return "\0".join([repr(parts), *(repr(np.asarray(a, dtype=float).tolist()) for a in arrays), _package_digest()])


def _sources(b: export.Baked, iterations: int) -> dict[str, str]:
    n, ng, nx = b.n, b.ng, b.nx
    zero = {"target": np.zeros(2), "H": np.zeros(n), "V": np.zeros(n), "L0": np.zeros(n), "lam_g": np.zeros(ng),
            "x_at": np.zeros(nx, int), "g_at": np.zeros(ng, int), "has_prev": 0, "prev_target": np.zeros(2),
            "prev_H": np.zeros(n), "prev_V": np.zeros(n), "prev_L0": np.zeros(n), "prev_lam_g": np.zeros(ng)}
    files = generate(export, b, PREFIX, "ctrack", zero, iterations, (0.0, 0.0))
    return {f"{PREFIX}.c": files[f"{PREFIX}.c"] + TRACK_C.replace("@P@", PREFIX), f"{PREFIX}.h": files[f"{PREFIX}.h"]}


class Library:
    """One domain's compiled step, loaded with ctypes (reentrant: the state is the caller's)."""

    def __init__(self, baked: export.Baked, path: Path) -> None:
        self.baked = baked
        self.dtype = np.dtype(_state_type(baked.n, baked.nx, baked.ng))
        self._cdll = ctypes.CDLL(str(path))
        vp, ci = ctypes.c_void_p, ctypes.c_int
        self._track = self._cdll[f"{PREFIX}_track"]
        self._track.argtypes, self._track.restype = [ci, vp, vp, vp], ci
        self._prep = self._cdll[f"{PREFIX}_prep_many"]
        self._prep.argtypes, self._prep.restype = [ci, vp, vp, vp, vp, vp], None

    def track(self, targets: np.ndarray, state: np.ndarray) -> np.ndarray:
        """The states after each certified step along ``targets`` from ``state`` (updated in place)."""
        T = np.ascontiguousarray(targets, dtype=float)
        out = np.empty(T.shape[0], dtype=self.dtype)
        m = self._track(T.shape[0], T.ctypes.data, state.ctypes.data, out.ctypes.data)
        return out[:m]

    def prep(self, targets: np.ndarray):
        """(p, lbx, ubx, scales [Lr, Fr, l_1..l_n]) of ``ProblemData.data`` at each target."""
        T = np.ascontiguousarray(targets, dtype=float)
        K, b = T.shape[0], self.baked
        p, lbx, ubx, sc = np.empty((K, b.np_)), np.empty((K, b.nx)), np.empty((K, b.nx)), np.empty((K, 2 + b.n))
        self._prep(K, T.ctypes.data, p.ctypes.data, lbx.ctypes.data, ubx.ctypes.data, sc.ctypes.data)
        return p, lbx, ubx, sc


_LIBS: dict[str, Library | None] = {}


def library(b: export.Baked, iterations: int = DEFAULT_ITERATIONS) -> Library | None:
    """The compiled step of an export's constants with at most ``iterations`` Newton iterations
    (memoised per process), or None."""
    key = _key(b, iterations)
    with jit.BUILD_LOCK:  # the source is built from CasADi expressions
        if key not in _LIBS:
            try:  # a problem the export does not take (UsageError, ValueError) runs in Python
                path = jit.shared_library(PREFIX, key, lambda: _sources(b, iterations))
                _LIBS[key] = None if path is None else Library(b, path)
            except (OSError, UsageError, ValueError):
                _LIBS[key] = None
        return _LIBS[key]


class _Reached:
    """What ``export.scan.state_of`` reads of a result: a reached one with this warm start."""

    reached = True

    def __init__(self, ws: WarmStart) -> None:
        self.warm, self.target = ws, ws.target


class Tracker:
    """A Python chain's C step for one problem (objective, sag bound, prescribed cables: (index
    from 0, Lambda) pairs) of an ``InverseSolver``. Not thread-safe (it holds the state)."""

    def __init__(self, solver, objective: str, lambda_max: float, fixed, sides=None,
                 iterations: int = DEFAULT_ITERATIONS) -> None:
        self.solver, self.objective, self.lambda_max, self.fixed = solver, objective, lambda_max, tuple(fixed)
        self.iterations = iterations  # Newton iterations per step at most (the controller's: the default)
        self.robot = solver.robot
        self.sides = sides  # the domains (sides of the anchors' verticals) worth a library; None: all
        self.lib: Library | None = None
        self.state: np.ndarray | None = None
        self._before: np.ndarray | None = None

    @property
    def loaded(self) -> bool:
        return self.lib is not None

    def unload(self) -> None:
        self.lib = self.state = None

    def load(self, result) -> bool:
        """Start from a reached, certified answer of this problem; False (and unloaded) where the C
        step cannot take it (another problem, no certified active set, a cable on its vertical)."""
        if not getattr(result, "reached", False) or not getattr(result, "optimal", True):
            self.unload()
            return False
        return self.load_warm(getattr(result, "warm", None))

    def load_warm(self, ws: WarmStart | None) -> bool:
        """Start from a warm start of this problem (``load``)."""
        self.unload()
        if ws is None or not ws.fits(self.objective, self.fixed, self.lambda_max):
            return False
        if self.sides is not None and tuple(np.where(np.asarray(ws.target)[0] - self.robot.anchors[:, 0] > 0, 1, -1)
                                            ) not in self.sides:
            return False
        try:
            b = export.bake(self.robot, self.solver.settings, self.objective, self.lambda_max, self.fixed,
                            ws.target)
        except UsageError:
            return False
        st = export.state_of(_Reached(ws))
        if st["lam_g"].size != b.ng or st["x_at"].size != b.nx:
            return False
        lib = library(b, self.iterations)
        if lib is None:
            return False
        state = np.zeros(1, dtype=lib.dtype)
        for name in state_fields(export):
            state[name][0] = st[name]
        self.lib, self.state = lib, state
        return True

    def run(self, targets) -> np.ndarray:
        """The states of the consecutive certified steps along ``targets`` (the first ones of them)."""
        self._before = self.state.copy()
        return self.lib.track(targets, self.state)

    def keep(self, records: np.ndarray, m: int) -> None:
        """Keep only the first m of the last ``run``'s steps (the state goes back to the m-th)."""
        if m < records.size:
            self.state[0] = records[m - 1] if m else self._before[0]

    def check(self, records: np.ndarray, targets) -> np.ndarray:
        """Per record: does the independent re-evaluation hold (``inverse.scan_local.check``'s tests, stacked)?"""
        r, b = self.robot, self.lib.baked
        T = np.asarray(targets, dtype=float)[:records.size]
        H, V, L0 = records["H"], records["V"], records["L0"]
        m, n = H.shape
        w, EA = r.weight_per_length, r.EA
        with np.errstate(all="ignore"):
            ends = r.anchors[None] + end_offsets(H, V, L0, w[None], EA[None]).reshape(m, n, 2)
            err = np.max(np.hypot(*np.moveaxis(ends - T[:, None, :], 2, 0)), axis=1)
            d = T[:, None, :] - r.anchors[None]
            chord = np.hypot(d[..., 0], d[..., 1])
            ok = err <= np.maximum(POSITION_TOL, 1e-11 * chord.max(axis=1))
            wl = w * L0
            eq = np.hypot(H.sum(axis=1), (V - wl).sum(axis=1) - r.weight) / (r.weight + wl.sum(axis=1))
            ok &= eq <= FORCE_TOL
            ta, te = np.hypot(H, V), np.hypot(H, wl - V)
            ok &= np.all(L0 / chord <= self.lambda_max * (1 + BOUND_TOL), axis=1)
            ok &= np.all(np.maximum(ta, te) <= b.tmax * (1 + BOUND_TOL), axis=1)
            ok &= np.all(te >= b.tmin * (1 - BOUND_TOL), axis=1)
        return ok & np.all(np.isfinite(H) & np.isfinite(V) & np.isfinite(L0), axis=1)

    def rates(self, records: np.ndarray, targets, velocities) -> np.ndarray:
        """dL0/dt [m/s] (m, n) at each record for the target velocities [m/s] (``inverse.rates.rates_many``;
        NaN where the active set is not regular)."""
        from cdpm_nlp.inverse.rates import dp_many, rates_many

        b = self.lib.baked
        n, nx, m = b.n, b.nx, records.size
        T = np.asarray(targets, dtype=float)[:m]
        P, lbx, ubx, sc = self.lib.prep(T)
        Lr, Fr, l = sc[:, 0], sc[:, 1], sc[:, 2:]
        H, V, L0 = records["H"], records["V"], records["L0"]
        X = np.zeros((m, nx))
        X[:, :3 * n] = np.clip(np.hstack([H / Fr[:, None], V / Fr[:, None], L0 / Lr[:, None]]), lbx[:, :3 * n],
                               ubx[:, :3 * n])
        if nx > 3 * n:  # 'max': the epigraph variable at the largest Lambda (ProblemData.x0)
            X[:, 3 * n] = np.max(L0 / l, axis=1)
        free = (records["x_at"] == 0) & (lbx != ubx)
        eq = (b.lbg == b.ubg)[None] | (records["g_at"] != 0)
        dp, dlbar, dLr = dp_many(self.robot, P, l, Lr, Fr, T, np.asarray(velocities, dtype=float)[:m],
                                 np.isfinite(b.tmax), b.tmin > 0)
        return rates_many(self.solver.local, self.objective, X, records["lam_g"], P, free, eq, l / Lr[:, None], Lr,
                          dp, dlbar, dLr)

    def warm(self) -> WarmStart:
        """The current state as the Python chain's warm start (``export.scan.state_of`` inverted)."""
        s, b = self.state[0], self.lib.baked
        raw = (s["H"].copy(), s["V"].copy(), s["L0"].copy())
        x_at, g_at = s["x_at"].astype(int), s["g_at"].astype(int)
        act = newton.ActiveSet(x_at < 0, x_at > 0, g_at < 0, g_at > 0)
        prev = None
        if s["has_prev"]:
            prev = (tuple(float(v) for v in s["prev_target"]),
                    (s["prev_H"].copy(), s["prev_V"].copy(), s["prev_L0"].copy()), s["prev_lam_g"].copy())
        return WarmStart(raw, self.objective, self.fixed, self.lambda_max, s["lam_g"].copy(), np.zeros(b.nx), act,
                         tuple(float(v) for v in s["target"]), prev)


__all__ = ["MIN_SAMPLES", "Library", "Tracker", "enabled", "library"]
