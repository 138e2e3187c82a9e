"""What a planar point mass's C export (``export.scan``) fixes: the robot, the problem's settings
and the discrete features of the NLP at the start target (``Baked``, ``bake``), and the two CasADi
functions generated from them (the NLP's data at a target, its KKT pieces)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from cdpm_nlp.errors import UsageError
from cdpm_nlp.export.core import kkt_eval_function
from cdpm_nlp.inverse.scan_nlp import ProblemData, build_nlp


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
    """(x, lam_g[rows], p) -> (grad f, g[rows], J[rows, :], Hessian of the Lagrangian) of ``inverse.scan_nlp``'s
    NLP (``kkt_eval_function``)."""
    return kkt_eval_function(build_nlp(b.n, b.objective).kkt[0], b.nx, b.ng, b.np_, b.rows, name)
