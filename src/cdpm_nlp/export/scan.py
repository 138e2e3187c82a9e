"""The planar point mass's export strategy (``inverse.scan_nlp``'s NLP in H, V, L0): the start
solve, the state's layout, and the step's own C: the domain check, ``WarmStart.predicted``'s secant
predictor and the accepted solution (``export.source`` puts them around the generic Newton step).

The robot, the objective, the sag bound and the prescribed cables are constants of the code, and
so are the discrete features of the problem at the start target (``export.scan_bake``): on which
side of each anchor's vertical the target lies (the sign of each H), and whether it is inside the
anchors' hull (where the default tension caps apply). A target that changes any of them is outside
the exported domain (status 3), as is a target on an anchor's vertical. Everything else is computed
from the target as ``ProblemData.data`` does, and the rows that can never be active (no finite
bound) are left out.
"""
from __future__ import annotations

import math

import numpy as np

from cdpm_nlp.errors import UsageError
from cdpm_nlp.export.core import _arr
from cdpm_nlp.export.scan_bake import Baked, bake, eval_function, prep_function
from cdpm_nlp.export.text import Words, position_text
from cdpm_nlp.inverse.scan_nlp import POSITION_TOL
from cdpm_nlp.model.settings import normalize_fixed

__all__ = ["Baked", "bake", "eval_function", "prep_function", "STATE", "state_of", "start_of", "solve_start",
           "step_subs", "step_doubles", "words"]

INPUT = "target"  # what the step takes

# the state's own fields: (name, C size, comment) (``export.source.state_fields``)
STATE = (("target", "2", "the target of this solution [m]"),
         ("H", "{M}_N", "horizontal force of each cable [N] (> 0 when it runs to +x from its anchor)"),
         ("V", "{M}_N", "vertical reaction at each anchor [N] (> 0 up)"),
         ("L0", "{M}_N", "unstretched cable lengths [m]"))


def state_of(result) -> dict:
    """The C state of a reached ``InverseResult`` (with its certified ``warm``), by field of the
    generated struct: target, H, V, L0 [m, N], lam_g (scaled), x_at / g_at (-1 at the lower bound,
    +1 at the upper, 0 free / inactive), and the solution before it in its chain (for the secant
    predictor; has_prev = 0 when there is none)."""
    if not getattr(result, "reached", False) or result.warm is None:
        raise UsageError("state: needs a reached inverse result with its warm start")
    ws = result.warm
    act = ws.active
    H, V, L0 = (np.asarray(v, dtype=float) for v in ws.raw)
    st = {"target": np.asarray(result.target, dtype=float), "H": H, "V": V, "L0": L0,
          "lam_g": np.asarray(ws.lam_g, dtype=float),
          "x_at": np.where(act.x_lo, -1, np.where(act.x_hi, 1, 0)).astype(int),
          "g_at": np.where(act.g_lo, -1, np.where(act.g_hi, 1, 0)).astype(int),
          "has_prev": 0, "prev_target": np.zeros(2), "prev_H": np.zeros_like(H), "prev_V": np.zeros_like(H),
          "prev_L0": np.zeros_like(H), "prev_lam_g": np.zeros_like(ws.lam_g, dtype=float)}
    if ws.previous is not None:
        t0, raw0, lam0 = ws.previous
        lam0 = np.asarray(lam0, dtype=float)
        if lam0.size == st["lam_g"].size:
            st.update(has_prev=1, prev_target=np.asarray(t0, dtype=float), prev_H=np.asarray(raw0[0], dtype=float),
                      prev_V=np.asarray(raw0[1], dtype=float), prev_L0=np.asarray(raw0[2], dtype=float),
                      prev_lam_g=lam0)
    return st


def start_of(scenario, start=None, orientation=None) -> tuple[float, float]:
    """The start target [m]: ``start``, else the scenario's first target off every anchor's vertical,
    else the centroid of the anchors' x, below them by half their width; UsageError on bad input."""
    if orientation is not None:
        raise UsageError("--orientation: a point-mass end-effector has no orientation")
    if start is not None:
        if len(start) != 2:
            raise UsageError(f"--start: expected 2 coordinates X Y, got {len(start)}")
        st = (float(start[0]), float(start[1]))
        if not all(math.isfinite(v) for v in st):
            raise UsageError("--start: must be two finite numbers X Y")
        return st
    a = scenario.robot.anchors
    for t in scenario.targets or ():
        x, y = t.position
        if np.all(np.abs(x - a[:, 0]) > 1e-9 * max(1.0, scenario.robot.span)):
            return (float(x), float(y))
    width = float(np.ptp(a[:, 0])) or 1.0
    return (float(a[:, 0].mean()), float(a[:, 1].min()) - 0.5 * width)


def solve_start(scenario, objective: str, lambda_max: float, start) -> tuple[Baked, object]:
    """(the export's constants, the Python solver's result) at the start target; UsageError where the
    start is on an anchor's vertical (before solving)."""
    from cdpm_nlp.inverse.scan import InverseSolver

    robot, settings = scenario.robot, scenario.inverse
    fx = tuple((i - 1, lam) for i, lam in normalize_fixed(settings.fixed, robot.n))
    b = bake(robot, settings, objective, lambda_max, fx, start)
    res = InverseSolver(robot, settings).solve(start, objective=objective, lambda_max=lambda_max, required=False)
    return b, res


def step_doubles(b: Baked) -> int:
    """The doubles of the step's own arrays beyond p, lbx, ubx, x, lam (``source.stack_bytes``)."""
    return 5 * b.n + 2


def words(b: Baked, start) -> Words:
    return Words(
        what=INPUT, n_in="2", kind="planar point mass", start=position_text(2, False, start),
        input_doc="position x, y [m]", fixed=tuple((i + 1, lam) for i, lam in b.fixed), macros=(),
        nx_doc="NLP variables: H, V (over the weight carried), L0 (over the largest chord)", nlp="inverse.scan_nlp",
        outside="outside the exported domain: an anchor's vertical reached or crossed, the anchors' hull entered or "
                "left, non-finite",
        outside_short="outside the exported domain",
        state=tuple((f"{k}[{n}]", c) for k, n, c in STATE), predictor="secant, as cdpm_nlp's warm chain",
        fallback="InverseSolver.solve(target, warm=previous.warm)", end="end-effector", input_note="",
        domain="Domain: the robot, objective, sag bound and prescribed cables are fixed in the code, and so is on "
               "which side of each anchor's vertical the target lies, and whether it is inside the anchors' hull "
               "(where the default tension caps max_strain*EA apply). Near an anchor's vertical or a minimum end "
               "tension the Python tool also scans the whole solution family for a better branch; this code "
               "follows the local optimum it starts from.")


def step_subs(b: Baked) -> dict[str, str]:
    """The step's own C (``export.source.FRAME``'s strategy placeholders) and its constants."""
    fixvar = [0] * b.nx
    for i, _ in b.fixed:
        fixvar[2 * b.n + i] = 1
    return {"@MACROS@": "", "@CONSTANTS@": CONSTANTS, "@HELPERS@": HELPERS, "@LOCALS@": LOCALS, "@GUARD@": GUARD,
            "@PREDICT@": PREDICT, "@ACCEPT@": ACCEPT, "@IN@": INPUT, "@NIN@": "2",
            "@OUTSIDE@": "target outside the exported domain (an anchor's vertical reached or crossed, the anchors' "
                         "hull entered or left, or non-finite)",
            "@AX@": _arr(b.anchors[:, 0]), "@AY@": _arr(b.anchors[:, 1]), "@W@": _arr(b.w),
            "@SIDE@": _arr(b.side, lambda v: str(int(v))), "@FIXVAR@": _arr(fixvar, str),
            "@CHECK_HULL@": str(int(b.check_hull)), "@HULL0@": str(int(b.hull)), "@POSTOL@": repr(POSITION_TOL)}


CONSTANTS = r"""#define XPI 3.141592653589793

static const double @P@_ax[XN] = @AX@;
static const double @P@_ay[XN] = @AY@;
static const double @P@_w[XN] = @W@;
static const signed char @P@_side[XN] = @SIDE@;     /* +1: target right of the anchor's vertical */
static const int @P@_check_hull = @CHECK_HULL@, @P@_hull0 = @HULL0@;
"""

HELPERS = r"""
/* inverse.proofs.in_hull_interior: strictly inside the anchors' convex hull */
static int @P@_in_hull(const double t[2], double tol) {
  double ang[XN], v, gap, worst;
  int i, j;
  for (i = 0; i < XN; ++i) {
    double dx = @P@_ax[i] - t[0], dy = @P@_ay[i] - t[1];
    if (!(hypot(dx, dy) > tol)) return 0;
    ang[i] = atan2(dy, dx);
  }
  for (i = 1; i < XN; ++i) { /* insertion sort */
    v = ang[i];
    for (j = i - 1; j >= 0 && ang[j] > v; --j) ang[j + 1] = ang[j];
    ang[j + 1] = v;
  }
  worst = (ang[0] + 2 * XPI) - ang[XN - 1];
  for (i = 1; i < XN; ++i) {
    gap = ang[i] - ang[i - 1];
    if (gap > worst) worst = gap;
  }
  return worst < XPI - 1e-12;
}

/* the discrete features of the NLP as at the start target (ProblemData.data) */
static int @P@_in_domain(const double t[2]) {
  double dx[XN], lr = 0.0, thr;
  int i;
  if (!(isfinite(t[0]) && isfinite(t[1]))) return 0;
  for (i = 0; i < XN; ++i) {
    dx[i] = t[0] - @P@_ax[i];
    lr = fmax(lr, hypot(dx[i], t[1] - @P@_ay[i]));
  }
  thr = 0.1 * fmin(@POSTOL@, 1e-11 * lr) + 1e-12 * lr; /* ProblemData.data's 'vertical' */
  for (i = 0; i < XN; ++i) {
    if (fabs(dx[i]) <= thr) return 0;
    if ((dx[i] > 0) != (@P@_side[i] > 0)) return 0;
  }
  if (@P@_check_hull && @P@_in_hull(t, 1e-12 * lr) != @P@_hull0) return 0;
  return 1;
}

"""

LOCALS = r"""  /* lam: the multipliers of the possible rows (k = 0..XNR-1, NLP row @P@_row[k]) */
  double p[XNP], lbx[XNX], ubx[XNX], sc[2 + XN], raw[3 * XN], x[XNX], lam[XNR], v, Lr, Fr, s = 0.0;
"""

GUARD = r"""  if (!@P@_in_domain(target)) { state->status = 3; return 3; }
"""

PREDICT = r"""  /* WarmStart.predicted: the secant through the last two solutions when the path goes straight on */
  if (state->has_prev) {
    double d1x = state->target[0] - state->prev_target[0], d1y = state->target[1] - state->prev_target[1];
    double d2x = target[0] - state->target[0], d2y = target[1] - state->target[1];
    double n1 = hypot(d1x, d1y), n2 = hypot(d2x, d2y);
    if (!(n1 == 0 || n2 == 0 || n2 > 2 * n1 || d1x * d2x + d1y * d2y < 0.999 * n1 * n2)) s = n2 / n1;
  }
  for (i = 0; i < XN; ++i) {
    raw[i] = state->H[i] + s * (state->H[i] - state->prev_H[i]);
    raw[XN + i] = state->V[i] + s * (state->V[i] - state->prev_V[i]);
    raw[2 * XN + i] = state->L0[i] + s * (state->L0[i] - state->prev_L0[i]);
  }
  /* ProblemData.x0: in the new target's scales, clipped to the bounds */
  for (i = 0; i < XN; ++i) {
    x[i] = raw[i] / Fr;
    x[XN + i] = raw[XN + i] / Fr;
    x[2 * XN + i] = raw[2 * XN + i] / Lr;
  }
  for (i = 0; i < 3 * XN; ++i) x[i] = fmin(fmax(x[i], lbx[i]), ubx[i]);
  if (XNX > 3 * XN) { /* 'max': the epigraph variable starts at the largest Lambda */
    v = -INFINITY;
    for (i = 0; i < XN; ++i) v = fmax(v, raw[2 * XN + i] / sc[2 + i]);
    x[XNX - 1] = v;
  }
"""

ACCEPT = r"""    for (i = 0; i < XN; ++i) {
      double H = x[i] * Fr, V = x[XN + i] * Fr, L0 = x[2 * XN + i] * Lr;
      if (L0_out) L0_out[i] = L0;
      if (t_end) t_end[i] = sqrt(H * H + (@P@_w[i] * L0 - V) * (@P@_w[i] * L0 - V)); /* statics.cable.tensions */
      if (t_anchor) t_anchor[i] = sqrt(H * H + V * V);
      raw[i] = H; raw[XN + i] = V; raw[2 * XN + i] = L0;
    }
    state->has_prev = 1;
    state->prev_target[0] = state->target[0];
    state->prev_target[1] = state->target[1];
    state->target[0] = target[0];
    state->target[1] = target[1];
    for (i = 0; i < XN; ++i) {
      state->prev_H[i] = state->H[i]; state->prev_V[i] = state->V[i]; state->prev_L0[i] = state->L0[i];
      state->H[i] = raw[i]; state->V[i] = raw[XN + i]; state->L0[i] = raw[2 * XN + i];
    }
"""
