"""The generic part of the exported C (``cdpm-nlp export``), shared by every robot kind: Newton's
method on an active set with ``compiled.newton.solve``'s certification, on the linear algebra of
``export.linalg`` (the KKT matrix factorised by cable blocks, the second-order check). The strategy-specific
part (the state, the domain, the predictor, the outputs) is in ``export.scan`` (planar point mass) and
``export.pose`` (every other kind), put together by ``export.source``.

Placeholders: @P@ (the prefix), @M@ (its upper case), @EVAL_ARG@, @EVAL_RES@, @EVAL_IW@,
@EVAL_W@ (the work sizes of <prefix>_nlp_eval), @STOP_P@, @STOP_D@, @TOL_P@, @TOL_D@ (the
convergence and certification tolerances); macros XN (cables), XNX, XNG, XNR, XNP, XNK and the
constant arrays of ``TABLES`` (@P@_row, @P@_lbg, @P@_ubg, @P@_fixvar, @P@_order, @P@_block, the start
state and @P@_init) come first.

Also the Python pieces every export shares: the tolerances, the default iteration count, the
scenario name as a C identifier, C literals and the ``Export`` record.
"""
import math
import re
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from cdpm_nlp.export.linalg import LINALG

DEFAULT_ITERATIONS = 4
TOL_PRIMAL = 1e-12  # max |g - b| on the active rows (scaled: lengths over the largest chord)
TOL_DUAL = 1e-10  # max |grad f + J' lam| on the free variables (scaled)
STOP_PRIMAL, STOP_DUAL = 1e-14, 1e-12  # compiled.newton.solve's convergence test: no further step needed


def slug(name: str) -> str:
    """A scenario name as a C identifier part: lower case, [a-z0-9_]."""
    s = re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")
    return s or "robot"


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


@dataclass(frozen=True)
class Export:
    """What ``export_c`` produced: the files' text by name, the prefix, the start solution (``start``:
    the target [m], or for a body robot the pose: position [m], then angles [rad])."""

    files: dict[str, str]
    prefix: str
    baked: Any  # the strategy's: export.scan_bake.Baked, export.pose.BodyBaked
    start: tuple[float, ...]
    state: dict
    iterations: int


def work_subs(prep, ev) -> dict[str, str]:
    """The placeholders of ``CORE`` and of the prep call: tolerances and the generated functions'
    work sizes."""
    return {"@STOP_P@": repr(STOP_PRIMAL), "@STOP_D@": repr(STOP_DUAL), "@TOL_P@": repr(TOL_PRIMAL),
            "@TOL_D@": repr(TOL_DUAL),
            "@EVAL_ARG@": str(ev.sz_arg()), "@EVAL_RES@": str(ev.sz_res()), "@EVAL_IW@": str(ev.sz_iw()),
            "@EVAL_W@": str(ev.sz_w()), "@PREP_ARG@": str(prep.sz_arg()), "@PREP_RES@": str(prep.sz_res()),
            "@PREP_IW@": str(prep.sz_iw()), "@PREP_W@": str(prep.sz_w())}


def kkt_eval_function(fn, nx: int, ng: int, npar: int, rows: np.ndarray, name: str) -> ca.Function:
    """(x, lam_g[rows], p) -> (grad f, g[rows], J[rows, :], Hessian of the Lagrangian), dense
    (column-major), on the rows that can be active (the others have lam = 0), from an NLP's own
    ``compiled.newton.kkt_function`` ``fn``: the same expressions as the Python Newton method, with common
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


_C_DEFINITION = re.compile(r"^(?:static |CASADI_SYMBOL_EXPORT )?[A-Za-z_][\w *]*?\b(\w+)\(([^()]*)\)\s*\{\s*$", re.M)
_C_PARAMETER = re.compile(r"(\w+)\s*(?:\[[^\]]*\]\s*)*$")


def generated_code(cg: ca.CodeGenerator) -> str:
    """CasADi's generated C with ``(void)p;`` for every parameter ``p`` a function never reads
    (CasADi's uniform signatures leave ``iw``, ``w`` and ``mem`` unused), so that the export
    compiles without a warning under ``-std=c99 -Wall -Wextra -pedantic`` (controllers build with
    ``-Werror``)."""
    source, out, pos = cg.dump(), [], 0
    for m in _C_DEFINITION.finditer(source):
        params = [p.strip() for p in m.group(2).split(",")]
        names = [n.group(1) for n in map(_C_PARAMETER.search, (p for p in params if p and p != "void")) if n]
        end = source.find("\n}", m.end())
        body = source[m.end():len(source) if end < 0 else end]
        unused = [n for n in names if not re.search(rf"\b{n}\b", body)]
        out += [source[pos:m.end()]] + (["\n  " + " ".join(f"(void){n};" for n in unused)] if unused else [])
        pos = m.end()
    return "".join(out) + source[pos:]


def source_head(pre: str) -> str:
    """The first lines of a generated .c file."""
    return (f"/* {pre}.c: generated by `cdpm-nlp export` (cdpm_nlp); C99, the C standard library and libm only.\n"
            f" * The first part is CasADi's code generation of the NLP's functions, the second the Newton step. */\n"
            f"#include <math.h>\n#include <string.h>\n#include \"{pre}.h\"\n\n")

TABLES = r"""
static const int @P@_row[XNR] = @ROWS@;            /* the possible rows among the NLP's XNG */
static const double @P@_lbg[XNR] = @LBG@, @P@_ubg[XNR] = @UBG@;
static const unsigned char @P@_fixvar[XNX] = @FIXVAR@; /* prescribed variables (lbx == ubx) */
static const int @P@_order[XNK] = @ORDER@;         /* KKT unknowns grouped by cable (the Baked.block of the export) */
static const int @P@_block[XNK] = @BLOCK@;         /* their blocks: the cable, or XN for the border */
static const @P@_state @P@_start = @START@;

void @P@_init(@P@_state *state) {
  memcpy(state, &@P@_start, sizeof(@P@_state));
}
"""

CORE = r"""
/* The NLP's parameters, bounds and scales at a target or pose (the generated <prefix>_nlp_prep). */
static void @P@_prep(const double *in, double *p, double *lbx, double *ubx, double *sc) {
  const casadi_real *arg[@PREP_ARG@];
  casadi_real *res[@PREP_RES@];
  casadi_int iw[@PREP_IW@ + 1];
  casadi_real w[@PREP_W@ + 1];
  arg[0] = in;
  res[0] = p; res[1] = lbx; res[2] = ubx; res[3] = sc;
  @P@_nlp_prep(arg, res, iw, w, 0);
}

""" + LINALG + r"""
static void @P@_evaluate(const double *x, const double *lam, const double *p, double *gf, double *g, double *J,
                         double *HL) {
  const casadi_real *arg[@EVAL_ARG@];
  casadi_real *res[@EVAL_RES@];
  casadi_int iw[@EVAL_IW@ + 1];
  casadi_real w[@EVAL_W@ + 1];
  arg[0] = x; arg[1] = lam; arg[2] = p;
  res[0] = gf; res[1] = g; res[2] = J; res[3] = HL;
  @P@_nlp_eval(arg, res, iw, w, 0);
}

/* The KKT system of the unknowns sel[0..m-1] (variables u < XNX, rows XNX + k):
 * [[HL_FF, J_EF'], [J_EF, 0]] (dx_F, lam_E) = (-grad f_F, b_E - g_E), row-major with stride XNK,
 * block-arrowhead by the blocks bs[0..nb] (@P@_kkt_solve): a block's row is gathered on its block's
 * and the border's columns, zero elsewhere; a border row on all. */
static void @P@_assemble(int m, int nb, const int *bs, const int *sel, const double *gf, const double *g,
                         const double *J, const double *HL, const double *bnd, double *K, double *rhs) {
  int i, j, q, b0 = bs[nb - 1];
  for (q = 0; q < nb; ++q) {
    const int lo = q < nb - 1 ? bs[q] : 0, hi = q < nb - 1 ? bs[q + 1] : b0;
    for (i = bs[q]; i < bs[q + 1]; ++i) {
      int a = sel[i];
      double *Ki = K + i * XNK;
      if (lo > 0) memset(Ki, 0, sizeof(double) * (size_t)lo);
      if (b0 > hi) memset(Ki + hi, 0, sizeof(double) * (size_t)(b0 - hi));
      if (a < XNX) {
        const double *Ha = HL + a * XNX, *Ja = J + a * XNR; /* column a of HL (symmetric) and of J */
        for (j = lo; j < hi; ++j) Ki[j] = sel[j] < XNX ? Ha[sel[j]] : Ja[sel[j] - XNX];
        for (j = b0; j < m; ++j) Ki[j] = sel[j] < XNX ? Ha[sel[j]] : Ja[sel[j] - XNX];
        rhs[i] = -gf[a];
      } else {
        const int r = a - XNX;
        for (j = lo; j < hi; ++j) Ki[j] = sel[j] < XNX ? J[sel[j] * XNR + r] : 0.0;
        for (j = b0; j < m; ++j) Ki[j] = sel[j] < XNX ? J[sel[j] * XNR + r] : 0.0;
        rhs[i] = bnd[r] - g[r];
      }
    }
  }
}

/* The possible rows' multipliers predicted as the variables: the secant (factor s) through the
 * state's last two, lam_g and prev_lam_g (by NLP row). */
static void @P@_predict_lam(const double *lam_g, const double *prev_lam_g, double s, double *lam) {
  int k;
  for (k = 0; k < XNR; ++k) {
    int row = @P@_row[k];
    lam[k] = lam_g[row] + s * (lam_g[row] - prev_lam_g[row]);
  }
}

/* Newton's method on the KKT system of an active set, then compiled.newton.solve's certification.
 * x_at, g_at: the active set by NLP variable and row (-1 at the lower bound, +1 at the upper, 0 free
 * or inactive); x (XNX, scaled): the start, within the bounds (the fixed variables are set here);
 * lam (XNR, on the possible rows): the predicted multipliers (set to 0 here on inactive rows).
 * Returns 0 (certified: x and lam hold the solution), 1 (the active set changed) or 2 (not
 * certified); *residual (the KKT residual norm) and *iterations are set unless the active set
 * itself is unusable (status 1 at once). */
static int @P@_newton(const double *p, const double *lbx, const double *ubx, const signed char *x_at,
                      const signed char *g_at, double *x, double *lam, double *residual, int *iterations) {
  double bnd[XNR], gf[XNX], g[XNR], J[XNR * XNX + 1], HL[XNX * XNX];
  double K[XNK * XNK], rhs[XNK], HF[XNX * XNX], JE[XNX * XNX + 1], lam_x[XNX];
  int fi[XNX], ei[XNR + 1], sel[XNK], free_[XNX], eq[XNR + 1], nf = 0, ne = 0, m = 0, i, j, k, it, status = 0;
  int bs[XNK + 1], nb = 0, last = -1;
  double rp = 0.0, rd = 0.0, nrm2 = 0.0, v, mtol, sl = 1e-10;
  /* the active set (compiled.newton.solve): variables at their bounds, active rows with their multipliers */
  for (i = 0; i < XNX; ++i) {
    int fixed = @P@_fixvar[i] || x_at[i] != 0;
    if (x_at[i] < 0 || (@P@_fixvar[i] && x_at[i] == 0)) x[i] = lbx[i];
    else if (x_at[i] > 0) x[i] = ubx[i];
    free_[i] = !fixed;
    if (!fixed) fi[nf++] = i;
  }
  for (k = 0; k < XNR; ++k) {
    int row = @P@_row[k], equality = @P@_lbg[k] == @P@_ubg[k];
    eq[k] = equality || g_at[row] != 0;
    bnd[k] = eq[k] ? ((g_at[row] > 0 && !equality) ? @P@_ubg[k] : @P@_lbg[k]) : 0.0;
    if (!eq[k]) lam[k] = 0.0;
    if (eq[k]) ei[ne++] = k;
  }
  for (j = 0; j < XNG; ++j) /* an active row without a bound: an active set of another problem */
    if (g_at[j] != 0) {
      for (k = 0; k < XNR && @P@_row[k] != j; ++k) ;
      if (k == XNR) return 1;
    }
  if (ne > nf) return 1; /* overdetermined: an active row must be released */
  for (k = 0; k < XNK; ++k) { /* the KKT unknowns of this active set, grouped by cable */
    int u = @P@_order[k];
    if (u < XNX ? free_[u] : eq[u - XNX]) {
      if (m == 0 || @P@_block[k] != last) { bs[nb++] = m; last = @P@_block[k]; }
      sel[m++] = u;
    }
  }
  bs[nb] = m;
  for (it = 0;; ++it) {
    @P@_evaluate(x, lam, p, gf, g, J, HL);
    rp = 0.0; rd = 0.0; nrm2 = 0.0;
    for (k = 0; k < ne; ++k) {
      v = g[ei[k]] - bnd[ei[k]];
      rp = fmax(rp, fabs(v));
      nrm2 += v * v;
      if (!isfinite(v)) rp = INFINITY;
    }
    for (k = 0; k < nf; ++k) {
      i = fi[k];
      v = gf[i];
      for (j = 0; j < ne; ++j) v += J[i * XNR + ei[j]] * lam[ei[j]];
      rd = fmax(rd, fabs(v));
      nrm2 += v * v;
      if (!isfinite(v)) rd = INFINITY;
    }
    if (!isfinite(rp) || !isfinite(rd)) { status = 2; break; }
    if (rp <= @STOP_P@ && rd <= @STOP_D@) break; /* compiled.newton.solve's convergence test */
    if (it == @M@_ITERATIONS) break;
    @P@_assemble(m, nb, bs, sel, gf, g, J, HL, bnd, K, rhs);
    if (@P@_kkt_solve(m, nb, bs, K, rhs) != 0) { status = 2; break; }
    for (i = 0; i < m; ++i) {
      if (sel[i] < XNX) x[sel[i]] += rhs[i];
      else lam[sel[i] - XNX] = rhs[i];
    }
  }
  if (status == 0 && !(rp <= @TOL_P@ && rd <= @TOL_D@)) status = 2;
  if (status == 0) {
    /* the first-order conditions of the full problem (compiled.newton.solve's certification) */
    for (i = 0; i < XNX; ++i) {
      v = 0.0;
      if (!free_[i]) {
        v = gf[i];
        for (k = 0; k < XNR; ++k) v += J[i * XNR + k] * lam[k];
        v = -v;
      }
      lam_x[i] = v;
    }
    v = 0.0;
    for (k = 0; k < XNR; ++k) v = fmax(v, fabs(lam[k]));
    mtol = 1e-10 * fmax(1.0, v);
    for (k = 0; k < XNR && status == 0; ++k) {
      int row = @P@_row[k];
      double lo = @P@_lbg[k], hi = @P@_ubg[k];
      if (!eq[k] && (g[k] < lo - sl * fmax(1.0, fabs(lo)) || g[k] > hi + sl * fmax(1.0, fabs(hi)))) status = 1;
      if (lo != hi && ((g_at[row] < 0 && lam[k] > mtol) || (g_at[row] > 0 && lam[k] < -mtol))) status = 1;
    }
    for (i = 0; i < XNX && status == 0; ++i) {
      if (free_[i] && (x[i] < lbx[i] - sl * fmax(1.0, fabs(lbx[i])) || x[i] > ubx[i] + sl * fmax(1.0, fabs(ubx[i]))))
        status = 1;
      if (!@P@_fixvar[i] && ((x_at[i] < 0 && lam_x[i] > mtol) || (x_at[i] > 0 && lam_x[i] < -mtol)))
        status = 1;
    }
  }
  if (status == 0 && nf > ne) { /* the second-order condition */
    for (k = 0; k < nf; ++k) {
      for (j = 0; j < nf; ++j) HF[k * nf + j] = HL[fi[j] * XNX + fi[k]];
      for (j = 0; j < ne; ++j) JE[j * nf + k] = J[fi[k] * XNR + ei[j]];
    }
    if (@P@_reduced_pd(nf, ne, HF, JE) != 1) status = 2;
  }
  *residual = sqrt(nrm2);
  *iterations = it;
  return status;
}
"""
