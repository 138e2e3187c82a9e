"""The generic part of the exported C (``cdpm-nlp export``), shared by every robot kind: an LU
factorisation of the KKT matrix by blocks (cable blocks and a border), the second-order check,
and Newton's method on an active set with ``newton.solve``'s certification. The robot-specific
part (the state, the domain, the predictor, the outputs) is in ``export`` (planar point mass) and
``export_body`` (spatial robots and rigid platforms).

Placeholders: @P@ (the prefix), @M@ (its upper case), @EVAL_ARG@, @EVAL_RES@, @EVAL_IW@,
@EVAL_W@ (the work sizes of <prefix>_nlp_eval), @STOP_P@, @STOP_D@, @TOL_P@, @TOL_D@ (the
convergence and certification tolerances); macros XN (cables), XNX, XNG, XNR, XNP, XNK and the
constant arrays @P@_row, @P@_lbg, @P@_ubg, @P@_fixvar, @P@_order, @P@_block come first.
"""

CORE = r"""
/* LU factorisation of the KKT matrix A (m x m, row-major, row stride XNK; L's multipliers stored
 * below the diagonal, perm[k] the row swapped into k), by blocks: in the cable-grouped order the
 * KKT matrix of this NLP is block-arrowhead (cable c's unknowns couple only with each other and
 * with the border: the balance rows and the epigraph variable), so each cable block is eliminated
 * within itself and only the border fills in. bs[0..nb]: the blocks' bounds, the last block the
 * border (nb = 1, bs = {0, m}: the whole matrix as one block, i.e. plain partial pivoting).
 * A block's pivot is its column's largest entry in the block's rows, accepted when within a
 * factor @P@_BLOCK_U of the border rows' largest (the growth this allows is removed by the
 * refinement step in @P@_kkt_solve). Returns 0; 1 when a pivot is not accepted; -1 singular. */
#define @P@_BLOCK_U 1e-4
static int @P@_lu_factor(int m, int nb, const int *bs, double *A, int *perm) {
  int q, i, j, k, piv, e, b0 = bs[nb - 1], cols[XNK], nz;
  double big, out, v, f;
  for (q = 0; q < nb; ++q) {
    e = bs[q + 1];
    for (k = bs[q]; k < e; ++k) {
      double *Ak = A + k * XNK;
      big = 0.0; out = 0.0; piv = k;
      for (i = k; i < e; ++i) { v = fabs(A[i * XNK + k]); if (v > big) { big = v; piv = i; } }
      if (q < nb - 1) for (i = b0; i < m; ++i) { v = fabs(A[i * XNK + k]); if (v > out) out = v; }
      if (!isfinite(big) || !isfinite(out) || !(big > 0.0)) return -1;
      if (big < @P@_BLOCK_U * out) return 1;
      perm[k] = piv;
      if (piv != k) {
        double *Ap = A + piv * XNK;
        for (j = 0; j < m; ++j) { v = Ak[j]; Ak[j] = Ap[j]; Ap[j] = v; }
      }
      nz = 0; /* the pivot row's nonzeros right of the diagonal: its block's, then the border's */
      for (j = k + 1; j < e; ++j) if (Ak[j] != 0.0) cols[nz++] = j;
      if (q < nb - 1) for (j = b0; j < m; ++j) if (Ak[j] != 0.0) cols[nz++] = j;
      for (i = k + 1; i < m; ++i) {
        double *Ai;
        int c;
        if (i == e && q < nb - 1) i = b0; /* the block's rows, then the border's */
        if (i >= m) break;
        Ai = A + i * XNK;
        if (Ai[k] == 0.0) continue;
        f = Ai[k] / Ak[k];
        Ai[k] = f;
        for (c = 0; c < nz; ++c) Ai[cols[c]] -= f * Ak[cols[c]];
      }
    }
  }
  return 0;
}

/* Solves with the factors of @P@_lu_factor: b holds x. */
static void @P@_lu_apply(int m, int nb, const int *bs, const double *A, const int *perm, double *b) {
  int q, i, j, k, e, b0 = bs[nb - 1];
  double v;
  for (k = 0; k < m; ++k) /* P b: the rows were swapped whole, multipliers with them (as LAPACK) */
    if (perm[k] != k) { v = b[k]; b[k] = b[perm[k]]; b[perm[k]] = v; }
  for (q = 0; q < nb; ++q) {
    e = bs[q + 1];
    for (k = bs[q]; k < e; ++k) {
      for (i = k + 1; i < m; ++i) {
        if (i == e && q < nb - 1) i = b0;
        if (i >= m) break;
        b[i] -= A[i * XNK + k] * b[k];
      }
    }
  }
  for (q = nb - 1; q >= 0; --q) {
    e = bs[q + 1];
    for (k = e - 1; k >= bs[q]; --k) {
      const double *Ak = A + k * XNK;
      v = b[k];
      for (j = k + 1; j < e; ++j) v -= Ak[j] * b[j];
      if (q < nb - 1) for (j = b0; j < m; ++j) v -= Ak[j] * b[j];
      b[k] = v / Ak[k];
    }
  }
}

/* K x = rhs (K m x m, stride XNK, overwritten; rhs holds x): factorised by blocks, else (a pivot
 * outside its block) as one block, then one step of iterative refinement. Returns 0, or -1 when K is
 * singular or the solution not finite. */
static int @P@_kkt_solve(int m, int nb, const int *bs, double *K, double *rhs) {
  double K0[XNK * XNK], r[XNK];
  int perm[XNK], one[2], i, j, k;
  memcpy(K0, K, sizeof(double) * (size_t)(m * XNK));
  memcpy(r, rhs, sizeof(double) * (size_t)m);
#ifdef @M@_GENERAL_LU
  k = 1;
#else
  k = @P@_lu_factor(m, nb, bs, K, perm);
#endif
  if (k == 1) {
    memcpy(K, K0, sizeof(double) * (size_t)(m * XNK));
    one[0] = 0; one[1] = m; nb = 1; bs = one;
    k = @P@_lu_factor(m, nb, bs, K, perm);
  }
  if (k != 0) return -1;
  @P@_lu_apply(m, nb, bs, K, perm, rhs);
  for (i = 0; i < m; ++i) { /* r = rhs - K0 x */
    const double *Ki = K0 + i * XNK;
    double v = r[i];
    for (j = 0; j < m; ++j) v -= Ki[j] * rhs[j];
    r[i] = v;
  }
  @P@_lu_apply(m, nb, bs, K, perm, r);
  for (i = 0; i < m; ++i) {
    rhs[i] += r[i];
    if (!isfinite(rhs[i])) return -1;
  }
  return 0;
}

/* Is HF (nf x nf, row-major) positive definite on the null space of JE (ne x nf, row-major)?
 * A null-space basis from Gaussian elimination of JE with complete pivoting (JE P = L [U1 U2]:
 * Z = P [-U1^-1 U2; I]), orthonormalised (modified Gram-Schmidt, twice); then Cholesky of
 * Z' HF Z - tau I with tau = 1e-12 max(1, |Z' HF Z|_F) (newton.solve: the smallest eigenvalue of
 * the reduced Hessian above 1e-12 max(1, |largest|)). 1: yes, 0: no, -1: JE rank-deficient. */
static int @P@_reduced_pd(int nf, int ne, const double *HF, const double *JE) {
  double A[XNX * XNX], Z[XNX * XNX], HZ[XNX * XNX], R[XNX * XNX], s, v, big, u00 = 0.0, tau;
  int col[XNX], i, j, k, q, pass, pr, pc, nz = nf - ne;
  if (nz <= 0) return 1;
  memcpy(A, JE, sizeof(double) * (size_t)(ne * nf));
  for (j = 0; j < nf; ++j) col[j] = j;
  for (k = 0; k < ne; ++k) { /* complete pivoting: the largest remaining entry */
    big = -1.0; pr = k; pc = k;
    for (i = k; i < ne; ++i)
      for (j = k; j < nf; ++j) {
        v = fabs(A[i * nf + j]);
        if (v > big) { big = v; pr = i; pc = j; }
      }
    if (k == 0) u00 = big;
    if (!isfinite(big) || !(big > 1e-12 * u00)) return -1;
    if (pr != k) for (j = 0; j < nf; ++j) { v = A[k * nf + j]; A[k * nf + j] = A[pr * nf + j]; A[pr * nf + j] = v; }
    if (pc != k) {
      for (i = 0; i < ne; ++i) { v = A[i * nf + k]; A[i * nf + k] = A[i * nf + pc]; A[i * nf + pc] = v; }
      j = col[k]; col[k] = col[pc]; col[pc] = j;
    }
    for (i = k + 1; i < ne; ++i) {
      double f = A[i * nf + k] / A[k * nf + k];
      if (f == 0.0) continue;
      for (j = k + 1; j < nf; ++j) A[i * nf + j] -= f * A[k * nf + j];
    }
  }
  for (q = 0; q < nz; ++q) { /* column q: z2 = e_q, z1 = -U1^-1 U2 e_q, in the original order */
    double *Zq = Z + q * nf, z1[XNX];
    for (k = ne - 1; k >= 0; --k) {
      v = -A[k * nf + ne + q];
      for (j = k + 1; j < ne; ++j) v -= A[k * nf + j] * z1[j];
      z1[k] = v / A[k * nf + k];
    }
    for (j = 0; j < nf; ++j) Zq[col[j]] = j < ne ? z1[j] : (j == ne + q ? 1.0 : 0.0);
  }
  for (q = 0; q < nz; ++q) { /* orthonormal columns (the eigenvalues of newton.solve's Z' H Z) */
    double *Zq = Z + q * nf;
    for (pass = 0; pass < 2; ++pass)
      for (j = 0; j < q; ++j) {
        const double *Zj = Z + j * nf;
        s = 0.0;
        for (i = 0; i < nf; ++i) s += Zj[i] * Zq[i];
        for (i = 0; i < nf; ++i) Zq[i] -= s * Zj[i];
      }
    s = 0.0;
    for (i = 0; i < nf; ++i) s += Zq[i] * Zq[i];
    s = sqrt(s);
    if (!(s > 0.0) || !isfinite(s)) return -1;
    for (i = 0; i < nf; ++i) Zq[i] /= s;
  }
  for (q = 0; q < nz; ++q) /* HZ = HF Z */
    for (i = 0; i < nf; ++i) {
      const double *Hi = HF + i * nf, *Zq = Z + q * nf;
      s = 0.0;
      for (j = 0; j < nf; ++j) s += Hi[j] * Zq[j];
      HZ[q * nf + i] = s;
    }
  v = 0.0;
  for (q = 0; q < nz; ++q) /* R = Z' HF Z, symmetrised */
    for (j = 0; j <= q; ++j) {
      double a = 0.0, c = 0.0;
      for (i = 0; i < nf; ++i) { a += Z[q * nf + i] * HZ[j * nf + i]; c += Z[j * nf + i] * HZ[q * nf + i]; }
      R[q * nz + j] = R[j * nz + q] = 0.5 * (a + c);
      v += (j != q ? 2.0 : 1.0) * R[q * nz + j] * R[q * nz + j];
    }
  v = sqrt(v);
  if (!isfinite(v)) return 0;
  tau = 1e-12 * fmax(1.0, v);
  for (j = 0; j < nz; ++j) { /* Cholesky of R - tau I */
    s = R[j * nz + j] - tau;
    for (k = 0; k < j; ++k) s -= R[j * nz + k] * R[j * nz + k];
    if (!(s > 0.0)) return 0;
    s = sqrt(s);
    R[j * nz + j] = s;
    for (i = j + 1; i < nz; ++i) {
      double t = R[i * nz + j];
      for (k = 0; k < j; ++k) t -= R[i * nz + k] * R[j * nz + k];
      R[i * nz + j] = t / s;
    }
  }
  return 1;
}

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
 * [[HL_FF, J_EF'], [J_EF, 0]] (dx_F, lam_E) = (-grad f_F, b_E - g_E), row-major with stride XNK. */
static void @P@_assemble(int m, const int *sel, const double *gf, const double *g, const double *J,
                         const double *HL, const double *bnd, double *K, double *rhs) {
  int i, j;
  for (i = 0; i < m; ++i) {
    int a = sel[i];
    double *Ki = K + i * XNK;
    if (a < XNX) {
      const double *Ha = HL + a * XNX, *Ja = J + a * XNR; /* column a of HL (symmetric) and of J */
      for (j = 0; j < m; ++j) Ki[j] = sel[j] < XNX ? Ha[sel[j]] : Ja[sel[j] - XNX];
      rhs[i] = -gf[a];
    } else {
      const int r = a - XNX;
      for (j = 0; j < m; ++j) Ki[j] = sel[j] < XNX ? J[sel[j] * XNR + r] : 0.0;
      rhs[i] = bnd[r] - g[r];
    }
  }
}

/* Newton's method on the KKT system of an active set, then newton.solve's certification.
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
  /* the active set (newton.solve): variables at their bounds, active rows with their multipliers */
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
    if (rp <= @STOP_P@ && rd <= @STOP_D@) break; /* newton.solve's convergence test */
    if (it == @M@_ITERATIONS) break;
    @P@_assemble(m, sel, gf, g, J, HL, bnd, K, rhs);
    if (@P@_kkt_solve(m, nb, bs, K, rhs) != 0) { status = 2; break; }
    for (i = 0; i < m; ++i) {
      if (sel[i] < XNX) x[sel[i]] += rhs[i];
      else lam[sel[i] - XNX] = rhs[i];
    }
  }
  if (status == 0 && !(rp <= @TOL_P@ && rd <= @TOL_D@)) status = 2;
  if (status == 0) {
    /* the first-order conditions of the full problem (newton.solve's certification) */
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
