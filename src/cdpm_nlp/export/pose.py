"""The export strategy of every robot but the planar point mass (spatial robots and rigid
platforms: ``inverse.pose_nlp``'s NLP in per-cable h, V and L0): the constants of the code
(``BodyBaked``), its two CasADi functions (the NLP's parameters as functions of the pose, mirroring
``BodyProblemData.data``, and its KKT pieces), the start solve, the state's layout, and the step's
own C: the secant predictor through the last two solutions and the accepted solution
(``export.source`` puts them around the generic Newton step, whose LU factorisation goes by cable
blocks: cable i's unknowns (h_i, V_i, L0_i) and rows couple only with the border, the balance rows
and the epigraph variable).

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

from cdpm_nlp.errors import UsageError
from cdpm_nlp.export.core import _arr, kkt_eval_function
from cdpm_nlp.export.text import Words, position_text
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.inverse.pose_nlp import BodyProblemData, build, check_fixed, horizontal_basis
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.statics.pose_equations import rotation_sx

INPUT = "pose"  # what the step takes

# the state's own fields: (name, C size, comment) (``export.source.state_fields``)
STATE = (("pose", "{M}_NQ", "the pose of this solution (@POSE_DOC@)"),
         ("u", "{M}_N * {M}_DIM", "per cable: its @H_DOC@; then V [N]"),
         ("L0", "{M}_N", "unstretched cable lengths [m]"))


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
        ``export.scan_bake.Baked.block``)."""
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


def step_doubles(b: BodyBaked) -> int:
    """The doubles of the step's own arrays beyond p, lbx, ubx, x, lam (``source.stack_bytes``)."""
    return b.n * b.robot.dim + 2 * b.n + 2


def words(b: BodyBaked, pose) -> Words:
    r = b.robot
    pose_doc = ("position x, y, z [m]" if r.dim == 3 else "position x, y [m]") + (
        (", then roll, pitch, yaw [rad] (R = Rz(yaw) Ry(pitch) Rx(roll))" if r.dim == 3 else ", then theta [rad]")
        if r.rigid else "")
    h = "horizontal tension of each cable [N]: " + (
        "(hx, hy), the cable's pull on its anchor is -(hx, hy) horizontally" if r.dim == 3
        else "H, > 0 when the cable runs toward +x from its anchor")
    state = tuple((f"{k}[{n}]", c.replace("@POSE_DOC@", pose_doc).replace("@H_DOC@", h)) for k, n, c in STATE)
    basis = ", and so is the basis of the horizontal force balance (that of the start pose)" if r.dim == 3 else ""
    return Words(
        what=INPUT, n_in="{M}_NQ", kind=f"{'spatial' if r.dim == 3 else 'planar'} "
                                         f"{'rigid platform' if r.rigid else 'point mass'}",
        start=position_text(r.dim, r.rigid, pose), input_doc=pose_doc, fixed=tuple(b.fixed),
        macros=(("DIM", str(r.dim), "dimension: 2 planar (gravity -y), 3 spatial (gravity -z)"),
                ("NQ", str(b.nq), "pose entries")),
        nx_doc="NLP variables: per cable h and V (over the weight carried), then L0 (over the largest chord)",
        nlp="inverse.pose_nlp", outside="the pose is not finite", outside_short="pose not finite", state=state,
        predictor="secant", fallback="BodyInverse.solve(position, angles, warm=previous)", end="platform",
        input_note=f" (position [m] then {'angles [rad]' if r.rigid else 'no angles: a point mass'})",
        domain=f"Domain: the robot, objective, sag bound and prescribed cables are fixed in the code{basis}. The "
               "Python tool also certifies unreachability and runs a multistart where a local answer is not "
               "found; this code follows the local optimum it starts from.")


def step_subs(b: BodyBaked) -> dict[str, str]:
    """The step's own C (``export.source.FRAME``'s strategy placeholders) and its constants."""
    return {"@MACROS@": "#define XD @M@_DIM\n#define XNQ @M@_NQ\n", "@CONSTANTS@": CONSTANTS, "@HELPERS@": "\n",
            "@LOCALS@": LOCALS, "@GUARD@": GUARD, "@PREDICT@": PREDICT, "@ACCEPT@": ACCEPT, "@IN@": INPUT,
            "@NIN@": "XNQ", "@OUTSIDE@": "pose not finite", "@W@": _arr(b.robot.weight_per_length),
            "@FIXVAR@": _arr([0] * b.nx, str)}


CONSTANTS = r"""
static const double @P@_w[XN] = @W@;
"""

LOCALS = r"""  double p[XNP], lbx[XNX], ubx[XNX], sc[2 + XN], u[XN * XD], L0[XN], x[XNX], lam[XNR], v, Lr, Fr, s = 0.0;
"""

GUARD = r"""  for (i = 0; i < XNQ; ++i) if (!isfinite(pose[i])) { state->status = 3; return 3; }
"""

PREDICT = r"""  /* the secant through the last two solutions when the pose moves straight on */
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
"""

ACCEPT = r"""    for (i = 0; i < XN; ++i) {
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
"""

def start_of(scenario, start=None, orientation=None) -> tuple[np.ndarray, np.ndarray]:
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


def solve_start(scenario, objective: str, lambda_max: float, start) -> tuple[BodyBaked, object]:
    """(the export's constants, the Python solver's result) at the start pose ``start`` = (position
    [m], angles [rad]); UsageError for a robot whose orientation is not an input."""
    r, settings = scenario.robot, scenario.inverse
    if r.orientation_from_equilibrium:
        raise UsageError(f"export: the orientation of '{scenario.name}' follows from equilibrium (fewer cables than "
                         "degrees of freedom); the export needs a robot whose orientation is an input")
    pos, ang = start
    fx = check_fixed(settings.fixed, r)
    res = BodyInverse(r, settings).solve(pos, ang if r.rigid else None, objective=objective, lambda_max=lambda_max)
    return bake(r, settings, objective, lambda_max, fx, pos, ang), res
