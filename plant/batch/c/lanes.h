/* The arithmetic type of the batch kernels, built two ways from one source:
 *
 *   LANES 1 (default): `real` is double and the functions are the C library's, the ones
 *     Python's math module calls, so a plant's tick is the scalar plant's to the last bit;
 *   LANES 4 (-DLANES=4 -mavx2, linked with -lmvec) or 8 (-DLANES=8 -mavx512f): `real` is a
 *     GCC vector of 4 (8) doubles (that many plants at once, each lane the same operations
 *     in the same order) and exp, log, tanh, sin, cos are glibc's vector math library
 *     (libmvec, within 4 ulp of libm); sqrt, floor and fabs are exact either way.
 *
 * Every lane is one plant and no lane reads another, so a plant's numbers do not depend on
 * the batch it is in or its place in it: a short last block repeats the last plant in its
 * unused lanes and stores only the used ones.
 *
 * Masks: a comparison gives `mask` (int 0/1, or a vector of 0/-1); combine them with | and
 * &, choose with sel(m, a, b), read lane j with LANE(x, j).
 */
#ifndef LANES_H
#define LANES_H

#include <math.h>
#include <string.h>

#ifndef LANES
#define LANES 1
#endif

#if LANES == 4 || LANES == 8
#include <immintrin.h>
typedef double real __attribute__((vector_size(8 * LANES)));
typedef long long mask __attribute__((vector_size(8 * LANES)));
#if LANES == 4 /* libmvec's AVX2 variants */
#define MVEC(name) _ZGVdN4v_##name
typedef __m256d vreg;
#define VSQRT _mm256_sqrt_pd
#define VFLOOR _mm256_floor_pd
#else /* its AVX-512 ones */
#define MVEC(name) _ZGVeN8v_##name
typedef __m512d vreg;
#define VSQRT _mm512_sqrt_pd
#define VFLOOR _mm512_floor_pd
#endif
extern vreg MVEC(exp)(vreg);
extern vreg MVEC(tanh)(vreg);
extern vreg MVEC(sin)(vreg);
extern vreg MVEC(cos)(vreg);
extern vreg MVEC(log)(vreg);
static inline real r_exp(real x) { return (real)MVEC(exp)((vreg)x); }
static inline real r_tanh(real x) { return (real)MVEC(tanh)((vreg)x); }
static inline real r_sin(real x) { return (real)MVEC(sin)((vreg)x); }
static inline real r_cos(real x) { return (real)MVEC(cos)((vreg)x); }
static inline real r_log(real x) { return (real)MVEC(log)((vreg)x); }
static inline real r_sqrt(real x) { return (real)VSQRT((vreg)x); }
static inline real r_floor(real x) { return (real)VFLOOR((vreg)x); }
static inline real splat(double x)
{
    real v = {0};
    for (int j = 0; j < LANES; j++) v[j] = x;
    return v;
}
static inline real r_fabs(real x)
{
    mask mag = {0};
    for (int j = 0; j < LANES; j++) mag[j] = 0x7fffffffffffffffLL;
    return (real)((mask)x & mag);
}
static inline real sel(mask m, real a, real b)
{
    return (real)(((mask)a & m) | ((mask)b & ~m));
}
#define LANE(x, j) ((x)[j])
#elif LANES == 1
typedef double real;
typedef int mask;
#define r_exp exp
#define r_tanh tanh
#define r_sin sin
#define r_cos cos
#define r_log log
#define r_sqrt sqrt
#define r_floor floor
#define r_fabs fabs
static inline real splat(double x) { return x; }
static inline real sel(mask m, real a, real b) { return m ? a : b; }
#define LANE(x, j) ((void)(j), (x))
#else
#error "LANES must be 1, 4 or 8"
#endif

/* lanes i0 .. i0+LANES-1 of a row of n doubles (past the end: the last one again) */
static inline real ld(const double *row, long i0, long n)
{
#if LANES == 1
    (void)n;
    return row[i0];
#else
    real v = {0};
    if (i0 + LANES <= n) {
        memcpy(&v, row + i0, sizeof v);
    } else {
        for (int j = 0; j < LANES; j++) v[j] = row[i0 + j < n ? i0 + j : n - 1];
    }
    return v;
#endif
}

/* the used lanes of v into row */
static inline void st(double *row, long i0, long n, real v)
{
#if LANES == 1
    (void)n;
    row[i0] = v;
#else
    if (i0 + LANES <= n) {
        memcpy(row + i0, &v, sizeof v);
        return;
    }
    for (int j = 0; j < LANES && i0 + j < n; j++) row[i0 + j] = v[j];
#endif
}

/* lane j of a mask as 0/1 */
#define ON(m, j) (LANE(m, j) != 0)

#endif
