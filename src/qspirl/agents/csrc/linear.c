/* Native CPU kernels of the stacked Linear layers' two small products (qspirl.agents.linear_native
   builds and loads this file; docs/reproducibility.md, "The Linear layers' native kernels"): the
   forward baddbmm out = bias + x·Wᵀ and the input gradient bmm g·W, for K runs of float32 at once.
   Each output is summed in the order the pinned MKL (MKL_CBWR=COMPATIBLE, one thread) sums it for
   these shapes, products rounded, then added, no FMA:
   - bmm a·b, both row-major: term by term in order of the inner index, from +0;
   - baddbmm with W row-major (n, k): the first 8·⌊n/8⌋ columns term by term from +0, then + bias;
     the next columns in groups of four as a dot product in four lanes (lane l sums the terms
     ≡ l mod 4 of the first 4·⌊k/4⌋), the lanes added as (l0 + l2) + (l1 + l3), the other terms
     after them one by one, then + bias; the last n mod 4 columns alike with two four-lane
     accumulators over the first 8·⌊k/8⌋ terms, added lane by lane before the four lanes are.
   qspirl.agents.linear_native checks each shape against torch to the bit before it uses them.
   Compiled with -ffp-contract=off and without -ffast-math, so that nothing is contracted or
   reordered; vectors of another width (the baseline build's SSE2 halves) give the same bits. */
#include <stddef.h>
#include <string.h>

typedef float vec8 __attribute__((vector_size(32)));
typedef float vec4 __attribute__((vector_size(16)));

/* Rows of the output a block sums together, and column vectors of eight at the most. */
#define ROWS 4
#define VECTORS 3

static inline vec8 load8(const float *from) {
  vec8 value;
  memcpy(&value, from, sizeof value);
  return value;
}

static inline vec4 load4(const float *from) {
  vec4 value;
  memcpy(&value, from, sizeof value);
  return value;
}

static inline void store8(float *to, vec8 value) { memcpy(to, &value, sizeof value); }

/* out[i][v·8 + c] = Σ_p a[i][p]·b[p][v·8 + c] (+ bias) for ``rows`` ≤ ROWS rows and ``vectors`` ≤ VECTORS
   column vectors starting at column ``col``, b packed (inner × width), each sum in order of p from +0, or
   with ``resume`` from the value in out (the sum goes on over another range of p). */
static inline void vector_block(const float *a, size_t lda, const float *b, int width, int inner, const float *bias,
    float *out, size_t ldo, int rows, int col, int vectors, int count, int resume) {
  vec8 sum[ROWS][VECTORS];
  for (int r = 0; r < ROWS; r++)
    for (int v = 0; v < VECTORS; v++) {
      float lanes[8] = {0};
      if (resume && r < rows && v < vectors) {
        const int left = count - (col + v * 8);
        memcpy(lanes, out + (size_t)r * ldo + col + v * 8, (size_t)(left < 8 ? left : 8) * sizeof(float));
      }
      sum[r][v] = load8(lanes);
    }
  for (int p = 0; p < inner; p++) {
    vec8 column[VECTORS];
    for (int v = 0; v < vectors; v++) column[v] = load8(b + (size_t)p * width + col + v * 8);
    for (int r = 0; r < rows; r++) {
      const vec8 factor = (vec8){0} + a[(size_t)r * lda + p];
      for (int v = 0; v < vectors; v++) sum[r][v] = sum[r][v] + factor * column[v];
    }
  }
  for (int r = 0; r < rows; r++)
    for (int v = 0; v < vectors; v++) {
      vec8 value = bias ? sum[r][v] + load8(bias + col + v * 8) : sum[r][v];
      const int left = count - (col + v * 8);
      if (left >= 8) {
        store8(out + (size_t)r * ldo + col + v * 8, value);
      } else {
        float lanes[8];
        store8(lanes, value);
        memcpy(out + (size_t)r * ldo + col + v * 8, lanes, (size_t)left * sizeof(float));
      }
    }
}

/* The columns [0, count) of out (N × ldo) as vector_block's sums over b packed (inner × width). */
static void vector_columns(const float *a, size_t lda, const float *b, int width, int inner, const float *bias,
    float *out, size_t ldo, size_t N, int count, int resume) {
  for (size_t i = 0; i < N; i += ROWS) {
    const int rows = N - i < ROWS ? (int)(N - i) : ROWS;
    for (int col = 0; col < count; col += VECTORS * 8) {
      const int remaining = (count - col + 7) / 8;
      const int vectors = remaining < VECTORS ? remaining : VECTORS;
      vector_block(a + i * lda, lda, b, width, inner, bias, out + i * ldo, ldo, rows, col, vectors, count, resume);
    }
  }
}

/* (l0 + l2) + (l1 + l3): how the four lanes of a dot product are added. */
static inline float lanes_sum(vec4 lanes) { return (lanes[0] + lanes[2]) + (lanes[1] + lanes[3]); }

/* Σ_p x[p]·w[p] over k terms in four lanes, then the other terms, then + bias (groups of four columns). */
static inline float dot4(const float *x, const float *w, int k, float bias) {
  vec4 lanes = (vec4){0};
  const int main = k / 4 * 4;
  for (int p = 0; p < main; p += 4) lanes = lanes + load4(x + p) * load4(w + p);
  float sum = lanes_sum(lanes);
  for (int p = main; p < k; p++) sum = sum + x[p] * w[p];
  return sum + bias;
}

/* dot4 with two four-lane accumulators over the first 8·⌊k/8⌋ terms (the last n mod 4 columns). */
static inline float dot8(const float *x, const float *w, int k, float bias) {
  vec4 low = (vec4){0}, high = (vec4){0};
  const int main = k / 8 * 8;
  for (int p = 0; p < main; p += 8) {
    low = low + load4(x + p) * load4(w + p);
    high = high + load4(x + p + 4) * load4(w + p + 4);
  }
  float sum = lanes_sum(low + high);
  for (int p = main; p < k; p++) sum = sum + x[p] * w[p];
  return sum + bias;
}

/* out[r] = bias[r] + x[r]·W[r]ᵀ for K runs: x (K, N, k), W (K, n, k), bias (K, n), out (K, N, n), all
   contiguous; ``packed`` is scratch of k × 8·⌊n/8⌋ floats. */
void qspirl_linear_forward_f32(const float *x, const float *weight, const float *bias, float *out, float *packed,
    int K, size_t N, int k, int n) {
  const int wide = n / 8 * 8, grouped = wide + (n - wide) / 4 * 4;
  for (int r = 0; r < K; r++) {
    const float *xr = x + (size_t)r * N * k, *wr = weight + (size_t)r * n * k, *br = bias + (size_t)r * n;
    float *outr = out + (size_t)r * N * n;
    for (int p = 0; p < k; p++)
      for (int j = 0; j < wide; j++) packed[(size_t)p * wide + j] = wr[(size_t)j * k + p];
    if (wide) vector_columns(xr, (size_t)k, packed, wide, k, br, outr, (size_t)n, N, wide, 0);
    for (size_t i = 0; i < N; i++) {
      const float *row = xr + i * k;
      for (int j = wide; j < grouped; j++) outr[i * n + j] = dot4(row, wr + (size_t)j * k, k, br[j]);
      for (int j = grouped; j < n; j++) outr[i * n + j] = dot8(row, wr + (size_t)j * k, k, br[j]);
    }
  }
}

/* out[r] = a[r]·b[r] for K runs: a (K, N, m), b (K, m, n), out (K, N, n), all contiguous; ``packed`` is
   scratch of m × 8·⌈n/8⌉ floats (b's rows padded with zeros to whole vectors). */
void qspirl_bmm_f32(const float *a, const float *b, float *out, float *packed, int K, size_t N, int m, int n) {
  const int width = (n + 7) / 8 * 8;
  for (int r = 0; r < K; r++) {
    const float *br = b + (size_t)r * m * n;
    for (int p = 0; p < m; p++) {
      memcpy(packed + (size_t)p * width, br + (size_t)p * n, (size_t)n * sizeof(float));
      memset(packed + (size_t)p * width + n, 0, (size_t)(width - n) * sizeof(float));
    }
    vector_columns(a + (size_t)r * N * m, (size_t)m, packed, width, m, NULL, out + (size_t)r * N * n, (size_t)n, N, n, 0);
  }
}

/* out[r] = x[r]ᵀ·g[r] (k × n) for K runs: x (K, N, k), g (K, N, n), out (K, k, n), all contiguous. Scratch:
   ``xt`` k × N and ``gp`` N × 8·⌈n/8⌉ floats (x transposed, g padded), ``part`` k × n. The order of the sums
   over p: the first 4·⌊k/4⌋ rows × 8·⌊n/8⌋ columns in blocks of BLOCK, the last partial block first, then
   the others in order, each from +0 and added to the sum of those before; those rows' other columns
   term by term over the last partial block, then on over the others; the other rows term by term. */
#define BLOCK 112
void qspirl_linear_grad_weight_f32(const float *x, const float *g, float *out, float *xt, float *gp, float *part,
    int K, size_t N, int k, int n) {
  const int width = (n + 7) / 8 * 8, rows = k / 4 * 4, wide = n / 8 * 8;
  const size_t full = N / BLOCK * BLOCK, first = N % BLOCK ? full : 0;
  for (int r = 0; r < K; r++) {
    const float *xr = x + (size_t)r * N * k, *gr = g + (size_t)r * N * n;
    float *outr = out + (size_t)r * k * n;
    for (size_t p = 0; p < N; p++) {
      for (int i = 0; i < k; i++) xt[(size_t)i * N + p] = xr[p * k + i];
      memcpy(gp + p * width, gr + p * n, (size_t)n * sizeof(float));
      memset(gp + p * width + n, 0, (size_t)(width - n) * sizeof(float));
    }
    if (rows < k)
      vector_columns(xt + (size_t)rows * N, N, gp, width, (int)N, NULL, outr + (size_t)rows * n, (size_t)n,
          (size_t)(k - rows), n, 0);
    if (!rows) continue;
    if (wide < n) {
      vector_columns(xt + first, N, gp + first * width + wide, width, (int)(N - first), NULL, outr + wide, (size_t)n,
          (size_t)rows, n - wide, 0);
      if (first)
        vector_columns(xt, N, gp + wide, width, (int)first, NULL, outr + wide, (size_t)n, (size_t)rows, n - wide, 1);
    }
    if (!wide) continue;
    const size_t blocks = (N + BLOCK - 1) / BLOCK;
    for (size_t b = 0; b < blocks; b++) {
      const size_t start = first ? (b ? (b - 1) * BLOCK : first) : b * BLOCK;
      const size_t length = N - start < BLOCK ? N - start : BLOCK;
      float *sum = b ? part : outr;
      vector_columns(xt + start, N, gp + start * width, width, (int)length, NULL, sum, (size_t)n, (size_t)rows, wide, 0);
      if (b)
        for (int i = 0; i < rows; i++)
          for (int j = 0; j < wide; j++) outr[(size_t)i * n + j] = outr[(size_t)i * n + j] + part[(size_t)i * n + j];
    }
  }
}
