"""Standalone C for a controller: the certified Newton step of the inverse problem on a fixed
active set, generated from the NLP's CasADi expressions (``cdpm-nlp export``).

The generated files need nothing beyond the C standard library and libm:

- ``cdpm_<slug>.h``: the API, sizes as macros, the state struct, the status codes;
- ``cdpm_<slug>.c``: CasADi's code generation of two functions, the NLP's parameters and bounds as
  functions of the target (mirroring ``ik_nlp.ProblemData.data``) and the gradient, constraints,
  Jacobian and Hessian of the Lagrangian of ``ik_nlp``'s NLP (from ``newton.kkt_function``), then a
  hand-written step: the secant predictor of ``WarmStart.predicted``, at most K Newton iterations on
  the KKT system of the state's active set (an LU factorisation by cable blocks, the KKT matrix
  being block-arrowhead, with one step of iterative refinement), then the certification of
  ``newton.solve``: KKT residual, every inactive bound and row held within 1e-10, every active
  multiplier with its bound's sign, the reduced Hessian positive definite;
- ``README.txt``: how to build and call it.

The robot, the objective, the sag bound and the prescribed cables are constants of the code, and
so are the discrete features of the problem at the start target: on which side of each anchor's
vertical the target lies (the sign of each H), and whether it is inside the anchors' hull (where
the default tension caps apply). A target that changes any of them is outside the exported domain
(status 3), as is a target on an anchor's vertical. Everything else is computed from the target as
``ProblemData.data`` does, and the rows that can never be active (no finite bound) are left out.

Status of ``cdpm_<slug>_step``: 0 certified (the state is updated), 1 the active set changed (a
bound or row became violated, or an active multiplier changed sign: re-solve with the Python tool),
2 not certified (no convergence within K iterations, singular or non-finite, not a strict local
minimum), 3 outside the exported domain. On any status but 0 the state is left unchanged.
"""
from __future__ import annotations

import math
import re
import textwrap
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from .errors import UsageError
from .export_core import CORE, TABLES, source_head, work_subs
from .ik_nlp import POSITION_TOL, ProblemData, build_nlp
from .robot import OBJECTIVES, normalize_fixed

DEFAULT_ITERATIONS = 4
TOL_PRIMAL = 1e-12  # max |g - b| on the active rows (scaled: lengths over the largest chord)
TOL_DUAL = 1e-10  # max |grad f + J' lam| on the free variables (scaled)
STOP_PRIMAL, STOP_DUAL = 1e-14, 1e-12  # newton.solve's convergence test: no further step needed
ALLOWED_INCLUDES = ("math.h", "string.h", "stdio.h", "stdlib.h")


def slug(name: str) -> str:
    """A scenario name as a C identifier part: lower case, [a-z0-9_]."""
    s = re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")
    return s or "robot"


# --------------------------------------------------------------------------- the problem's constants
@dataclass(frozen=True)
class Baked:
    """What the generated code fixes: the robot, the problem's settings, and the discrete features
    of the NLP at the start target (from ``ProblemData.data`` there)."""

    n: int
    objective: str
    lambda_max: float
    fixed: tuple[tuple[int, float], ...]  # (cable index from 0, Lambda)
    anchors: np.ndarray
    w: np.ndarray
    EA: np.ndarray
    weight: float
    tmax: np.ndarray  # inf where uncapped
    tmin: np.ndarray
    side: np.ndarray  # +1: target right of anchor i's vertical (H_i >= 0), -1: left (H_i <= 0)
    hull: bool  # the start target inside the anchors' hull (default caps in force)
    check_hull: bool  # whether the hull matters (some cable takes the default cap inside it)
    nx: int
    ng: int
    lbg: np.ndarray  # the constraint rows' bounds: constants in the exported domain
    ubg: np.ndarray

    @property
    def np_(self) -> int:
        return 9 * self.n + 3

    @property
    def rows(self) -> np.ndarray:
        """The rows that can be active (a finite bound); the others (tension caps of uncapped cables,
        the vertical cables' end-force rows) hold for every x and keep a zero multiplier."""
        return np.flatnonzero(np.isfinite(self.lbg) | np.isfinite(self.ubg))

    def block(self) -> tuple[list[int], list[int]]:
        """(order, block): the KKT unknowns (variables 0..nx-1, then the possible rows nx + k) grouped by cable:
        H_i, V_i, L0_i and cable i's rows, then the coupling (balance rows, the epigraph variable),
        and each one's block (the cable, or n for the coupling): the KKT matrix is block-arrowhead
        in this order, eliminated block by block (little fill-in)."""
        n, rows = self.n, self.rows
        def cable_of_row(j):
            if j < 2 * n:
                return j // 2
            return -1 if j < 2 * n + 2 else (j - 2 * n - 2) % n
        order, block = [], []
        for c in range(n):
            mine = [c, n + c, 2 * n + c] + [self.nx + k for k, j in enumerate(rows) if cable_of_row(j) == c]
            order += mine
            block += [c] * len(mine)
        border = list(range(3 * n, self.nx)) + [self.nx + k for k, j in enumerate(rows) if cable_of_row(j) < 0]
        order += border
        block += [n] * len(border)
        assert sorted(order) == list(range(self.nx + rows.size))
        return order, block


def bake(robot, settings, objective: str, lambda_max: float, fixed, start) -> Baked:
    """The constants of an export at ``start``; UsageError where the start is outside every
    exportable domain (on an anchor's vertical)."""
    pd = ProblemData(robot, settings)
    prob = pd.data(np.asarray(start, dtype=float), lambda_max, objective, fixed)
    if prob["vertical"].any():
        i = int(np.flatnonzero(prob["vertical"])[0])
        raise UsageError(f"--start: ({start[0]:g}, {start[1]:g}) lies on cable {i + 1}'s anchor vertical; "
                         "the export needs every cable off its anchor's vertical")
    n = robot.n
    side = np.where(np.asarray(start)[0] - robot.anchors[:, 0] > 0, 1, -1)
    no_max = np.array([c.max_tension is None for c in robot.cables])
    m = objective == "max"
    return Baked(n, objective, float(lambda_max), tuple(fixed), robot.anchors.copy(), robot.weight_per_length.copy(),
                 robot.EA.copy(), float(robot.weight), np.array(prob["tmax"], dtype=float),
                 np.array(prob["tmin"], dtype=float), side, bool(prob["auto_cap"]), bool(no_max.any()),
                 3 * n + m, 5 * n + 2 + m * n, np.array(prob["lbg"], dtype=float), np.array(prob["ubg"], dtype=float))


def prep_function(b: Baked, name: str) -> ca.Function:
    """target -> (p, lbx, ubx, [Lr, Fr, l]): ``ProblemData.data`` in the exported domain, the same
    operations in the same order (so the same numbers up to the libm of the C side); the rows'
    bounds are constants there (``Baked.lbg``, ``Baked.ubg``)."""
    n = b.n
    T = ca.SX.sym("target", 2)
    a, w, EA = b.anchors, b.w, b.EA
    dx = [T[0] - float(a[i, 0]) for i in range(n)]
    dy = [T[1] - float(a[i, 1]) for i in range(n)]
    l = [ca.hypot(dx[i], dy[i]) for i in range(n)]
    Lr = l[0]
    for i in range(1, n):
        Lr = ca.fmax(Lr, l[i])
    s = float(w[0]) * l[0]
    for i in range(1, n):
        s = s + float(w[i]) * l[i]
    Fr = b.weight + s
    lbar = [l[i] / Lr for i in range(n)]
    capped, floored = np.isfinite(b.tmax), b.tmin > 0
    p = ([float(a[i, 0]) / Lr for i in range(n)] + [float(a[i, 1]) / Lr for i in range(n)]
         + [T[0] / Lr, T[1] / Lr]
         + [float(w[i]) * Lr / Fr for i in range(n)]
         + [float(EA[i]) / Fr for i in range(n)]
         + [1 / lbar[i] for i in range(n)]
         + [b.weight / Fr]
         + [ca.SX(0.0)] * n  # vdir: no cable on its vertical in the exported domain
         + [(Fr / float(b.tmax[i])) ** 2 if capped[i] else ca.SX(1.0) for i in range(n)]
         + [(Fr / float(b.tmin[i])) ** 2 if floored[i] else ca.SX(1.0) for i in range(n)]
         + [ca.if_else(dy[i] > 0, 1.0, 0.0) for i in range(n)])
    inf = math.inf
    m = b.objective == "max"
    lbx = [ca.SX(0.0) if b.side[i] > 0 else ca.SX(-inf) for i in range(n)] + [ca.SX(-inf)] * n
    ubx = [ca.SX(0.0) if b.side[i] < 0 else ca.SX(inf) for i in range(n)] + [ca.SX(inf)] * n
    for i in range(n):
        if capped[i]:
            lo = ca.fmax(lbar[i] / (1 + float(b.tmax[i]) / float(EA[i])), 1e-9 * lbar[i])
        else:
            lo = 1e-9 * lbar[i]  # lbar / (1 + inf) = 0
        lbx.append(lo)
        ubx.append(ca.SX(inf) if math.isinf(b.lambda_max) else b.lambda_max * lbar[i])
    for i, lam in b.fixed:
        lbx[2 * n + i] = ubx[2 * n + i] = lam * lbar[i]
    if m:
        lbx.append(ca.SX(-inf))
        ubx.append(ca.SX(inf))
    out = [ca.vertcat(*p), ca.vertcat(*lbx), ca.vertcat(*ubx), ca.vertcat(Lr, Fr, *l)]
    return ca.Function(name, [T], [ca.densify(ca.SX(o)) for o in out], ["target"], ["p", "lbx", "ubx", "scales"])


def eval_function(b: Baked, name: str) -> ca.Function:
    """(x, lam_g[rows], p) -> (grad f, g[rows], J[rows, :], Hessian of the Lagrangian) of ``ik_nlp``'s
    NLP (``kkt_eval_function``)."""
    return kkt_eval_function(build_nlp(b.n, b.objective).kkt[0], b.nx, b.ng, b.np_, b.rows, name)


def kkt_eval_function(fn, nx: int, ng: int, npar: int, rows: np.ndarray, name: str) -> ca.Function:
    """(x, lam_g[rows], p) -> (grad f, g[rows], J[rows, :], Hessian of the Lagrangian), dense
    (column-major), on the rows that can be active (the others have lam = 0), from an NLP's own
    ``newton.kkt_function`` ``fn``: the same expressions as the Python Newton method, with common
    subexpressions merged (the same values, fewer operations)."""
    x, lam, p = ca.SX.sym("x", nx), ca.SX.sym("lam_g", rows.size), ca.SX.sym("p", npar)
    full = [ca.SX(0.0)] * ng
    for k, j in enumerate(rows):
        full[j] = lam[k]
    out = fn(ca.vertcat(x, *full, p, ca.SX.zeros(nx + 2 * ng)))
    N = nx + ng
    M = ca.reshape(out[:N * N], N, N)
    r = out[N * N:N * N + N]
    sel = [int(j) for j in rows]
    HL, J = M[:nx, :nx], M[nx:, :nx][sel, :]
    outs = ca.cse([ca.densify(-r[:nx]), ca.densify(-r[nx:][sel]), ca.densify(J), ca.densify(HL)])
    return ca.Function(name, [x, lam, p], outs, ["x", "lam_g", "p"], ["grad_f", "g", "jac_g", "hess_lag"])


# --------------------------------------------------------------------------- states
STATE_FIELDS = ("target", "H", "V", "L0", "lam_g", "x_at", "g_at", "has_prev", "prev_target", "prev_H", "prev_V",
                "prev_L0", "prev_lam_g")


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


def c_state_initializer(state: dict) -> str:
    """A state as a C initializer of the generated struct."""
    def one(v, ints):
        if np.ndim(v) == 0:
            return str(int(v)) if ints else _num(float(v))
        return "{" + ", ".join(str(int(x)) if ints else _num(float(x)) for x in np.ravel(v)) + "}"

    parts = [one(state[k], k in ("x_at", "g_at", "has_prev")) for k in STATE_FIELDS]
    return "{" + ", ".join(parts + ["0.0", "0", "0"]) + "}"


# --------------------------------------------------------------------------- the C source
def _num(v: float) -> str:
    """A double as a C literal (repr round-trips; INFINITY and NAN from math.h)."""
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "-INFINITY"
    return repr(float(v))


def _arr(vals, fmt=_num) -> str:
    vals = list(vals)
    return "{" + ", ".join(fmt(v) for v in vals) + "}" if vals else "{0}"


def stack_bytes(b: Baked, eval_work: int) -> int:
    """An estimate of the stack the step uses (its arrays, those of the functions it calls)."""
    nx, nr = b.nx, b.rows.size
    nk = nx + nr
    doubles = (b.np_ + 3 * nx + 5 * b.n + 2 + 3 * nr + nr * nx + 3 * nx * nx + 2 * nk + nk * nk  # step
               + max(nk * nk + nk, 5 * nx * nx + nx, eval_work))  # the largest callee: solve, checks, eval
    ints = 3 * nx + 3 * nr + 3 * nk + b.n
    return 8 * doubles + 4 * ints


def header_text(b: Baked, pre: str, scenario_name: str, iterations: int, start, stack: int = 0) -> str:
    P, M = pre, pre.upper()
    stack_kb = max(1, math.ceil(stack / 1024))
    obj = {"sum": "sum of the Lambda_i", "max": "largest Lambda_i", "tension": "sum of (T_i / M g)^2"}[b.objective]
    lm = "none" if math.isinf(b.lambda_max) else f"{b.lambda_max:g}"
    fixed = ", ".join(f"cable {i + 1} at Lambda {lam:g}" for i, lam in b.fixed) or "none"
    intro = [f"{P}.h: inverse kinematics of the cable robot '{scenario_name}' for a controller. Generated by "
             "`cdpm-nlp export` (cdpm_nlp); C99, needs only the C standard library and libm.",
             f"Constants of the code: {b.n} cables, objective: minimise the {obj}, Lambda_max: {lm}, prescribed "
             f"cables: {fixed}. Exported at the start target ({start[0]:.9g}, {start[1]:.9g}) m.",
             f"Call {P}_init() once, then {P}_step() for each new target. Each step predicts the solution from "
             f"the last two (secant, as cdpm_nlp's warm chain), runs at most {M}_ITERATIONS Newton iterations on "
             "the KKT system of the state's active set and certifies the answer as the Python solver does (KKT "
             "residual, every bound and constraint, multiplier signs, second-order condition). On status 0 the "
             "state holds the new solution; on any other status it is left unchanged: solve that target with the "
             "Python tool (InverseSolver.solve(target, warm=previous.warm)) and load its answer into the state "
             "(cdpm_nlp.export.state_of(result) gives its fields, in this struct's layout)."]
    comment = "/* " + "\n *\n * ".join("\n * ".join(textwrap.wrap(par, 96)) for par in intro) + "\n */\n"
    return comment + f"""\
#ifndef {M}_H
#define {M}_H

#define {M}_N {b.n}          /* cables */
#define {M}_NX {b.nx}        /* NLP variables: H, V (over the weight carried), L0 (over the largest chord){", t" if b.objective == "max" else ""} */
#define {M}_NG {b.ng}        /* NLP constraint rows (see cdpm_nlp.ik_nlp) */
#define {M}_ITERATIONS {iterations}  /* Newton iterations at most per step */

#define {M}_OK 0                 /* certified: state updated, outputs valid */
#define {M}_ACTIVE_SET_CHANGED 1 /* a bound or constraint switched on or off: solve with the Python tool */
#define {M}_NOT_CERTIFIED 2      /* no convergence in {M}_ITERATIONS, singular, non-finite, or not a strict minimum */
#define {M}_OUTSIDE 3            /* outside the exported domain: an anchor's vertical reached or crossed, the anchors' hull entered or left, non-finite */

#ifdef __cplusplus
extern "C" {{
#endif

typedef struct {{
    double target[2];          /* the target of this solution [m] */
    double H[{M}_N];           /* horizontal force of each cable [N] (> 0 when it runs to +x from its anchor) */
    double V[{M}_N];           /* vertical reaction at each anchor [N] (> 0 up) */
    double L0[{M}_N];          /* unstretched cable lengths [m] */
    double lam_g[{M}_NG];      /* the NLP's constraint multipliers (scaled, as cdpm_nlp's WarmStart.lam_g) */
    signed char x_at[{M}_NX];  /* active set: -1 variable at its lower bound, +1 at its upper bound, 0 free */
    signed char g_at[{M}_NG];  /* -1 row at its lower bound, +1 at its upper bound, 0 inactive (equality rows: always active) */
    int has_prev;              /* the solution before this one, for the secant predictor (0: none) */
    double prev_target[2], prev_H[{M}_N], prev_V[{M}_N], prev_L0[{M}_N], prev_lam_g[{M}_NG];
    double residual;           /* last step: KKT residual norm (scaled) */
    int iterations;            /* last step: Newton iterations taken */
    int status;                /* last step: its status */
}} {P}_state;

/* The certified solution at the start target. */
void {P}_init({P}_state *state);

/* One step to a new target [m] from the solution in *state.
 * Outputs (any may be NULL), written on status 0 only: unstretched lengths L0 [m], tension at the
 * end-effector end and at the anchor end of each cable [N].
 * Returns the status ({M}_OK ... {M}_OUTSIDE). Reentrant: no global state, no allocation; about
 * {stack_kb} kB of stack. */
int {P}_step(const double target[2], {P}_state *state, double L0[{M}_N], double t_end[{M}_N],
             double t_anchor[{M}_N]);

/* A one-line description of a status. */
const char *{P}_status_text(int status);

#ifdef __cplusplus
}}
#endif

#endif /* {M}_H */
"""


_DRIVER = r"""
/* ------------------------------------------------------------------------------------------------
 * The Newton step and its certification (the hand-written part of the export; cdpm_nlp.newton).
 * ------------------------------------------------------------------------------------------------ */
#define XN @M@_N
#define XNX @M@_NX
#define XNG @M@_NG
#define XNR @NR@                /* the rows that can be active (a finite bound) */
#define XNP @NP@
#define XNK (XNX + XNR)        /* KKT unknowns at most */
#define XPI 3.141592653589793

static const double @P@_ax[XN] = @AX@;
static const double @P@_ay[XN] = @AY@;
static const double @P@_w[XN] = @W@;
static const signed char @P@_side[XN] = @SIDE@;     /* +1: target right of the anchor's vertical */
static const int @P@_check_hull = @CHECK_HULL@, @P@_hull0 = @HULL0@;
""" + TABLES + r"""
const char *@P@_status_text(int status) {
  switch (status) {
    case 0: return "certified";
    case 1: return "the active set changed: solve this target with the Python tool";
    case 2: return "not certified (no convergence, singular, non-finite or not a strict minimum): solve this target with the Python tool";
    case 3: return "target outside the exported domain (an anchor's vertical reached or crossed, the anchors' hull entered or left, or non-finite)";
    default: return "unknown status";
  }
}

/* reachability.in_hull_interior: strictly inside the anchors' convex hull */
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

""" + CORE + r"""int @P@_step(const double target[2], @P@_state *state, double L0_out[XN], double t_end[XN], double t_anchor[XN]) {
  /* lam: the multipliers of the possible rows (k = 0..XNR-1, NLP row @P@_row[k]) */
  double p[XNP], lbx[XNX], ubx[XNX], sc[2 + XN], raw[3 * XN], x[XNX], lam[XNR], v, Lr, Fr, s = 0.0;
  int i, j, k, status;
  if (!@P@_in_domain(target)) { state->status = 3; return 3; }
  @P@_prep(target, p, lbx, ubx, sc);
  Lr = sc[0]; Fr = sc[1];
  /* WarmStart.predicted: the secant through the last two solutions when the path goes straight on */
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
  @P@_predict_lam(state->lam_g, state->prev_lam_g, s, lam);
  status = @P@_newton(p, lbx, ubx, state->x_at, state->g_at, x, lam, &state->residual, &state->iterations);
  state->status = status;
  if (status == 0) { /* the new solution; the old one becomes the previous */
    for (i = 0; i < XN; ++i) {
      double H = x[i] * Fr, V = x[XN + i] * Fr, L0 = x[2 * XN + i] * Lr;
      if (L0_out) L0_out[i] = L0;
      if (t_end) t_end[i] = sqrt(H * H + (@P@_w[i] * L0 - V) * (@P@_w[i] * L0 - V)); /* cable.tensions */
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
    for (j = 0; j < XNG; ++j) { state->prev_lam_g[j] = state->lam_g[j]; state->lam_g[j] = 0.0; }
    for (k = 0; k < XNR; ++k) state->lam_g[@P@_row[k]] = lam[k];
  }
  return status;
}
"""


def c_source(b: Baked, pre: str, start_state: dict, iterations: int, functions=None) -> str:
    """The .c file: CasADi's code generation of ``functions`` = (prep, eval) (default: built here,
    named <pre>_nlp_prep and <pre>_nlp_eval) and the Newton step."""
    prep, ev = functions or (prep_function(b, f"{pre}_nlp_prep"), eval_function(b, f"{pre}_nlp_eval"))
    cg = ca.CodeGenerator(f"{pre}_nlp.c", {"with_header": False})
    cg.add(prep)
    cg.add(ev)
    generated = cg.dump()
    n, rows = b.n, b.rows
    fixvar = [0] * b.nx
    for i, _ in b.fixed:
        fixvar[2 * n + i] = 1
    subs = {
        "@P@": pre, "@M@": pre.upper(), "@NP@": str(b.np_), "@NR@": str(rows.size),
        "@AX@": _arr(b.anchors[:, 0]), "@AY@": _arr(b.anchors[:, 1]), "@W@": _arr(b.w),
        "@SIDE@": _arr(b.side, lambda v: str(int(v))), "@ROWS@": _arr(rows, str),
        "@LBG@": _arr(b.lbg[rows]), "@UBG@": _arr(b.ubg[rows]), "@FIXVAR@": _arr(fixvar, str),
        "@ORDER@": _arr(b.block()[0], str), "@BLOCK@": _arr(b.block()[1], str),
        "@CHECK_HULL@": str(int(b.check_hull)), "@HULL0@": str(int(b.hull)),
        "@START@": c_state_initializer(start_state), "@POSTOL@": repr(POSITION_TOL), **work_subs(prep, ev),
    }
    driver = _DRIVER
    for k, v in subs.items():
        driver = driver.replace(k, v)
    assert "@" not in driver, "unsubstituted placeholder"
    return source_head(pre) + generated + driver


# --------------------------------------------------------------------------- the export
def files_of(name: str) -> tuple[str, ...]:
    """The file names an export of the scenario ``name`` writes."""
    pre = f"cdpm_{slug(name)}"
    return (f"{pre}.c", f"{pre}.h", "README.txt")


def default_start(scenario) -> tuple[float, float]:
    """The scenario's first target off every anchor's vertical, else the centroid of the anchors'
    x, below them by half their width."""
    a = scenario.robot.anchors
    for t in scenario.targets or ():
        dx = np.abs(float(t[0]) - a[:, 0])
        if np.all(dx > 1e-9 * max(1.0, scenario.robot.span)):
            return (float(t[0]), float(t[1]))
    width = float(np.ptp(a[:, 0])) or 1.0
    return (float(a[:, 0].mean()), float(a[:, 1].min()) - 0.5 * width)


@dataclass(frozen=True)
class Export:
    """What ``export_c`` produced: the files' text by name, the prefix, the start solution (``start``:
    the target [m], or for a body robot the pose: position [m], then angles [rad])."""

    files: dict[str, str]
    prefix: str
    baked: Baked  # export_body.BodyBaked for a body robot
    start: tuple[float, ...]
    state: dict
    iterations: int


def build_export(scenario, objective: str | None = None, iterations: int = DEFAULT_ITERATIONS,
                 start=None, lambda_max: float | None = None) -> Export:
    """The C export of a scenario (nothing written): the start solution by the Python solver, then
    the generated code. UsageError on bad arguments or an unusable start."""
    from .inverse import InverseSolver

    settings = scenario.inverse
    obj = settings.objective if objective is None else objective
    if obj not in OBJECTIVES:
        raise UsageError(f"--objective: must be one of {', '.join(OBJECTIVES)}, got {obj!r}")
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise UsageError(f"--iterations: must be an integer >= 1, got {iterations!r}")
    lm = settings.lambda_max if lambda_max is None else float(lambda_max)
    if not lm > 0:
        raise UsageError(f"--lambda-max: must be > 0, got {lm!r}")
    st = default_start(scenario) if start is None else (float(start[0]), float(start[1]))
    if not all(math.isfinite(v) for v in st):
        raise UsageError("--start: must be two finite numbers X Y")
    robot = scenario.robot
    fx = tuple((i - 1, lam) for i, lam in normalize_fixed(settings.fixed, robot.n))
    b = bake(robot, settings, obj, lm, fx, st)  # refuses a start on an anchor's vertical before solving
    res = InverseSolver(robot, settings).solve(st, objective=obj, lambda_max=lm, required=False)
    if not res.reached or res.warm is None:
        why = res.reason or res.status.value
        raise UsageError(f"--start: the target ({st[0]:g}, {st[1]:g}) is not reached ({why}); choose another "
                         "start inside the workspace")
    if not getattr(res, "optimal", True):
        raise UsageError(f"--start: the solution at ({st[0]:g}, {st[1]:g}) is not certified optimal; choose "
                         "another start")
    state = state_of(res)
    if state["lam_g"].size != b.ng or state["x_at"].size != b.nx:
        raise UsageError("--start: the solution at the start has no certified active set of this problem; "
                         "choose another start")
    pre = f"cdpm_{slug(scenario.name)}"
    prep, ev = prep_function(b, f"{pre}_nlp_prep"), eval_function(b, f"{pre}_nlp_eval")
    stack = stack_bytes(b, int(ev.sz_w()) + int(ev.sz_arg()) + int(ev.sz_res()))
    files = {f"{pre}.c": c_source(b, pre, state, iterations, (prep, ev)),
             f"{pre}.h": header_text(b, pre, scenario.name, iterations, st, stack),
             "README.txt": readme_text(b, pre, scenario.name, iterations, st)}
    return Export(files, pre, b, st, state, iterations)


def export_c(scenario, out, **kw) -> tuple[Export, list[Path]]:
    """Write the export of ``build_export(scenario, **kw)`` (``export_body.build_export`` for a
    spatial or rigid-platform scenario) into folder ``out`` (each file atomically, once all are
    generated); returns it and the paths written."""
    from .io import folder_problem, write_text

    out = Path(out)
    why = folder_problem(out, files_of(scenario.name))
    if why is not None:
        raise UsageError(f"--out: {why}")
    from .body_scenario import BodyScenario

    if isinstance(scenario, BodyScenario):
        from .export_body import build_export as build_body_export

        ex = build_body_export(scenario, **kw)
    else:
        ex = build_export(scenario, **kw)
    return ex, [write_text(out / name, text) for name, text in ex.files.items()]


def includes(source: str) -> list[str]:
    """The headers a C source includes."""
    return re.findall(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', source, flags=re.M)


def readme_text(b: Baked, pre: str, scenario_name: str, iterations: int, start) -> str:
    M = pre.upper()
    return f"""\
{pre}: inverse kinematics of '{scenario_name}' in C, for a controller
{'=' * (len(pre) + 48)}

Generated by `cdpm-nlp export`. Files: {pre}.h (the API), {pre}.c (the code: CasADi's code
generation of the NLP's functions and the Newton step). C99, the C standard library and libm only.

Build (together with your program):

    cc -O2 -std=c99 -c {pre}.c
    cc -O2 -std=c99 main.c {pre}.o -lm

Use: {pre}_init() loads the certified solution at the export's start target
({start[0]:.9g}, {start[1]:.9g}) m; then call {pre}_step() for each new target along the path,
from the previous solution (targets a few millimetres apart or less). Each step runs at most
{M}_ITERATIONS = {iterations} Newton iterations on the previous solution's active set and
certifies the answer as cdpm_nlp does. Status 0: the state holds the new solution and the outputs
are valid. Status 1 (active set changed), 2 (not certified), 3 (outside the exported domain): the
state is unchanged; solve that target with the Python tool
(`InverseSolver.solve(target, warm=previous.warm)`) and load its answer into the state
(`cdpm_nlp.export.state_of(result)` gives every field in the struct's layout).

Minimal example (main.c):

    #include <stdio.h>
    #include "{pre}.h"

    int main(void) {{
        {pre}_state s;
        double L0[{M}_N], t_end[{M}_N], t_anchor[{M}_N];
        int k, i;
        {pre}_init(&s);
        for (k = 1; k <= 100; ++k) {{
            double target[2] = {{s.target[0] + 1e-4, s.target[1]}};  /* the next set point [m] */
            int status = {pre}_step(target, &s, L0, t_end, t_anchor);
            if (status != {M}_OK) {{
                fprintf(stderr, "step %d: %s\\n", k, {pre}_status_text(status));
                return 1;  /* fall back to the Python tool here */
            }}
            for (i = 0; i < {M}_N; ++i) printf("%.12f ", L0[i]);
            printf("\\n");
        }}
        return 0;
    }}

Domain: the robot, objective, sag bound and prescribed cables are fixed in the code, and so is on
which side of each anchor's vertical the target lies, and whether it is inside the anchors' hull
(where the default tension caps max_strain*EA apply). Near an anchor's vertical or a minimum end
tension the Python tool also scans the whole solution family for a better branch; this code follows
the local optimum it starts from.
"""
