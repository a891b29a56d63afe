/* random.gauss's Box-Muller on blocks of uniform pairs, in C: the compiled copy of the
 * numpy transform in hil/campaign/sweep/noise.py (GyroNoise._fill), which copies CPython's
 * random.gauss:
 *     x2pi = u1·2π,  g2rad = sqrt(−2·log(1 − u2)),  z1 = cos(x2pi)·g2rad,  z2 = sin(x2pi)·g2rad
 * Built on plant/batch/c/lanes.h; one pair per lane, so a pair's normals do not depend on
 * where it is in the block. Held to the scalar Plant's noise (1e-18 rad/s) by
 * tests/campaign/test_batched_loop.py::test_gyro_noise_is_the_scalar_plants.
 */
#include "lanes.h"

int gauss_lanes(void) { return LANES; }

/* element 2·i + off of u (i past the end: the last pair again), for lanes i0.. */
static inline real ld_pair(const double *u, long i0, long n, int off)
{
#if LANES == 1
    (void)n;
    return u[2 * i0 + off];
#else
    real v = {0};
    for (int j = 0; j < LANES; j++) v[j] = u[2 * (i0 + j < n ? i0 + j : n - 1) + off];
    return v;
#endif
}

/* n pairs u = (u1, u2, u1, u2, ...) into first (cos) and second (sin), n each */
void gauss_pairs(long n, const double *u, double *first, double *second)
{
    const double twopi = 6.283185307179586; /* 2π, as noise.TWOPI */
    for (long i0 = 0; i0 < n; i0 += LANES) {
        real x2pi = ld_pair(u, i0, n, 0) * twopi;
        real g2rad = r_sqrt(r_log(1.0 - ld_pair(u, i0, n, 1)) * -2.0);
        st(first, i0, n, r_cos(x2pi) * g2rad);
        st(second, i0, n, r_sin(x2pi) * g2rad);
    }
}
