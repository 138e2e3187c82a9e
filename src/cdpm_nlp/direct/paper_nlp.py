"""The direct problem's CasADi functions (``direct.paper``), built once per cable count: the dual Newton
step of the complementary energy with its feasible-start correction, the primal (position) form's
per-cable pieces, the IPOPT fallback, and the per-cable states (tensions, lengths, flexibilities)."""
from __future__ import annotations

from functools import lru_cache

import casadi as ca

from cdpm_nlp.statics import cable
from cdpm_nlp.compiled.fastcall import pack


@lru_cache(maxsize=None)
def _oracle(n: int):
    """Scaled complementary-energy objective for n cables (f), and one fused Newton step (step):
    f, the Newton direction on {sum H = 0, sum V = 1}, its decrement and f after the full step,
    as packed functions (``compiled.fastcall.pack``), built once per n.

    The Hessian is block diagonal (cable i's energy depends on (H_i, V_i) only), so the KKT system
    B_i du_i + lam = -g_i, sum du_i = -r (r the constraint residual) is solved in closed form with
    the 2x2 compliances C_i = B_i^-1: lam = (sum C_i)^-1 (r - sum C_i g_i), where g_i is the
    cable end's position in (x, -y) and -lam the new position estimate.
    """
    u = ca.SX.sym("u", 2 * n)
    ell, om, ka = ca.SX.sym("L0", n), ca.SX.sym("w", n), ca.SX.sym("EA", n)
    anc = ca.SX.sym("anchor", n, 2)
    f, g, comp, hess = 0, [], [], []
    for i in range(n):
        hv = ca.vertcat(u[i], u[n + i])
        e = cable.complementary_energy(u[i], u[n + i], ell[i], om[i], ka[i]) + anc[i, 0] * u[i] - anc[i, 1] * u[n + i]
        B, gi = ca.hessian(e, hv)
        f += e
        g.append(gi)
        hess.append(B)
        comp.append(_inv2(B))
    ins = [u, ell, om, ka, anc]
    fobj = ca.Function(f"dk_f_{n}", ins, [f])
    S = sum(comp[1:], comp[0])
    r = ca.vertcat(ca.sum1(u[:n]), ca.sum1(u[n:]) - 1.0)
    # g_i + lam are the cable ends' misses of the common position: formed as differences from the
    # mean end (lam0) first, so that the large common part cancels exactly, not in the 2x2 solve
    lam0 = -sum(g[1:], g[0]) / n
    miss = [gi + lam0 for gi in g]
    dlam = ca.mtimes(_inv2(S), r - sum((ca.mtimes(c, m) for c, m in zip(comp, miss)), ca.DM.zeros(2)))
    steps = [-ca.mtimes(c, m + dlam) for c, m in zip(comp, miss)]
    du = ca.vertcat(*[s[0] for s in steps], *[s[1] for s in steps])
    # Newton decrement du' B du (= -grad f . du on the constraints; this form is >= 0 in rounding)
    dec = sum(ca.dot(s, ca.mtimes(B, s)) for s, B in zip(steps, hess))
    f_full = fobj(u + du, ell, om, ka, anc)
    return pack(f"dk_objective_{n}", ins, [f]), pack(f"dk_step_{n}", ins, [f, du, dec, f_full])


def _inv2(B):
    """Inverse of a symbolic 2x2 matrix (closed form)."""
    det = B[0, 0] * B[1, 1] - B[0, 1] * B[1, 0]
    return ca.vertcat(ca.horzcat(B[1, 1], -B[0, 1]), ca.horzcat(-B[1, 0], B[0, 0])) / det


@lru_cache(maxsize=None)
def _primal(n: int):
    """Per-cable pieces of the primal (position) form of the DK, for n cables (scaled):

    phi_i(F; p) = H (p_x - a_x) - V (p_y - a_y) - Pi*_i(H, V), maximised over F = (H, V) for a given
    end-effector position p, is the conjugate of Pi*_i: the cable's energy as a function of where its
    end is. U(p) = sum_i max phi_i + p_y is the potential energy of the end-effector (minimised at
    the equilibrium; its gradient is (sum H, 1 - sum V), its Hessian sum_i D C_i D).
    Returns packed (F, p) -> phi, and (F, p) -> (phi, Newton step dF, decrement, rounding scale,
    compliance entries c00, c01, c11), built once per n.
    """
    z = ca.SX.sym("z", 2 * n + 2)
    h, v, p = z[:n], z[n:2 * n], z[2 * n:]
    ell, om, ka = ca.SX.sym("L0", n), ca.SX.sym("w", n), ca.SX.sym("EA", n)
    anc = ca.SX.sym("anchor", n, 2)
    phis, dfs, decs, mags, cs = [], [], [], [], []
    for i in range(n):
        hv = ca.vertcat(h[i], v[i])
        d = ca.vertcat(p[0] - anc[i, 0], anc[i, 1] - p[1])
        pi = cable.complementary_energy(h[i], v[i], ell[i], om[i], ka[i])
        B, gp = ca.hessian(pi, hv)
        C = _inv2(B)
        gr = d - gp  # gradient of phi_i: the cable end's miss of p, in (x, -y)
        step = ca.mtimes(C, gr)
        phis.append(ca.dot(hv, d) - pi)
        dfs.append(step)
        decs.append(ca.dot(gr, step))
        mags.append(ca.fabs(ca.dot(hv, d)) + ca.fabs(pi))
        cs.append(ca.vertcat(C[0, 0], C[0, 1], C[1, 1]))
    ins = [z, ell, om, ka, anc]
    dF = ca.vertcat(*[s[0] for s in dfs], *[s[1] for s in dfs])
    cc = ca.horzcat(*cs).T  # n x 3
    return (pack(f"dk_phi_{n}", ins, [ca.vertcat(*phis)]),
            pack(f"dk_cable_step_{n}", ins, [ca.vertcat(*phis), dF, ca.vertcat(*decs), ca.vertcat(*mags), cc]))


@lru_cache(maxsize=None)
def _dk_ipopt(n: int, _thread: int) -> ca.Function:
    """IPOPT on the same convex problem, the fallback of the Newton method (built once per thread)."""
    f, _ = _oracle(n)
    fn, _shapes = f
    u = ca.SX.sym("u", 2 * n)
    p = ca.SX.sym("p", fn.nnz_in(0) - 2 * n)
    g = ca.vertcat(ca.sum1(u[:n]), ca.sum1(u[n:]))
    return ca.nlpsol(f"dk_ipopt_{n}", "ipopt", {"x": u, "p": p, "f": fn(ca.vertcat(u, p)), "g": g},
                     {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                      "ipopt.tol": 1e-14, "ipopt.max_iter": 500})


@lru_cache(maxsize=None)
def _state(n: int):
    """Per-cable tensions (anchor, end), stretched lengths and flexibility blocks for n cables."""
    H, V, L0, w, EA = (ca.SX.sym(k, n) for k in ("H", "V", "L0", "w", "EA"))
    ta, te, length, flex = [], [], [], []
    for i in range(n):
        a, e = cable.tensions(H[i], V[i], L0[i], w[i])
        x, y = cable.end_point(H[i], V[i], L0[i], w[i], EA[i])
        ta.append(a)
        te.append(e)
        length.append(cable.stretched_length(H[i], V[i], L0[i], w[i], EA[i]))
        flex.append(ca.vec(ca.jacobian(ca.vertcat(x, y), ca.vertcat(H[i], V[i]))))
    return pack(f"cable_states_{n}", [H, V, L0, w, EA],
                [ca.vertcat(*ta), ca.vertcat(*te), ca.vertcat(*length), ca.vertcat(*flex)])
