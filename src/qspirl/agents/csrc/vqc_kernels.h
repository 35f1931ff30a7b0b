/* The VQC's kernels for one real type; vqc.c includes this file once per type, with REAL the type
   and NAME(x) its suffixed names. Every operation is the one the torch kernels of qspirl.agents.vqc
   perform, rounded alike (products and sums as written, no contraction into FMAs, no
   reassociation), in the same order, so the results are theirs to the bit; only the memory order
   differs: a chunk of lanes (circuits) goes through every gate while it sits in the cache. */

#define VLEN (32 / (int)sizeof(REAL))
typedef REAL NAME(vec) __attribute__((vector_size(32)));

/* (a0, a1) <- (v00 a0 + v01 a1, v10 a0 + v11 a1) on `ch` lanes; v is U, or with `swap` its
   transpose, and with `conj` conjugated. Each complex product is (ac - bd, ad + bc) rounded as
   written, as ATen's vectorised complex multiply rounds it. */
static inline __attribute__((always_inline)) void NAME(pair)(REAL *restrict r0, REAL *restrict i0, REAL *restrict r1,
    REAL *restrict i1, const REAL *restrict m, size_t B, int ch, int swap, int conj) {
  const REAL *u00r = m, *u00i = m + B, *u01r = m + 2 * B, *u01i = m + 3 * B;
  const REAL *u10r = m + 4 * B, *u10i = m + 5 * B, *u11r = m + 6 * B, *u11i = m + 7 * B;
  if (swap) { const REAL *tr = u01r, *ti = u01i; u01r = u10r; u01i = u10i; u10r = tr; u10i = ti; }
  REAL s = conj ? -1 : 1;
  for (int j = 0; j < ch; j++) {
    REAL v00r = u00r[j], v00i = s * u00i[j], v01r = u01r[j], v01i = s * u01i[j];
    REAL v10r = u10r[j], v10i = s * u10i[j], v11r = u11r[j], v11i = s * u11i[j];
    REAL a0r = r0[j], a0i = i0[j], a1r = r1[j], a1i = i1[j];
    r0[j] = (a0r * v00r - a0i * v00i) + (a1r * v01r - a1i * v01i);
    i0[j] = (a0r * v00i + a0i * v00r) + (a1r * v01i + a1i * v01r);
    r1[j] = (a1r * v11r - a1i * v11i) + (a0r * v10r - a0i * v10i);
    i1[j] = (a1r * v11i + a1i * v11r) + (a0r * v10i + a0i * v10r);
  }
}

/* One CRot (control c, target t) on a chunk of `ch` lanes of a (2^q, B) state. */
static void NAME(gate)(REAL *re, REAL *im, size_t B, int ch, int q, int c,
    int t, const REAL *m, int swap, int conj) {
  size_t cb = (size_t)1 << (q - 1 - c), tb = (size_t)1 << (q - 1 - t);
  for (size_t k = 0; k < ((size_t)1 << q); k++) {
    if (!(k & cb) || (k & tb)) continue;
    size_t k1 = k | tb;
    NAME(pair)(re + k * B, im + k * B, re + k1 * B, im + k1 * B, m, B, ch, swap, conj);
  }
}

/* rows[i] <- sum_k scale·(−1)^{popcount(i & k)} rows[k] over the `size` rows (stride `step` rows)
   from `base`, summed in order of k from zero: the order of the pinned MKL GEMM with the ±scale
   Walsh matrix it replaces (each term scale·row is exact, the sign an exact negation). Outputs whose
   signs agree on the first 2^b terms share that partial sum, so each one is computed once: output j
   + 2^b continues output j's partial over the terms 2^b … 2^(b+1) − 1. Every output's chain of
   additions is the one of the GEMM, at 171 additions instead of 256 for 16 rows. Inlined with a
   constant `size` (at most 32), the signs are resolved at compile time. */
static inline __attribute__((always_inline)) void NAME(walsh_rows)(REAL *x, size_t B, int ch, size_t base,
    size_t step, const int size, REAL scale) {
  for (int j0 = 0; j0 < ch; j0 += VLEN) {
    NAME(vec) v[32], p[32];
#pragma GCC unroll 32
    for (int k = 0; k < size; k++) {
      memcpy(&v[k], x + (base + k * step) * B + j0, sizeof v[k]);
      v[k] = scale * v[k];
    }
    p[0] = (NAME(vec)){0} + v[0]; /* from zero, as the GEMM: a −0 term gives +0 */
#pragma GCC unroll 8
    for (int h = 1; h < size; h <<= 1)
#pragma GCC unroll 16
      for (int j = 0; j < h; j++) {
        NAME(vec) a = p[j], c = p[j];
#pragma GCC unroll 16
        for (int k = h; k < 2 * h; k++) {
          a = (__builtin_popcount(j & k) & 1) ? a - v[k] : a + v[k];
          c = (__builtin_popcount((j + h) & k) & 1) ? c - v[k] : c + v[k];
        }
        p[j] = a;
        p[j + h] = c;
      }
#pragma GCC unroll 32
    for (int i = 0; i < size; i++) memcpy(x + (base + i * step) * B + j0, &p[i], sizeof p[i]);
  }
}

/* One Walsh stage of 2^n rows: the 16 rows of the paper's 8 qubits unrolled, other sizes generic. */
static void NAME(walsh_stage)(REAL *x, size_t B, int ch, size_t base, size_t step, int n, REAL scale) {
  if (n == 4) {
    NAME(walsh_rows)(x, B, ch, base, step, 16, scale);
  } else {
    NAME(walsh_rows)(x, B, ch, base, step, 1 << n, scale);
  }
}

/* scale·(√2·H) on every wire: the top `high` = q/2 wires, then the rest scaled (the two GEMMs). */
static void NAME(hadamards)(REAL *re, REAL *im, size_t B, int ch, int q,
    REAL scale) {
  int high = q / 2, low = q - high;
  size_t n_low = (size_t)1 << low, n_high = (size_t)1 << high;
  for (size_t l = 0; l < n_low; l++) {
    NAME(walsh_stage)(re, B, ch, l, n_low, high, 1);
    NAME(walsh_stage)(im, B, ch, l, n_low, high, 1);
  }
  for (size_t a = 0; a < n_high; a++) {
    NAME(walsh_stage)(re, B, ch, a * n_low, 1, low, scale);
    NAME(walsh_stage)(im, B, ch, a * n_low, 1, low, scale);
  }
}

/* The circuit on one chunk of lanes: H^{⊗q}|0…0⟩ as the amplitude `amp` (every layer's normalisation
   folded in), then per layer the Hadamards (from the second layer on) and the CRot ring. */
static void NAME(forward_chunk)(const REAL *mat, REAL *re, REAL *im,
    size_t B, int ch, int q, int L, REAL amp) {
  for (size_t k = 0; k < ((size_t)1 << q); k++)
    for (int j = 0; j < ch; j++) { re[k * B + j] = amp; im[k * B + j] = 0; }
  for (int l = 0; l < L; l++) {
    if (l > 0) NAME(hadamards)(re, im, B, ch, q, 1);
    for (int w = 0; w < q; w++)
      NAME(gate)(re, im, B, ch, q, w, (w + 1) % q, mat + (size_t)(l * q + w) * 8 * B, 0, 0);
  }
}

/* Sum over a gate's 2^(q-2) row pairs of mu_a psi_b (ab = 00, 01, 10, 11), in the order of ATen's
   cascade sum over an outer dimension: rows in blocks of 16 summed from zero, block sums carried to
   the next level, every 16 of those to the next, the levels added last. */
static void NAME(products)(const REAL *mr, const REAL *mi, const REAL *pr,
    const REAL *pi, size_t B, int ch, int q, int c, int t, REAL *out, size_t out_stride) {
  enum { LEVELS = 4, STEP = 16 };
  REAL acc[LEVELS][8][CHUNK];
  for (int v = 0; v < LEVELS; v++)
    for (int e = 0; e < 8; e++)
      for (int j = 0; j < ch; j++) acc[v][e][j] = 0;
  size_t cb = (size_t)1 << (q - 1 - c), tb = (size_t)1 << (q - 1 - t);
  size_t i = 0;
  for (size_t k = 0; k < ((size_t)1 << q); k++) {
    if (!(k & cb) || (k & tb)) continue;
    size_t k1 = k | tb;
    const REAL *m0r = mr + k * B, *m0i = mi + k * B, *m1r = mr + k1 * B, *m1i = mi + k1 * B;
    const REAL *p0r = pr + k * B, *p0i = pi + k * B, *p1r = pr + k1 * B, *p1i = pi + k1 * B;
    REAL (*a)[CHUNK] = acc[0];
    for (int j = 0; j < ch; j++) {
      a[0][j] = a[0][j] + (m0r[j] * p0r[j] - m0i[j] * p0i[j]); a[1][j] = a[1][j] + (m0r[j] * p0i[j] + m0i[j] * p0r[j]);
      a[2][j] = a[2][j] + (m0r[j] * p1r[j] - m0i[j] * p1i[j]); a[3][j] = a[3][j] + (m0r[j] * p1i[j] + m0i[j] * p1r[j]);
      a[4][j] = a[4][j] + (m1r[j] * p0r[j] - m1i[j] * p0i[j]); a[5][j] = a[5][j] + (m1r[j] * p0i[j] + m1i[j] * p0r[j]);
      a[6][j] = a[6][j] + (m1r[j] * p1r[j] - m1i[j] * p1i[j]); a[7][j] = a[7][j] + (m1r[j] * p1i[j] + m1i[j] * p1r[j]);
    }
    i++;
    if (i % STEP == 0) {
      for (int v = 1; v < LEVELS; v++) {
        for (int e = 0; e < 8; e++)
          for (int j = 0; j < ch; j++) { acc[v][e][j] = acc[v][e][j] + acc[v - 1][e][j]; acc[v - 1][e][j] = 0; }
        if (i & ((size_t)(STEP - 1) << (4 * v))) break;
      }
    }
  }
  for (int v = 1; v < LEVELS; v++)
    for (int e = 0; e < 8; e++)
      for (int j = 0; j < ch; j++) acc[0][e][j] = acc[0][e][j] + acc[v][e][j];
  for (int e = 0; e < 8; e++)
    for (int j = 0; j < ch; j++) out[e * out_stride + j] = acc[0][e][j];
}

/* The adjoint pass on one chunk of lanes, gates last first: psi <- U^H psi, the products, mu <- U^T mu;
   after each layer but the first, the inverse Hadamards on psi and their transpose on mu. */
static void NAME(backward_chunk)(const REAL *mat, REAL *pr, REAL *pi,
    REAL *mr, REAL *mi, REAL *prod, size_t B, int ch, int q, int L, REAL inverse) {
  for (int l = L - 1; l >= 0; l--) {
    for (int w = q - 1; w >= 0; w--) {
      int g = l * q + w, t = (w + 1) % q;
      const REAL *m = mat + (size_t)g * 8 * B;
      NAME(gate)(pr, pi, B, ch, q, w, t, m, 1, 1);
      NAME(products)(mr, mi, pr, pi, B, ch, q, w, t, prod + (size_t)g * 8 * B, B);
      NAME(gate)(mr, mi, B, ch, q, w, t, m, 1, 0);
    }
    if (l > 0) {
      NAME(hadamards)(pr, pi, B, ch, q, inverse);
      NAME(hadamards)(mr, mi, B, ch, q, 1);
    }
  }
}

/* The final state (re, im: 2^q × B) of B circuits from their CRot matrices (L·q, 8, B): u00, u01,
   u10, u11 (re, im) per gate, gate l·q + i on wires (i, (i + 1) mod q). Lanes in chunks of 64, then
   16 (B a multiple of 16); each lane's arithmetic is the same in either. */
void NAME(qspirl_forward)(const REAL *mat, REAL *re, REAL *im, int q, int L, long batch, REAL amp) {
  size_t B = (size_t)batch;
  for (size_t b0 = 0; b0 < B; b0 += CHUNK) {
    int ch = B - b0 < CHUNK ? (int)(B - b0) : CHUNK;
    NAME(forward_chunk)(mat + b0, re + b0, im + b0, B, ch, q, L, amp);
  }
}

/* The adjoint pass over the same matrices: psi (the final state) and mu = conj(dL/dpsi*) are
   overwritten; prod (L·q, 8, B) receives each gate's P_ab = sum mu_a psi_b (re, im of ab = 00, 01,
   10, 11). */
void NAME(qspirl_backward)(const REAL *mat, REAL *pr, REAL *pi, REAL *mr, REAL *mi, REAL *prod, int q, int L,
    long batch) {
  size_t B = (size_t)batch;
  REAL inverse = 1;
  for (int w = 0; w < q; w++) inverse = inverse * (REAL)0.5;
  for (size_t b0 = 0; b0 < B; b0 += CHUNK) {
    int ch = B - b0 < CHUNK ? (int)(B - b0) : CHUNK;
    NAME(backward_chunk)(mat + b0, pr + b0, pi + b0, mr + b0, mi + b0, prod + b0, B, ch, q, L, inverse);
  }
}
