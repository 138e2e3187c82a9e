"""The exported C's linear algebra, shared by every robot kind (``export.core.CORE`` includes it):
an LU factorisation of the block-arrowhead KKT matrix by blocks (cable blocks and a border), the
KKT solve with one step of iterative refinement, and the second-order check (is the Hessian of
the Lagrangian positive definite on the null space of the active rows' Jacobian?); and the check,
at export time, that the KKT matrix has the block-arrowhead structure these functions assume.

Placeholders as in ``export.core``: @P@ (the prefix), @M@ (its upper case), macros XNX, XNK.
"""
import casadi as ca


def check_arrowhead(ev, order, block, nx: int, border: int) -> None:
    """The C step's assumption about the KKT matrix (``@P@_assemble``, ``@P@_kkt_solve``): in the
    order ``order`` (KKT unknowns: variables u < nx, then the possible rows nx + k), an unknown of
    block c < ``border`` couples only with its own block and the border. Checked on the structural
    nonzeros of ``ev``'s Jacobian and Hessian (``export.core.kkt_eval_function``'s outputs, re-expanded
    symbolically); RuntimeError where it does not hold."""
    args = [ca.SX.sym(ev.name_in(i), ev.sparsity_in(i)) for i in range(ev.n_in())]
    out = ev(*args)
    J = ca.sparsify(ca.SX(out[2])).sparsity()  # possible rows x variables
    H = ca.sparsify(ca.SX(out[3])).sparsity()
    where = {u: block[k] for k, u in enumerate(order)}

    def check(pairs, kind):
        for a, b in pairs:
            ba, bb = where[a], where[b]
            if ba != bb and ba != border and bb != border:
                raise RuntimeError(f"export: the KKT matrix is not block-arrowhead ({kind} entry {a}, {b})")
    check(zip(*H.get_triplet()), "Hessian")
    r, c = J.get_triplet()
    check(((nx + i, j) for i, j in zip(r, c)), "Jacobian")


LINALG = r"""/* LU factorisation of the KKT matrix A (m x m, row-major, row stride XNK; L's multipliers stored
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
 * outside its block) as one block, then one step of iterative refinement. K is block-arrowhead by
 * the blocks bs[0..nb] (the last the border; export.linalg.check_arrowhead): a block's row has
 * nonzeros only in its block's and the border's columns, which the residual sums over. Returns 0,
 * or -1 when K is singular or the solution not finite. */
static int @P@_kkt_solve(int m, int nb, const int *bs, double *K, double *rhs) {
  double K0[XNK * XNK], r[XNK];
  int perm[XNK], one[2], i, j, k, q, nbk = nb, b0 = bs[nb - 1];
  const int *bsk = bs;
  for (i = 0; i < m; ++i) memcpy(K0 + i * XNK, K + i * XNK, sizeof(double) * (size_t)m);
  memcpy(r, rhs, sizeof(double) * (size_t)m);
#ifdef @M@_GENERAL_LU
  k = 1;
#else
  k = @P@_lu_factor(m, nb, bs, K, perm);
#endif
  if (k == 1) {
    for (i = 0; i < m; ++i) memcpy(K + i * XNK, K0 + i * XNK, sizeof(double) * (size_t)m);
    one[0] = 0; one[1] = m; nbk = 1; bsk = one;
    k = @P@_lu_factor(m, nbk, bsk, K, perm);
  }
  if (k != 0) return -1;
  @P@_lu_apply(m, nbk, bsk, K, perm, rhs);
  for (q = 0; q < nb; ++q) { /* r = rhs - K0 x over the nonzero columns */
    const int lo = q < nb - 1 ? bs[q] : 0, hi = q < nb - 1 ? bs[q + 1] : b0;
    for (i = bs[q]; i < bs[q + 1]; ++i) {
      const double *Ki = K0 + i * XNK;
      double v = r[i];
      for (j = lo; j < hi; ++j) v -= Ki[j] * rhs[j];
      for (j = b0; j < m; ++j) v -= Ki[j] * rhs[j];
      r[i] = v;
    }
  }
  @P@_lu_apply(m, nbk, bsk, K, perm, r);
  for (i = 0; i < m; ++i) {
    rhs[i] += r[i];
    if (!isfinite(rhs[i])) return -1;
  }
  return 0;
}

/* Is HF (nf x nf, row-major) positive definite on the null space of JE (ne x nf, row-major)?
 * A null-space basis from Gaussian elimination of JE with column pivoting (row k's pivot is its
 * largest remaining entry: JE P = L [U1 U2], Z = P [-U1^-1 U2; I]; partial pivoting of JE', which
 * costs ne nf comparisons where complete pivoting costs ne^2 nf / 3), orthonormalised (modified
 * Gram-Schmidt, twice); then Cholesky of Z' HF Z - tau I with tau = 1e-12 max(1, |Z' HF Z|_F)
 * (compiled.newton.solve: the smallest eigenvalue of the reduced Hessian above 1e-12 max(1, |largest|)).
 * 1: yes, 0: no, -1: JE rank-deficient (a pivot below 1e-12 of JE's largest entry). */
static int @P@_reduced_pd(int nf, int ne, const double *HF, const double *JE) {
  double A[XNX * XNX], Z[XNX * XNX], HZ[XNX * XNX], R[XNX * XNX], s, v, big, u00 = 0.0, tau;
  int col[XNX], i, j, k, q, pass, pc, nz = nf - ne;
  if (nz <= 0) return 1;
  memcpy(A, JE, sizeof(double) * (size_t)(ne * nf));
  for (j = 0; j < nf; ++j) col[j] = j;
  for (i = 0; i < ne * nf; ++i) { v = fabs(A[i]); if (v > u00) u00 = v; }
  for (k = 0; k < ne; ++k) { /* column pivoting: row k's largest remaining entry */
    double *Ak = A + k * nf;
    big = -1.0; pc = k;
    for (j = k; j < nf; ++j) {
      v = fabs(Ak[j]);
      if (v > big) { big = v; pc = j; }
    }
    if (!isfinite(big) || !(big > 1e-12 * u00)) return -1;
    if (pc != k) {
      for (i = 0; i < ne; ++i) { v = A[i * nf + k]; A[i * nf + k] = A[i * nf + pc]; A[i * nf + pc] = v; }
      j = col[k]; col[k] = col[pc]; col[pc] = j;
    }
    for (i = k + 1; i < ne; ++i) {
      double *Ai = A + i * nf, f = Ai[k] / Ak[k];
      if (f == 0.0) continue;
      for (j = k + 1; j < nf; ++j) Ai[j] -= f * Ak[j];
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
  for (q = 0; q < nz; ++q) { /* orthonormal columns (the eigenvalues of compiled.newton.solve's Z' H Z) */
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
"""
