/* Native CPU kernels of the stacked Linear layers' products (qspirl.agents.linear_native builds and
   loads this file; docs/reproducibility.md, "The Linear layers' native kernels"): the forward
   baddbmm bias + x·Wᵀ, the input gradient g·W and the weight gradient xᵀ·g, for K runs of float32
   at once. Each output is summed in the order the pinned MKL (MKL_CBWR=COMPATIBLE, one thread) sums
   it for these shapes, products rounded, then added, no FMA; each function says which order.
   qspirl.agents.linear_native checks every shape against torch to the bit before it uses them.
   Compiled with -ffp-contract=off and without -ffast-math, so that nothing is contracted or
   reordered; vectors of another width (the baseline build's SSE2 halves) give the same bits. */
#include <stddef.h>
#include <string.h>

typedef float vec8 __attribute__((vector_size(32)));
typedef float vec4 __attribute__((vector_size(16)));

/* Rows of the output a block sums together, and column vectors of eight at the most. */
#define ROWS 4
#define VECTORS 3
/* Terms of the weight gradient's blocks. */
#define BLOCK 112

#define INLINE static inline __attribute__((always_inline))

INLINE vec8 load8(const float *from) {
  vec8 value;
  memcpy(&value, from, sizeof value);
  return value;
}

INLINE vec4 load4(const float *from) {
  vec4 value;
  memcpy(&value, from, sizeof value);
  return value;
}

INLINE void store8(float *to, vec8 value) { memcpy(to, &value, sizeof value); }

/* Operand a of a block: element (row i, term p) at a[i·row + p·term]. */
typedef struct {
  const float *a;
  size_t row, term;
} Rows;

/* out[i][col + v·8 + c] = Σ_p a(i, p)·b[p][col + v·8 + c] (+ bias) for ``rows`` ≤ ROWS rows and
   ``vectors`` ≤ VECTORS column vectors, b (inner × width), each sum in order of p from +0, or with
   ``resume`` from the value in out (the sum goes on over another range of p); columns from ``count`` on
   are left alone (b has ``width`` ≥ their vectors' columns). */
INLINE void vector_block(Rows a, const float *b, size_t width, int inner, const float *bias, float *out, size_t ldo,
    int rows, int col, int vectors, int count, int resume) {
  vec8 sum[ROWS][VECTORS];
  for (int r = 0; r < rows; r++)
    for (int v = 0; v < vectors; v++) {
      float lanes[8] = {0};
      const int left = count - (col + v * 8);
      if (resume) memcpy(lanes, out + (size_t)r * ldo + col + v * 8, (size_t)(left < 8 ? left : 8) * sizeof(float));
      sum[r][v] = load8(lanes);
    }
  for (int p = 0; p < inner; p++) {
    vec8 column[VECTORS];
    for (int v = 0; v < vectors; v++) column[v] = load8(b + (size_t)p * width + col + v * 8);
    for (int r = 0; r < rows; r++) {
      const vec8 factor = (vec8){0} + a.a[(size_t)r * a.row + (size_t)p * a.term];
      for (int v = 0; v < vectors; v++) sum[r][v] = sum[r][v] + factor * column[v];
    }
  }
  for (int r = 0; r < rows; r++)
    for (int v = 0; v < vectors; v++) {
      const vec8 value = bias ? sum[r][v] + load8(bias + col + v * 8) : sum[r][v];
      const int left = count - (col + v * 8);
      float lanes[8];
      store8(lanes, value);
      memcpy(out + (size_t)r * ldo + col + v * 8, lanes, (size_t)(left < 8 ? left : 8) * sizeof(float));
    }
}

#define BLOCK_CASE(R, V) \
  case (R) * 4 + (V): vector_block(a, b, width, inner, bias, out, ldo, R, col, V, count, resume); break;

/* vector_block with its sizes as constants, so that the compiler holds the sums in registers. */
static void any_block(Rows a, const float *b, size_t width, int inner, const float *bias, float *out, size_t ldo,
    int rows, int col, int vectors, int count, int resume) {
  switch (rows * 4 + vectors) {
    BLOCK_CASE(4, 3) BLOCK_CASE(4, 2) BLOCK_CASE(4, 1)
    BLOCK_CASE(3, 3) BLOCK_CASE(3, 2) BLOCK_CASE(3, 1)
    BLOCK_CASE(2, 3) BLOCK_CASE(2, 2) BLOCK_CASE(2, 1)
    BLOCK_CASE(1, 3) BLOCK_CASE(1, 2) BLOCK_CASE(1, 1)
  }
}

/* The columns [0, count) of ``rows`` rows of out as vector_block's sums over b (inner × width). */
static void vector_columns(Rows a, const float *b, size_t width, int inner, const float *bias, float *out, size_t ldo,
    size_t rows, int count, int resume) {
  for (size_t i = 0; i < rows; i += ROWS) {
    const int block_rows = rows - i < ROWS ? (int)(rows - i) : ROWS;
    const Rows from = {a.a + i * a.row, a.row, a.term};
    for (int col = 0; col < count; col += VECTORS * 8) {
      const int remaining = (count - col + 7) / 8;
      const int vectors = remaining < VECTORS ? remaining : VECTORS;
      any_block(from, b, width, inner, bias, out + i * ldo, ldo, block_rows, col, vectors, count, resume);
    }
  }
}

/* ROWS rows' four-lane dot products of one column finished: lanes[r] of row r (of x, rows k apart) added
   as (l0 + l2) + (l1 + l3), the terms from ``main`` on one by one, then + bias; one lane a row. */
INLINE vec4 finish(const vec4 lanes[ROWS], const float *x, int k, const float *w, int main, float bias) {
  vec4 lane[4];
  for (int l = 0; l < 4; l++) lane[l] = (vec4){lanes[0][l], lanes[1][l], lanes[2][l], lanes[3][l]};
  vec4 sum = (lane[0] + lane[2]) + (lane[1] + lane[3]);
  for (int p = main; p < k; p++) sum = sum + (vec4){x[p], x[k + p], x[2 * k + p], x[3 * k + p]} * w[p];
  return sum + bias;
}

/* ROWS rows' group of four columns: lane l of a column sums its terms ≡ l mod 4 of the first 4·⌊k/4⌋,
   two columns to a vector (``pairs`` holds both pairs' weights lane by lane, k/4 vectors a pair). */
INLINE void dot4_group(const float *x, int k, const float *pairs, const float *w, const float *bias, float *out,
    size_t ldo) {
  vec8 sums[2][ROWS];
  for (int h = 0; h < 2; h++)
    for (int r = 0; r < ROWS; r++) sums[h][r] = (vec8){0};
  const int quads = k / 4;
  for (int q = 0; q < quads; q++) {
    const vec8 first = load8(pairs + (size_t)q * 8), second = load8(pairs + ((size_t)quads + q) * 8);
    for (int r = 0; r < ROWS; r++) {
      const vec4 four = load4(x + (size_t)r * k + 4 * q);
      const vec8 both = __builtin_shufflevector(four, four, 0, 1, 2, 3, 0, 1, 2, 3);
      sums[0][r] = sums[0][r] + both * first;
      sums[1][r] = sums[1][r] + both * second;
    }
  }
  for (int c = 0; c < 4; c++) {
    vec4 lanes[ROWS];
    for (int r = 0; r < ROWS; r++)
      lanes[r] = c % 2 ? __builtin_shufflevector(sums[c / 2][r], sums[c / 2][r], 4, 5, 6, 7)
                       : __builtin_shufflevector(sums[c / 2][r], sums[c / 2][r], 0, 1, 2, 3);
    const vec4 column = finish(lanes, x, k, w + (size_t)c * k, quads * 4, bias[c]);
    for (int r = 0; r < ROWS; r++) out[(size_t)r * ldo + c] = column[r];
  }
}

/* ROWS rows of one column of the last n mod 4: two four-lane accumulators over the first 8·⌊k/8⌋ terms
   (one vector of eight), added lane by lane, then finished as a group's. */
INLINE void dot8(const float *x, int k, const float *w, float bias, float *out, size_t ldo) {
  vec8 sums[ROWS];
  for (int r = 0; r < ROWS; r++) sums[r] = (vec8){0};
  const int main = k / 8 * 8;
  for (int p = 0; p < main; p += 8) {
    const vec8 weights = load8(w + p);
    for (int r = 0; r < ROWS; r++) sums[r] = sums[r] + load8(x + (size_t)r * k + p) * weights;
  }
  vec4 lanes[ROWS];
  for (int r = 0; r < ROWS; r++)
    lanes[r] = __builtin_shufflevector(sums[r], sums[r], 0, 1, 2, 3) + __builtin_shufflevector(sums[r], sums[r], 4, 5, 6, 7);
  const vec4 column = finish(lanes, x, k, w, main, bias);
  for (int r = 0; r < ROWS; r++) out[(size_t)r * ldo] = column[r];
}

/* out[r] = bias[r] + x[r]·W[r]ᵀ for K runs: x (K, N, k), W (K, n, k), bias (K, n), out (K, N, n), all
   contiguous, N a multiple of ROWS; ``packed`` is scratch of k × 8·⌊n/8⌋ + 4·k floats. The order: the
   first 8·⌊n/8⌋ columns term by term from +0, then + bias; the next columns in groups of four as
   dot4_group's four-lane dot products; the last n mod 4 as dot8's. */
void qspirl_linear_forward_f32(const float *x, const float *weight, const float *bias, float *out, float *packed,
    int K, size_t N, int k, int n) {
  const int wide = n / 8 * 8, grouped = wide + (n - wide) / 4 * 4, quads = k / 4;
  float *pairs = packed + (size_t)k * wide;
  for (int r = 0; r < K; r++) {
    const float *xr = x + (size_t)r * N * k, *wr = weight + (size_t)r * n * k, *br = bias + (size_t)r * n;
    float *outr = out + (size_t)r * N * n;
    for (int p = 0; p < k; p++)
      for (int j = 0; j < wide; j++) packed[(size_t)p * wide + j] = wr[(size_t)j * k + p];
    for (int c = 0; c < grouped - wide; c++)
      for (int q = 0; q < quads; q++)
        memcpy(pairs + ((size_t)(c / 2) * quads + q) * 8 + (c % 2) * 4, wr + (size_t)(wide + c) * k + 4 * q,
            sizeof(vec4));
    if (wide) vector_columns((Rows){xr, (size_t)k, 1}, packed, (size_t)wide, k, br, outr, (size_t)n, N, wide, 0);
    for (size_t i = 0; i < N; i += ROWS) {
      const float *rows = xr + i * k;
      float *to = outr + i * n;
      if (grouped > wide) dot4_group(rows, k, pairs, wr + (size_t)wide * k, br + wide, to + wide, (size_t)n);
      for (int j = grouped; j < n; j++) dot8(rows, k, wr + (size_t)j * k, br[j], to + j, (size_t)n);
    }
  }
}

/* out[r] = a[r]·b[r] for K runs: a (K, N, m), b (K, m, n), out (K, N, n), all contiguous; ``packed`` is
   scratch of m × 8·⌈n/8⌉ floats (b's rows padded with zeros to whole vectors). Each sum term by term
   in order of the inner index, from +0. */
void qspirl_bmm_f32(const float *a, const float *b, float *out, float *packed, int K, size_t N, int m, int n) {
  const int width = (n + 7) / 8 * 8;
  for (int r = 0; r < K; r++) {
    const float *br = b + (size_t)r * m * n;
    for (int p = 0; p < m; p++) {
      memcpy(packed + (size_t)p * width, br + (size_t)p * n, (size_t)n * sizeof(float));
      memset(packed + (size_t)p * width + n, 0, (size_t)(width - n) * sizeof(float));
    }
    vector_columns((Rows){a + (size_t)r * N * m, (size_t)m, 1}, packed, (size_t)width, m, NULL,
        out + (size_t)r * N * n, (size_t)n, N, n, 0);
  }
}

/* out[r] = x[r]ᵀ·g[r] (k × n) for K runs: x (K, N, k), g (K, N, n), out (K, k, n), all contiguous. Scratch:
   ``tail`` N × 8 floats (g's last n mod 8 columns, padded), ``part`` k × n. The order of the sums over p:
   the first 4·⌊k/4⌋ rows × 8·⌊n/8⌋ columns in blocks of BLOCK terms, the last partial block first, then
   the others in order, each from +0 and added to the sum of those before; those rows' other columns
   term by term over the last partial block, then on over the others; the other rows term by term. */
void qspirl_linear_grad_weight_f32(const float *x, const float *g, float *out, float *tail, float *part, int K,
    size_t N, int k, int n) {
  const int rows = k / 4 * 4, wide = n / 8 * 8;
  const size_t full = N / BLOCK * BLOCK, first = N % BLOCK ? full : 0, blocks = (N + BLOCK - 1) / BLOCK;
  for (int r = 0; r < K; r++) {
    const float *xr = x + (size_t)r * N * k, *gr = g + (size_t)r * N * n;
    float *outr = out + (size_t)r * k * n;
    const Rows lower = {xr + rows, 1, (size_t)k}, upper = {xr, 1, (size_t)k}, early = {xr + first * k, 1, (size_t)k};
    if (wide < n)
      for (size_t p = 0; p < N; p++) {
        memcpy(tail + p * 8, gr + p * n + wide, (size_t)(n - wide) * sizeof(float));
        memset(tail + p * 8 + (n - wide), 0, (size_t)(8 - (n - wide)) * sizeof(float));
      }
    if (rows < k) {
      float *to = outr + (size_t)rows * n;
      if (wide) vector_columns(lower, gr, (size_t)n, (int)N, NULL, to, (size_t)n, (size_t)(k - rows), wide, 0);
      if (wide < n) vector_columns(lower, tail, 8, (int)N, NULL, to + wide, (size_t)n, (size_t)(k - rows), n - wide, 0);
    }
    if (!rows) continue;
    if (wide < n) {
      vector_columns(early, tail + first * 8, 8, (int)(N - first), NULL, outr + wide, (size_t)n, (size_t)rows,
          n - wide, 0);
      if (first) vector_columns(upper, tail, 8, (int)first, NULL, outr + wide, (size_t)n, (size_t)rows, n - wide, 1);
    }
    if (!wide) continue;
    for (size_t b = 0; b < blocks; b++) {
      const size_t start = first ? (b ? (b - 1) * BLOCK : first) : b * BLOCK;
      const size_t length = N - start < BLOCK ? N - start : BLOCK;
      const Rows block = {xr + start * k, 1, (size_t)k};
      float *sum = b ? part : outr;
      vector_columns(block, gr + start * n, (size_t)n, (int)length, NULL, sum, (size_t)n, (size_t)rows, wide, 0);
      if (b)
        for (int i = 0; i < rows; i++)
          for (int j = 0; j < wide; j++) outr[(size_t)i * n + j] = outr[(size_t)i * n + j] + part[(size_t)i * n + j];
    }
  }
}
