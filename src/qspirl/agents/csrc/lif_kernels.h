/* The LIF kernels for one real type; lif.c includes this file once per type, with REAL the type,
   NAME(x) the suffixed name, FMA its fused multiply-add and MASK_INT the integer of its width. The
   loops over a block's columns run the same operation on every column (vectorised by the compiler,
   or written on vectors for a full block); a column's chain of operations does not depend on it. */

/* A block's columns as VECTORS vectors of VECTOR_BYTES bytes (GCC's vector extension, which the
   baseline build splits into SSE2 halves): each lane runs the scalar code's operation, rounded alike. */
typedef REAL NAME(vector) __attribute__((vector_size(VECTOR_BYTES)));
typedef MASK_INT NAME(mask) __attribute__((vector_size(VECTOR_BYTES)));
#define VECTOR NAME(vector)
#define MASK NAME(mask)
#define LANES ((int)(VECTOR_BYTES / sizeof(REAL)))
#define VECTORS (COLUMNS / LANES)
#define ZERO ((VECTOR){0})

static inline VECTOR NAME(load)(const REAL *from) {
  VECTOR value;
  memcpy(&value, from, sizeof value);
  return value;
}

static inline void NAME(store)(REAL *to, VECTOR value) { memcpy(to, &value, sizeof value); }

/* Forward, one run: the drive a·j_t = Σ_{τ ≤ t} kernel[t][τ]·I_τ, summed from zero in order of τ (the
   GEMM's sum over all τ, whose terms above the diagonal are ±0 for a finite current and leave a sum
   that starts from +0 unchanged); the membrane u_t = a·j_t + (leak·u_{t−1})·k_{t−1} with keep
   k_t = [u_t ≤ θ] (θ = 1), and the spikes z_t = 1 − k_t. With k ∈ {0, 1} the product is exact, so
   the multiply-add rounds as ATen's fused one without FMA. One block of ``width`` columns. */
static void NAME(forward_block)(const REAL *current, const REAL *kernel, REAL leak, REAL *membrane,
    REAL *spikes, size_t M, int T, int width) {
  REAL u[COLUMNS], kept[COLUMNS];
  for (int t = 0; t < T; t++) {
    REAL drive[COLUMNS];
    for (int j = 0; j < width; j++) drive[j] = 0;
    for (int tau = 0; tau <= t; tau++) {
      const REAL c = kernel[(size_t)t * T + tau];
      const REAL *row = current + (size_t)tau * M;
      for (int j = 0; j < width; j++) drive[j] = drive[j] + c * row[j];
    }
    REAL *mem = membrane + (size_t)t * M, *z = spikes + (size_t)t * M;
    for (int j = 0; j < width; j++) {
      u[j] = t > 0 ? drive[j] + (leak * u[j]) * kept[j] : drive[j];
      kept[j] = u[j] <= (REAL)1 ? (REAL)1 : (REAL)0;
      mem[j] = u[j];
      z[j] = (REAL)1 - kept[j];
    }
  }
}

/* forward_block on a full block, the same operations on vectors: the block's currents first copied
   to ``rows`` (T × COLUMNS values; rows M apart map to a few cache sets, rows COLUMNS apart do not),
   and each drive summed in registers through the loop over τ. */
static void NAME(forward_full)(const REAL *current, const REAL *kernel, REAL leak, REAL *membrane,
    REAL *spikes, REAL *rows, size_t M, int T) {
  for (int t = 0; t < T; t++) memcpy(rows + (size_t)t * COLUMNS, current + (size_t)t * M, COLUMNS * sizeof(REAL));
  const VECTOR one = ZERO + (REAL)1;
  VECTOR u[VECTORS], kept[VECTORS];
  for (int t = 0; t < T; t++) {
    VECTOR drive[VECTORS];
    for (int v = 0; v < VECTORS; v++) drive[v] = ZERO;
    for (int tau = 0; tau <= t; tau++) {
      const REAL c = kernel[(size_t)t * T + tau];
      const REAL *row = rows + (size_t)tau * COLUMNS;
      for (int v = 0; v < VECTORS; v++) drive[v] = drive[v] + c * NAME(load)(row + v * LANES);
    }
    REAL *mem = membrane + (size_t)t * M, *z = spikes + (size_t)t * M;
    for (int v = 0; v < VECTORS; v++) {
      u[v] = t > 0 ? drive[v] + (leak * u[v]) * kept[v] : drive[v];
      kept[v] = (VECTOR)((MASK)(u[v] <= one) & (MASK)one);
      NAME(store)(mem + v * LANES, u[v]);
      NAME(store)(z + v * LANES, one - kept[v]);
    }
  }
}

/* ``rows`` is scratch of T × COLUMNS values. */
void NAME(qspirl_lif_forward)(const REAL *current, const REAL *kernels, const REAL *leaks, REAL *membrane,
    REAL *spikes, REAL *rows, int K, int T, size_t M) {
  for (int r = 0; r < K; r++) {
    const size_t offset = (size_t)r * T * M;
    const REAL *kernel = kernels + (size_t)r * T * T;
    size_t j0 = 0;
    for (; j0 + COLUMNS <= M; j0 += COLUMNS)
      NAME(forward_full)(current + offset + j0, kernel, leaks[r], membrane + offset + j0, spikes + offset + j0, rows,
          M, T);
    if (j0 < M)
      NAME(forward_block)(current + offset + j0, kernel, leaks[r], membrane + offset + j0, spikes + offset + j0, M, T,
          (int)(M - j0));
  }
}

/* ∂L/∂I_τ = Σ_{t ≥ τ} kernel[t][τ]·g_t of one block of ``width`` columns, g in ``grad`` (T × COLUMNS),
   summed from zero in order of t (the transposed GEMM's sum, its ±0 terms left out as above). */
static void NAME(grad_current_block)(const REAL *grad, const REAL *kernel, REAL *grad_current, size_t M, int T,
    int width) {
  for (int tau = 0; tau < T; tau++) {
    REAL *out = grad_current + (size_t)tau * M;
    for (int j = 0; j < width; j++) out[j] = 0;
    for (int t = tau; t < T; t++) {
      const REAL c = kernel[(size_t)t * T + tau];
      const REAL *g = grad + (size_t)t * COLUMNS;
      for (int j = 0; j < width; j++) out[j] = out[j] + c * g[j];
    }
  }
}

/* grad_current_block on a full block, the same operations on vectors, each sum in registers. */
static void NAME(grad_current_full)(const REAL *grad, const REAL *kernel, REAL *grad_current, size_t M, int T) {
  for (int tau = 0; tau < T; tau++) {
    VECTOR sum[VECTORS];
    for (int v = 0; v < VECTORS; v++) sum[v] = ZERO;
    for (int t = tau; t < T; t++) {
      const REAL c = kernel[(size_t)t * T + tau];
      const REAL *g = grad + (size_t)t * COLUMNS;
      for (int v = 0; v < VECTORS; v++) sum[v] = sum[v] + c * NAME(load)(g + v * LANES);
    }
    for (int v = 0; v < VECTORS; v++) NAME(store)(grad_current + (size_t)tau * M + v * LANES, sum[v]);
  }
}

/* Backward, one run: σ' = 1/((|u − θ| + 1)·(|u − θ| + 1)) (ATen's pow(−2)); g_t = σ'_t·∂L/∂z_t +
   (leak·c_t)·g_{t+1} with c_t = k_t + (−u_t)·σ'_t through the reset (graph) or k_t (detached), each
   multiply-add fused as ATen's addcmul, k_t = 1 − z_t, into ``grad`` (T × COLUMNS); then ∂L/∂I
   (grad_current_block above). One block of ``width`` columns. */
static void NAME(backward_block)(const REAL *membrane, const REAL *spikes, const REAL *grad_spikes,
    const REAL *kernel, REAL leak, int graph, REAL *grad_current, REAL *grad, size_t M, int T, int width) {
  for (int t = T - 1; t >= 0; t--) {
    const size_t at = (size_t)t * M;
    const REAL *u = membrane + at, *z = spikes + at, *gz = grad_spikes + at;
    REAL *g = grad + (size_t)t * COLUMNS;
    for (int j = 0; j < width; j++) {
      const REAL shifted = u[j] - (REAL)1;
      const REAL base = (shifted < 0 ? -shifted : shifted) + (REAL)1;
      const REAL surrogate = (REAL)1 / (base * base);
      const REAL keep = (REAL)1 - z[j];
      const REAL carry = graph ? FMA(-u[j], surrogate, keep) : keep;
      const REAL value = gz[j] * surrogate;
      g[j] = t < T - 1 ? FMA(leak * carry, g[j + COLUMNS], value) : value;
    }
  }
  if (width == COLUMNS)
    NAME(grad_current_full)(grad, kernel, grad_current, M, T);
  else
    NAME(grad_current_block)(grad, kernel, grad_current, M, T, width);
}

/* ``grad`` is scratch of T × COLUMNS values. */
void NAME(qspirl_lif_backward)(const REAL *membrane, const REAL *spikes, const REAL *grad_spikes,
    const REAL *kernels, const REAL *leaks, int graph, REAL *grad_current, REAL *grad, int K, int T, size_t M) {
  for (int r = 0; r < K; r++) {
    const size_t offset = (size_t)r * T * M;
    for (size_t j0 = 0; j0 < M; j0 += COLUMNS) {
      const int width = M - j0 < COLUMNS ? (int)(M - j0) : COLUMNS;
      NAME(backward_block)(membrane + offset + j0, spikes + offset + j0, grad_spikes + offset + j0,
          kernels + (size_t)r * T * T, leaks[r], graph, grad_current + offset + j0, grad, M, T, width);
    }
  }
}

#undef VECTOR
#undef MASK
#undef LANES
#undef VECTORS
#undef ZERO
