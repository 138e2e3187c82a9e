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

The header, the step's C text and the README are in ``export_text``; the C shared with the body
robots' export in ``export_core``.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from cdpm_nlp.errors import UsageError
from cdpm_nlp.export.core import generated_code, kkt_eval_function, source_head, work_subs
from cdpm_nlp.export.linalg import check_arrowhead
from cdpm_nlp.export.paper_text import DRIVER, header_text, readme_text
from cdpm_nlp.inverse.scan_nlp import POSITION_TOL, ProblemData, build_nlp
from cdpm_nlp.model.robot import OBJECTIVES, normalize_fixed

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
        if sorted(order) != list(range(self.nx + rows.size)):
            raise RuntimeError("export: the KKT unknowns are not a partition")  # pragma: no cover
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


def c_source(b: Baked, pre: str, start_state: dict, iterations: int, functions=None) -> str:
    """The .c file: CasADi's code generation of ``functions`` = (prep, eval) (default: built here,
    named <pre>_nlp_prep and <pre>_nlp_eval) and the Newton step."""
    prep, ev = functions or (prep_function(b, f"{pre}_nlp_prep"), eval_function(b, f"{pre}_nlp_eval"))
    cg = ca.CodeGenerator(f"{pre}_nlp.c", {"with_header": False})
    cg.add(prep)
    cg.add(ev)
    generated = generated_code(cg)
    n, rows = b.n, b.rows
    order, block = b.block()
    check_arrowhead(ev, order, block, b.nx, n)
    fixvar = [0] * b.nx
    for i, _ in b.fixed:
        fixvar[2 * n + i] = 1
    subs = {
        "@P@": pre, "@M@": pre.upper(), "@NP@": str(b.np_), "@NR@": str(rows.size),
        "@AX@": _arr(b.anchors[:, 0]), "@AY@": _arr(b.anchors[:, 1]), "@W@": _arr(b.w),
        "@SIDE@": _arr(b.side, lambda v: str(int(v))), "@ROWS@": _arr(rows, str),
        "@LBG@": _arr(b.lbg[rows]), "@UBG@": _arr(b.ubg[rows]), "@FIXVAR@": _arr(fixvar, str),
        "@ORDER@": _arr(order, str), "@BLOCK@": _arr(block, str),
        "@CHECK_HULL@": str(int(b.check_hull)), "@HULL0@": str(int(b.hull)),
        "@START@": c_state_initializer(start_state), "@POSTOL@": repr(POSITION_TOL), **work_subs(prep, ev),
    }
    driver = DRIVER
    for k, v in subs.items():
        driver = driver.replace(k, v)
    if "@" in driver:
        raise RuntimeError("export: unsubstituted placeholder")  # pragma: no cover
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
    from cdpm_nlp.inverse.scan import InverseSolver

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
    from cdpm_nlp.io import folder_problem, write_text

    out = Path(out)
    why = folder_problem(out, files_of(scenario.name))
    if why is not None:
        raise UsageError(f"--out: {why}")
    from cdpm_nlp.model.platform_scenario import BodyScenario

    if isinstance(scenario, BodyScenario):
        from cdpm_nlp.export.pose import build_export as build_body_export

        ex = build_body_export(scenario, **kw)
    else:
        ex = build_export(scenario, **kw)
    return ex, [write_text(out / name, text) for name, text in ex.files.items()]


def includes(source: str) -> list[str]:
    """The headers a C source includes."""
    return re.findall(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', source, flags=re.M)
