/* Native CPU kernels of the VQC state-vector simulator (qspirl.agents.vqc_native builds and loads
   this file; docs/reproducibility.md, "The circuit's native kernels"). The state is split into real
   and imaginary planes of 2^q × B, the batch of B circuits last; the CRot matrices are (L·q, 8, B).
   Compiled with -ffp-contract=off and without -ffast-math: their bits must equal the torch kernels'.
   The loader builds it with -mavx2 where the CPU has AVX2, else for the baseline x86-64 (SSE2): the
   same operations on vectors of another width, so the same bits. */
#include <stddef.h>
#include <string.h>

/* Circuits (lanes) that go through the whole circuit together: their state, 2 × 256 × 64 values of
   8 qubits, stays in the L2 cache. A batch is a multiple of 16 lanes, the last chunk may be shorter. */
#define CHUNK 64

#define REAL float
#define NAME(x) x##_f32
#include "vqc_kernels.h"
#undef REAL
#undef NAME
#undef VLEN
#define REAL double
#define NAME(x) x##_f64
#include "vqc_kernels.h"
