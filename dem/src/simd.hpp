// Vector helpers of the hot loops (internal to dem/): the clones each loop is compiled to,
// and four doubles as one vector.
#pragma once

#include <cstddef>

// The hot loops are compiled three times, for AVX-512 (x86-64-v4: 512-bit vectors, 32 vector
// and 8 mask registers), for AVX2 + FMA (x86-64-v3) and for the baseline, and the loader picks
// one for the machine (GNU ifunc). The lanes are independent and nothing is contracted
// (-ffp-contract=off), so every clone gives the same bits; every thread runs the same clone in any case. Loops
// that use it are functions of their own, called from inside a parallel section (team()): the
// section's body, a lambda (or an OpenMP region's outlined body), would not inherit the clones.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define GW_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define GW_CLONES
#endif

namespace granwave::dem {

// Four doubles as one vector (GNU vector extension: AVX for the x86-64-v3 clone, two SSE
// halves for the baseline; the lanes are independent, so both give the same bits). It is read
// over records of four doubles (Engine::PairForce, the sampler's shares), hence may_alias.
typedef double V4 __attribute__((vector_size(32), __may_alias__));
typedef long long V4i __attribute__((vector_size(32)));

// The 4 x 4 transpose of rows r0..r3 into out[0..3] (out[k][u] = r_u[k]), in shuffles.
[[gnu::always_inline]] inline void transpose4(V4 r0, V4 r1, V4 r2, V4 r3, V4* out) {
  const V4 t0 = __builtin_shuffle(r0, r1, V4i{0, 4, 2, 6}), t1 = __builtin_shuffle(r0, r1, V4i{1, 5, 3, 7});
  const V4 t2 = __builtin_shuffle(r2, r3, V4i{0, 4, 2, 6}), t3 = __builtin_shuffle(r2, r3, V4i{1, 5, 3, 7});
  out[0] = __builtin_shuffle(t0, t2, V4i{0, 1, 4, 5});
  out[1] = __builtin_shuffle(t1, t3, V4i{0, 1, 4, 5});
  out[2] = __builtin_shuffle(t0, t2, V4i{2, 3, 6, 7});
  out[3] = __builtin_shuffle(t1, t3, V4i{2, 3, 6, 7});
}

}  // namespace granwave::dem
