/* The LIF kernels for one real type; lif.c includes this file once per type, with REAL the type,
   NAME(x) the suffixed name and FMA its fused multiply-add. The loops over a block's columns run the
   same operation on every column, which the compiler vectorises; a column's chain of operations does
   not depend on it. */

/* Forward, one run: the drive a·j_t = Σ_{τ ≤ t} kernel[t][τ]·I_τ, summed from zero in order of τ (the
   GEMM's sum over all τ, whose terms above the diagonal are ±0 for a finite current and leave a sum
   that starts from +0 unchanged); the membrane u_t = a·j_t + (leak·u_{t−1})·k_{t−1} with keep
   k_t = [u_t ≤ θ] (θ = 1), and the spikes z_t = 1 − k_t. With k ∈ {0, 1} the product is exact, so
   the multiply-add rounds as ATen's fused one without FMA. */
static void NAME(forward_run)(const REAL *current, const REAL *kernel, REAL leak, REAL *membrane,
    REAL *spikes, size_t M, int T) {
  for (size_t j0 = 0; j0 < M; j0 += COLUMNS) {
    const int width = M - j0 < COLUMNS ? (int)(M - j0) : COLUMNS;
    REAL u[COLUMNS], kept[COLUMNS];
    for (int t = 0; t < T; t++) {
      REAL drive[COLUMNS];
      for (int j = 0; j < width; j++) drive[j] = 0;
      for (int tau = 0; tau <= t; tau++) {
        const REAL c = kernel[(size_t)t * T + tau];
        const REAL *row = current + (size_t)tau * M + j0;
        for (int j = 0; j < width; j++) drive[j] = drive[j] + c * row[j];
      }
      REAL *mem = membrane + (size_t)t * M + j0, *z = spikes + (size_t)t * M + j0;
      for (int j = 0; j < width; j++) {
        u[j] = t > 0 ? drive[j] + (leak * u[j]) * kept[j] : drive[j];
        kept[j] = u[j] <= (REAL)1 ? (REAL)1 : (REAL)0;
        mem[j] = u[j];
        z[j] = (REAL)1 - kept[j];
      }
    }
  }
}

void NAME(qspirl_lif_forward)(const REAL *current, const REAL *kernels, const REAL *leaks, REAL *membrane,
    REAL *spikes, int K, int T, size_t M) {
  for (int r = 0; r < K; r++) {
    const size_t offset = (size_t)r * T * M;
    NAME(forward_run)(current + offset, kernels + (size_t)r * T * T, leaks[r], membrane + offset,
        spikes + offset, M, T);
  }
}

/* Backward, one run: σ' = 1/((|u − θ| + 1)·(|u − θ| + 1)) (ATen's pow(−2)); g_t = σ'_t·∂L/∂z_t +
   (leak·c_t)·g_{t+1} with c_t = k_t + (−u_t)·σ'_t through the reset (graph) or k_t (detached), each
   multiply-add fused as ATen's addcmul, k_t = 1 − z_t; ∂L/∂I_τ = Σ_{t ≥ τ} kernel[t][τ]·g_t from zero
   in order of t (the transposed GEMM's sum, its ±0 terms left out as above). */
static void NAME(backward_run)(const REAL *membrane, const REAL *spikes, const REAL *grad_spikes,
    const REAL *kernel, REAL leak, int graph, REAL *grad_current, REAL *grad, size_t M, int T) {
  for (size_t j0 = 0; j0 < M; j0 += COLUMNS) {
    const int width = M - j0 < COLUMNS ? (int)(M - j0) : COLUMNS;
    for (int t = T - 1; t >= 0; t--) {
      const size_t at = (size_t)t * M + j0;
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
    for (int tau = 0; tau < T; tau++) {
      REAL *out = grad_current + (size_t)tau * M + j0;
      for (int j = 0; j < width; j++) out[j] = 0;
      for (int t = tau; t < T; t++) {
        const REAL c = kernel[(size_t)t * T + tau];
        const REAL *g = grad + (size_t)t * COLUMNS;
        for (int j = 0; j < width; j++) out[j] = out[j] + c * g[j];
      }
    }
  }
}

/* ``grad`` is scratch of T × COLUMNS values. */
void NAME(qspirl_lif_backward)(const REAL *membrane, const REAL *spikes, const REAL *grad_spikes,
    const REAL *kernels, const REAL *leaks, int graph, REAL *grad_current, REAL *grad, int K, int T, size_t M) {
  for (int r = 0; r < K; r++) {
    const size_t offset = (size_t)r * T * M;
    NAME(backward_run)(membrane + offset, spikes + offset, grad_spikes + offset, kernels + (size_t)r * T * T,
        leaks[r], graph, grad_current + offset, grad, M, T);
  }
}
