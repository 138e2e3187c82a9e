"""Standalone C for the controller of a body robot (spatial robots and rigid platforms, ``cdpm-nlp
export``): the certified Newton step of ``inverse.pose_nlp``'s NLP on a fixed active set.

The same design as the planar point mass's export (``export.paper``; the generic C is
``export.core.CORE``): CasADi's code generation of the NLP's parameters as functions of the pose
(mirroring ``BodyProblemData.data``) and of its KKT pieces, then a hand-written step: the secant
predictor through the last two solutions, at most K Newton iterations on the state's active set
(an LU factorisation by cable blocks: cable i's unknowns (h_i, V_i, L0_i) and rows couple only
with the border, the balance rows and the epigraph variable), and ``compiled.newton.solve``'s
certification (KKT residual, every bound and row, multiplier signs, the reduced Hessian positive
definite).

Compiled in: the robot, the objective, the sag bound, the prescribed cables, and for a spatial
robot the basis in which the horizontal force balance is stated (that of the start pose; the
balance is the same in any basis of the span of the cables' horizontal directions). Nothing else
of the start pose is, so the exported domain is every finite pose (status 3 only for non-finite
input); a pose where the basis no longer spans the cables' horizontal directions makes the KKT
matrix singular (status 2). The platform's orientation is an input: robots whose orientation
follows from equilibrium (or a free orientation) are not exported.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.inverse.pose_nlp import BodyProblemData, build, check_fixed, horizontal_basis
from cdpm_nlp.statics.pose_equations import rotation_sx
from cdpm_nlp.errors import UsageError
from cdpm_nlp.export.pose_text import header_text, readme_text
from cdpm_nlp.export.core import (CORE, DEFAULT_ITERATIONS, TABLES, Export, _arr, _num, generated_code, kkt_eval_function,
                                  slug, source_head, work_subs)
from cdpm_nlp.export.linalg import check_arrowhead
from cdpm_nlp.model.settings import OBJECTIVES

STATE_FIELDS = ("pose", "u", "L0", "lam_g", "x_at", "g_at", "has_prev", "prev_pose", "prev_u", "prev_L0",
                "prev_lam_g")


@dataclass(frozen=True)
class BodyBaked:
    """What the generated code fixes: the robot, the problem's settings, the horizontal basis and
    the NLP's bounds (constants of the pose: ``BodyProblemData.data``)."""

    robot: Robot
    objective: str
    lambda_max: float
    fixed: tuple[tuple[int, float], ...]  # (cable number from 1, Lambda)
    basis: np.ndarray  # (2 x rank) spatial; (0,) planar
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    tmax: np.ndarray
    tmin: np.ndarray

    @property
    def n(self) -> int:
        return self.robot.n

    @property
    def nq(self) -> int:
        return self.robot.dim + self.robot.n_angles

    @property
    def nx(self) -> int:
        return self.lbx.size

    @property
    def ng(self) -> int:
        return self.lbg.size

    @property
    def hrank(self) -> int:
        return self.basis.shape[1] if self.robot.dim == 3 else 1

    @property
    def rows(self) -> np.ndarray:
        """The rows that can be active (a finite bound)."""
        return np.flatnonzero(np.isfinite(self.lbg) | np.isfinite(self.ubg))

    def block(self) -> tuple[list[int], list[int]]:
        """(order, block) of the KKT unknowns grouped by cable, then the border (as
        ``export.paper_bake.Baked.block``)."""
        n, d, rows = self.n, self.robot.dim, self.rows
        nb = self.ng - 4 * n - n * d - (n if self.objective == "max" else 0)  # balance rows

        def cable_of_row(j):
            if j < n * d:
                return j // d
            return -1 if j < n * d + nb else (j - n * d - nb) % n
        order, block = [], []
        for c in range(n):
            mine = [c * d + k for k in range(d)] + [n * d + c]
            mine += [self.nx + k for k, j in enumerate(rows) if cable_of_row(j) == c]
            order += mine
            block += [c] * len(mine)
        border = list(range(n * d + n, self.nx)) + [self.nx + k for k, j in enumerate(rows) if cable_of_row(j) < 0]
        order += border
        block += [n] * len(border)
        if sorted(order) != list(range(self.nx + rows.size)):
            raise RuntimeError("export.pose: the KKT unknowns are not a partition")  # pragma: no cover
        return order, block


def bake(robot: Robot, settings, objective: str, lambda_max: float, fixed, position, angles) -> BodyBaked:
    data = BodyProblemData(robot, settings)
    prob = data.data(position, angles, lambda_max, objective, fixed, False, None)
    P = robot.attachment_world(position, angles)
    basis = horizontal_basis(robot, P) if robot.dim == 3 else np.zeros(0)
    return BodyBaked(robot, objective, float(lambda_max), tuple(fixed), basis, prob["lbx"].copy(),
                     prob["ubx"].copy(), prob["lbg"].copy(), prob["ubg"].copy(), data.tmax.copy(), data.tmin.copy())


def prep_function(b: BodyBaked, name: str) -> ca.Function:
    """pose -> (p, lbx, ubx, [Lr, Fr, l]): ``BodyProblemData.data`` as CasADi expressions (the
    bounds are constants)."""
    r, n, d = b.robot, b.n, b.robot.dim
    q = ca.SX.sym("pose", b.nq)
    t, ang = q[:d], q[d:]
    R = rotation_sx(ang, d) if r.rigid else ca.SX.eye(d)
    P = [t + ca.mtimes(R, ca.DM(r.attachments[i])) for i in range(n)]
    l = [ca.norm_2(P[i] - ca.DM(r.anchors[i])) for i in range(n)]
    Lr = l[0]
    for i in range(1, n):
        Lr = ca.fmax(Lr, l[i])
    Fr = r.weight + sum(float(r.weight_per_length[i]) * l[i] for i in range(n))
    capped, floored = np.isfinite(b.tmax), b.tmin > 0
    p = ([ca.SX(float(v)) / Lr for v in r.anchors.ravel(order="F")]
         + [ca.SX(float(v)) / Lr for v in r.attachments.ravel(order="F")]
         + [ca.SX(float(v)) / Lr for v in r.com]
         + [float(w) * Lr / Fr for w in r.weight_per_length] + [float(e) / Fr for e in r.EA] + [r.weight / Fr]
         + [t[k] / Lr for k in range(d)] + [ang[k] for k in range(r.n_angles)]
         + [(Fr / float(b.tmax[i])) ** 2 if capped[i] else ca.SX(0.0) for i in range(n)]
         + [(Fr / float(b.tmin[i])) ** 2 if floored[i] else ca.SX(1.0) for i in range(n)]
         + [ca.if_else(P[i][d - 1] > float(r.anchors[i, d - 1]), 1.0, 0.0) for i in range(n)]
         + [ca.SX(float(v)) for v in b.basis.ravel(order="F")])
    out = [ca.vertcat(*p), ca.DM(b.lbx), ca.DM(b.ubx), ca.vertcat(Lr, Fr, *l)]
    return ca.Function(name, [q], [ca.densify(ca.SX(o)) for o in out], ["pose"], ["p", "lbx", "ubx", "scales"])


def eval_function(b: BodyBaked, name: str) -> ca.Function:
    fn = build(b.robot, b.objective, False, b.hrank).kkt[0]
    npar = int(prep_function(b, "probe").size1_out(0))
    return kkt_eval_function(fn, b.nx, b.ng, npar, b.rows, name)


# --------------------------------------------------------------------------- states
def state_of(result) -> dict:
    """The C state of a reached ``InverseResult`` with its certified active set, by field of
    the generated struct: pose (position [m], angles [rad]), u (per cable h then V [N], as the NLP's
    variables), L0 [m], lam_g (scaled), x_at / g_at (-1 lower, +1 upper, 0 free or inactive)."""
    if not getattr(result, "reached", False) or result.duals is None or len(result.duals) < 4 \
            or result.duals[3] is None:
        raise UsageError("state: needs a reached inverse result with its certified active set")
    _, lam_g, _, act = result.duals[:4]
    c = result.cables
    u = np.concatenate([[*s.h, s.V] for s in c])
    ang = np.zeros(0) if result.angles is None or not result.robot.rigid else np.asarray(result.angles, float)
    pose = np.concatenate([np.asarray(result.position, float), ang])
    L0 = np.array([s.L0 for s in c])
    lam = np.asarray(lam_g, dtype=float)
    return {"pose": pose, "u": u, "L0": L0, "lam_g": lam,
            "x_at": np.where(act.x_lo, -1, np.where(act.x_hi, 1, 0)).astype(int),
            "g_at": np.where(act.g_lo, -1, np.where(act.g_hi, 1, 0)).astype(int),
            "has_prev": 0, "prev_pose": np.zeros_like(pose), "prev_u": np.zeros_like(u), "prev_L0": np.zeros_like(L0),
            "prev_lam_g": np.zeros_like(lam)}


def c_state_initializer(state: dict) -> str:
    def one(v, ints):
        if np.ndim(v) == 0:
            return str(int(v)) if ints else _num(float(v))
        return "{" + ", ".join(str(int(x)) if ints else _num(float(x)) for x in np.ravel(v)) + "}"

    return "{" + ", ".join([one(state[k], k in ("x_at", "g_at", "has_prev")) for k in STATE_FIELDS]
                           + ["0.0", "0", "0"]) + "}"


# --------------------------------------------------------------------------- the C source
_DRIVER = r"""
/* ------------------------------------------------------------------------------------------------
 * The Newton step of a body robot (the hand-written part of the export; cdpm_nlp.export_body).
 * ------------------------------------------------------------------------------------------------ */
#define XN @M@_N
#define XD @M@_DIM
#define XNQ @M@_NQ
#define XNX @M@_NX
#define XNG @M@_NG
#define XNR @NR@                /* the rows that can be active (a finite bound) */
#define XNP @NP@
#define XNK (XNX + XNR)        /* KKT unknowns at most */

static const double @P@_w[XN] = @W@;
""" + TABLES + r"""
const char *@P@_status_text(int status) {
  switch (status) {
    case 0: return "certified";
    case 1: return "the active set changed: solve this pose with the Python tool";
    case 2: return "not certified (no convergence, singular, non-finite or not a strict minimum): solve this pose with the Python tool";
    case 3: return "pose not finite";
    default: return "unknown status";
  }
}

""" + CORE + r"""
int @P@_step(const double pose[XNQ], @P@_state *state, double L0_out[XN], double t_end[XN], double t_anchor[XN]) {
  double p[XNP], lbx[XNX], ubx[XNX], sc[2 + XN], u[XN * XD], L0[XN], x[XNX], lam[XNR], v, Lr, Fr, s = 0.0;
  int i, j, k, status;
  for (i = 0; i < XNQ; ++i) if (!isfinite(pose[i])) { state->status = 3; return 3; }
  @P@_prep(pose, p, lbx, ubx, sc);
  Lr = sc[0]; Fr = sc[1];
  /* the secant through the last two solutions when the pose moves straight on */
  if (state->has_prev) {
    double n1 = 0.0, n2 = 0.0, dot = 0.0;
    for (i = 0; i < XNQ; ++i) {
      double a = state->pose[i] - state->prev_pose[i], b = pose[i] - state->pose[i];
      n1 += a * a; n2 += b * b; dot += a * b;
    }
    n1 = sqrt(n1); n2 = sqrt(n2);
    if (!(n1 == 0 || n2 == 0 || n2 > 2 * n1 || dot < 0.999 * n1 * n2)) s = n2 / n1;
  }
  for (i = 0; i < XN * XD; ++i) u[i] = state->u[i] + s * (state->u[i] - state->prev_u[i]);
  for (i = 0; i < XN; ++i) L0[i] = state->L0[i] + s * (state->L0[i] - state->prev_L0[i]);
  /* BodyProblemData.x0: in the new pose's scales, clipped to the bounds */
  for (i = 0; i < XN * XD; ++i) x[i] = fmin(fmax(u[i] / Fr, lbx[i]), ubx[i]);
  for (i = 0; i < XN; ++i) x[XN * XD + i] = fmin(fmax(L0[i] / Lr, lbx[XN * XD + i]), ubx[XN * XD + i]);
  if (XNX > XN * XD + XN) { /* 'max': the epigraph variable starts at the largest Lambda */
    v = -INFINITY;
    for (i = 0; i < XN; ++i) v = fmax(v, L0[i] / sc[2 + i]);
    x[XNX - 1] = v;
  }
  @P@_predict_lam(state->lam_g, state->prev_lam_g, s, lam);
  status = @P@_newton(p, lbx, ubx, state->x_at, state->g_at, x, lam, &state->residual, &state->iterations);
  state->status = status;
  if (status == 0) { /* the new solution; the old one becomes the previous */
    for (i = 0; i < XN; ++i) {
      double h2 = 0.0, V = x[i * XD + XD - 1] * Fr, L = x[XN * XD + i] * Lr;
      for (j = 0; j < XD - 1; ++j) h2 += (x[i * XD + j] * Fr) * (x[i * XD + j] * Fr);
      if (L0_out) L0_out[i] = L;
      if (t_end) t_end[i] = sqrt(h2 + (@P@_w[i] * L - V) * (@P@_w[i] * L - V)); /* statics.cable.tensions */
      if (t_anchor) t_anchor[i] = sqrt(h2 + V * V);
      L0[i] = L;
    }
    state->has_prev = 1;
    for (i = 0; i < XNQ; ++i) { state->prev_pose[i] = state->pose[i]; state->pose[i] = pose[i]; }
    for (i = 0; i < XN * XD; ++i) { state->prev_u[i] = state->u[i]; state->u[i] = x[i] * Fr; }
    for (i = 0; i < XN; ++i) { state->prev_L0[i] = state->L0[i]; state->L0[i] = L0[i]; }
    for (j = 0; j < XNG; ++j) { state->prev_lam_g[j] = state->lam_g[j]; state->lam_g[j] = 0.0; }
    for (k = 0; k < XNR; ++k) state->lam_g[@P@_row[k]] = lam[k];
  }
  return status;
}
"""


def c_source(b: BodyBaked, pre: str, start_state: dict, iterations: int, functions) -> str:
    prep, ev = functions
    cg = ca.CodeGenerator(f"{pre}_nlp.c", {"with_header": False})
    cg.add(prep)
    cg.add(ev)
    rows = b.rows
    order, block = b.block()
    check_arrowhead(ev, order, block, b.nx, b.robot.n)
    subs = {
        "@P@": pre, "@M@": pre.upper(), "@NP@": str(int(prep.size1_out(0))), "@NR@": str(rows.size),
        "@W@": _arr(b.robot.weight_per_length), "@ROWS@": _arr(rows, str), "@LBG@": _arr(b.lbg[rows]),
        "@UBG@": _arr(b.ubg[rows]), "@FIXVAR@": _arr([0] * b.nx, str), "@ORDER@": _arr(order, str),
        "@BLOCK@": _arr(block, str), "@START@": c_state_initializer(start_state), **work_subs(prep, ev),
    }
    driver = _DRIVER
    for k, v in subs.items():
        driver = driver.replace(k, v)
    if "@" in driver:
        raise RuntimeError("export.pose: unsubstituted placeholder")  # pragma: no cover
    return source_head(pre) + generated_code(cg) + driver


def start_pose(scenario, start=None, orientation=None) -> tuple[np.ndarray, np.ndarray]:
    """The export's start (position [m], angles [rad]) from ``start`` [m] and ``orientation`` [deg]
    (default: the scenario's first target, its orientation, else zero); UsageError on bad input."""
    r = scenario.robot
    first = scenario.targets[0] if scenario.targets else None
    if start is None:
        if first is None:
            raise UsageError("--start: the scenario has no targets; give a start position")
        pos = np.asarray(first.position, dtype=float)
        ang = first.angles if orientation is None else None
    else:
        pos = np.asarray(start, dtype=float).ravel()
        ang = None
    if pos.size != r.dim or not np.all(np.isfinite(pos)):
        raise UsageError(f"--start: expected {r.dim} finite coordinates, got {pos.size}")
    if orientation is not None:
        if not r.rigid:
            raise UsageError("--orientation: a point-mass robot has no orientation")
        o = np.asarray(orientation, dtype=float).ravel()
        if o.size != r.n_angles or not np.all(np.isfinite(o)):
            raise UsageError(f"--orientation: expected {r.n_angles} finite angles [deg], got {o.size}")
        ang = np.radians(o)
    return pos, (np.zeros(r.n_angles) if ang is None else np.asarray(ang, dtype=float))


def build_export(scenario, objective: str | None = None, iterations: int = DEFAULT_ITERATIONS, start=None,
                 orientation=None, lambda_max: float | None = None) -> Export:
    """The C export of a body scenario (nothing written): the start solution by the Python solver
    (``start`` [m], ``orientation`` [deg]; default: the scenario's first target), then the code."""
    r, settings = scenario.robot, scenario.inverse
    obj = settings.objective if objective is None else objective
    if obj not in OBJECTIVES:
        raise UsageError(f"--objective: must be one of {', '.join(OBJECTIVES)}, got {obj!r}")
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise UsageError(f"--iterations: must be an integer >= 1, got {iterations!r}")
    if r.orientation_from_equilibrium:
        raise UsageError(f"export: the orientation of '{scenario.name}' follows from equilibrium (fewer cables than "
                         "degrees of freedom); the export needs a robot whose orientation is an input")
    lm = settings.lambda_max if lambda_max is None else float(lambda_max)
    if not lm > 0:
        raise UsageError(f"--lambda-max: must be > 0, got {lm!r}")
    pos, ang = start_pose(scenario, start, orientation)
    fx = check_fixed(settings.fixed, r)
    res = BodyInverse(r, settings).solve(pos, ang if r.rigid else None, objective=obj, lambda_max=lm)
    if not res.reached or not res.optimal or res.duals is None or res.duals[3] is None:
        why = res.reason or ("not certified optimal" if res.reached else res.status.value)
        where = ", ".join(f"{v:g}" for v in pos)
        raise UsageError(f"--start: the pose ({where}) is not reached with a certified active set ({why}); "
                         "choose another start inside the workspace")
    b = bake(r, settings, obj, lm, fx, pos, ang)
    state = state_of(res)
    if state["lam_g"].size != b.ng or state["x_at"].size != b.nx:
        raise UsageError("--start: the solution at the start has no certified active set of this problem")
    active = int(np.sum((b.lbg == b.ubg) | (state["g_at"] != 0)))
    if active > int(np.sum(state["x_at"] == 0)):
        raise UsageError(f"--start: the optimum at the start is degenerate ({active} active constraints for "
                         f"{int(np.sum(state['x_at'] == 0))} free variables), which the Newton step cannot follow; "
                         "choose another start or objective")
    pre = f"cdpm_{slug(scenario.name)}"
    prep, ev = prep_function(b, f"{pre}_nlp_prep"), eval_function(b, f"{pre}_nlp_eval")
    pose = state["pose"]
    files = {f"{pre}.c": c_source(b, pre, state, iterations, (prep, ev)),
             f"{pre}.h": header_text(b, pre, scenario.name, iterations, pose),
             "README.txt": readme_text(b, pre, scenario.name, iterations, pose)}
    return Export(files, pre, b, tuple(float(v) for v in pose), state, iterations)
