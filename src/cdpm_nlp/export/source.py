"""The generated files of an export, for every strategy: the .c file (CasADi's code generation of
the strategy's two functions, then the hand-written step: ``FRAME`` around the strategy's pieces and
the generic Newton method of ``export.core``), the header and the README (``export.text``).

A strategy (``export.scan``, ``export.pose``) supplies: ``INPUT`` (what its step takes) and
``STATE`` (the state's own fields), ``start_of`` and ``solve_start`` (the start input, the Python
solve there: for ``export.build``), ``state_of``, ``prep_function`` and ``eval_function`` (the NLP's
data at the step's input, its KKT pieces), ``step_subs`` (the C of its domain check, predictor and
accepted solution, its constant arrays), ``step_doubles`` (the stack its step's own arrays take)
and ``words`` (what its texts say).

The state struct is the strategy's fields, then lam_g, x_at, g_at, has_prev, the previous solution
(``prev_`` and each of those fields, prev_lam_g) and the last step's residual, iterations, status.
"""
from __future__ import annotations

import re

import casadi as ca
import numpy as np

from cdpm_nlp.export.core import CORE, TABLES, _arr, _num, generated_code, source_head, work_subs
from cdpm_nlp.export.linalg import check_arrowhead
from cdpm_nlp.export.text import header_text, readme_text

INT_FIELDS = ("x_at", "g_at", "has_prev")

FRAME = r"""
/* ------------------------------------------------------------------------------------------------
 * The Newton step and its certification (the hand-written part of the export; cdpm_nlp.export).
 * ------------------------------------------------------------------------------------------------ */
#define XN @M@_N
@MACROS@#define XNX @M@_NX
#define XNG @M@_NG
#define XNR @NR@                /* the rows that can be active (a finite bound) */
#define XNP @NP@
#define XNK (XNX + XNR)        /* KKT unknowns at most */
@CONSTANTS@""" + TABLES + r"""
const char *@P@_status_text(int status) {
  switch (status) {
    case 0: return "certified";
    case 1: return "the active set changed: solve this @IN@ with the Python tool";
    case 2: return "not certified (no convergence, singular, non-finite or not a strict minimum): solve this @IN@ with the Python tool";
    case 3: return "@OUTSIDE@";
    default: return "unknown status";
  }
}
@HELPERS@""" + CORE + r"""
int @P@_step(const double @IN@[@NIN@], @P@_state *state, double L0_out[XN], double t_end[XN], double t_anchor[XN]) {
@LOCALS@  int i, j, k, status;
@GUARD@  @P@_prep(@IN@, p, lbx, ubx, sc);
  Lr = sc[0]; Fr = sc[1];
@PREDICT@  @P@_predict_lam(state->lam_g, state->prev_lam_g, s, lam);
  status = @P@_newton(p, lbx, ubx, state->x_at, state->g_at, x, lam, &state->residual, &state->iterations);
  state->status = status;
  if (status == 0) { /* the new solution; the old one becomes the previous */
@ACCEPT@    for (j = 0; j < XNG; ++j) { state->prev_lam_g[j] = state->lam_g[j]; state->lam_g[j] = 0.0; }
    for (k = 0; k < XNR; ++k) state->lam_g[@P@_row[k]] = lam[k];
  }
  return status;
}
"""


def state_fields(strategy) -> tuple[str, ...]:
    """The state struct's fields (those of ``state_of``), in order."""
    own = tuple(name for name, _, _ in strategy.STATE)
    return own + ("lam_g", "x_at", "g_at", "has_prev") + tuple(f"prev_{k}" for k in own) + ("prev_lam_g",)


def c_initializer(strategy, state: dict) -> str:
    """A state as a C initializer of the generated struct (the last step's fields zero)."""
    def one(v, ints):
        if np.ndim(v) == 0:
            return str(int(v)) if ints else _num(float(v))
        return "{" + ", ".join(str(int(x)) if ints else _num(float(x)) for x in np.ravel(v)) + "}"

    parts = [one(state[k], k in INT_FIELDS) for k in state_fields(strategy)]
    return "{" + ", ".join(parts + ["0.0", "0", "0"]) + "}"


def fill(template: str, subs: dict[str, str]) -> str:
    """``template`` with its @...@ placeholders replaced, in the order of ``subs``."""
    for k, v in subs.items():
        template = template.replace(k, v)
    if re.search(r"@[A-Z_]+@", template):
        raise RuntimeError("export: unsubstituted placeholder")  # pragma: no cover
    return template


def stack_bytes(strategy, b, npar: int, ev) -> int:
    """An estimate of the stack the step uses (its arrays, those of the functions it calls)."""
    nx, nr = b.nx, b.rows.size
    nk = nx + nr
    eval_work = int(ev.sz_w()) + int(ev.sz_arg()) + int(ev.sz_res())
    doubles = (npar + 3 * nx + strategy.step_doubles(b) + 3 * nr + nr * nx + 3 * nx * nx + 2 * nk + nk * nk  # step
               + max(nk * nk + nk, 5 * nx * nx + nx, eval_work))  # the largest callee: solve, checks, eval
    ints = 3 * nx + 3 * nr + 3 * nk + b.n
    return 8 * doubles + 4 * ints


def functions(strategy, b, pre: str) -> tuple[ca.Function, ca.Function]:
    """The strategy's two functions, named <pre>_nlp_prep and <pre>_nlp_eval."""
    return strategy.prep_function(b, f"{pre}_nlp_prep"), strategy.eval_function(b, f"{pre}_nlp_eval")


def c_source(strategy, b, pre: str, start_state: dict, iterations: int, fns=None) -> str:
    """The .c file: CasADi's code generation of ``fns`` = (prep, eval) (default: ``functions``), then
    the Newton step (``iterations`` is the header's macro, which the step reads)."""
    prep, ev = fns or functions(strategy, b, pre)
    cg = ca.CodeGenerator(f"{pre}_nlp.c", {"with_header": False})
    cg.add(prep)
    cg.add(ev)
    generated = generated_code(cg)
    rows = b.rows
    order, block = b.block()
    check_arrowhead(ev, order, block, b.nx, b.n)
    subs = {**strategy.step_subs(b),  # the strategy's C first: its own placeholders are filled below
            "@P@": pre, "@M@": pre.upper(), "@NP@": str(int(prep.size1_out(0))), "@NR@": str(rows.size),
            "@ROWS@": _arr(rows, str), "@LBG@": _arr(b.lbg[rows]), "@UBG@": _arr(b.ubg[rows]),
            "@ORDER@": _arr(order, str), "@BLOCK@": _arr(block, str),
            "@START@": c_initializer(strategy, start_state), **work_subs(prep, ev)}
    return source_head(pre) + generated + fill(FRAME, subs)


def generate(strategy, b, pre: str, name: str, state: dict, iterations: int, start) -> dict[str, str]:
    """The files of an export by name: ``<pre>.c``, ``<pre>.h``, README.txt."""
    prep, ev = functions(strategy, b, pre)
    words = strategy.words(b, start)
    stack = stack_bytes(strategy, b, int(prep.size1_out(0)), ev)
    return {f"{pre}.c": c_source(strategy, b, pre, state, iterations, (prep, ev)),
            f"{pre}.h": header_text(words, b, pre, name, iterations, stack),
            "README.txt": readme_text(words, pre, name, iterations)}
