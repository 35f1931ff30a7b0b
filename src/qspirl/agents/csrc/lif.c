/* Native CPU kernels of the Norse LIF layer's forward pass and backpropagation through time
   (qspirl.agents.lif_native builds and loads this file; docs/reproducibility.md, "The spiking
   layers' native kernels"). Tensors are (K, T, M): K runs, T time steps, M = batch × neurons
   columns, each run with its own (T, T) drive kernel and leak. Every operation of the torch path
   (qspirl.agents.spiking, _NorseBPTT) in the same order and rounded alike: the drive kernel's
   product as the pinned MKL GEMM sums it (term by term in order of the time step, from zero, no
   FMA), the recursion over T as ATen's AVX2 addcmul rounds it (one fused multiply-add, FMA below).
   Compiled with -ffp-contract=off and without -ffast-math, so that no other operation is contracted
   or reordered. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

/* Columns that go through all T steps together: T × 64 values of each input stay in the L1 cache. */
#define COLUMNS 64
/* The width of the vectors the full blocks run in: one AVX2 register. */
#define VECTOR_BYTES 32

#define REAL float
#define NAME(x) x##_f32
#define FMA fmaf
#define MASK_INT int32_t
#include "lif_kernels.h"
#undef REAL
#undef NAME
#undef FMA
#undef MASK_INT
#define REAL double
#define NAME(x) x##_f64
#define FMA fma
#define MASK_INT int64_t
#include "lif_kernels.h"
