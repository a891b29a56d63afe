/*
 * dspkit_real.h - the one floating-point type of the kit's controllers and units.
 *
 * One source, two builds: float for the DSP firmware (the default: a DSP without
 * double-precision hardware), double for the host with -DDSPKIT_REAL_DOUBLE (hil sim,
 * hil loop --dsp-impl c and the engines run that build; hil/dspkit/build.py compiles
 * both). DSPKIT_R(1.5) writes a literal of the type, DSPKIT_COS etc. the libm function of
 * the type, so the float build never touches double arithmetic.
 *
 * The float32 departures of the controllers (the reference as a hi + lo pair, the
 * estimator's Kahan sum) reduce to plain arithmetic in the double build: lo is 0 there
 * and the sum is the plain trapezoid of hil/controllers/base.py.
 */
#ifndef DSPKIT_REAL_H
#define DSPKIT_REAL_H

#ifdef DSPKIT_REAL_DOUBLE
typedef double dspkit_real_t;
#define DSPKIT_R(x) x
#define DSPKIT_COS cos
#define DSPKIT_EXP exp
#define DSPKIT_TANH tanh
#define DSPKIT_FABS fabs
#define DSPKIT_SQRT sqrt
#define DSPKIT_HYPOT hypot
#define DSPKIT_COPYSIGN copysign
#define DSPKIT_LRINT lrint
#else
typedef float dspkit_real_t;
#define DSPKIT_R(x) x##f
#define DSPKIT_COS cosf
#define DSPKIT_EXP expf
#define DSPKIT_TANH tanhf
#define DSPKIT_FABS fabsf
#define DSPKIT_SQRT sqrtf
#define DSPKIT_HYPOT hypotf
#define DSPKIT_COPYSIGN copysignf
#define DSPKIT_LRINT lrintf
#endif

/* DSPKIT_SIMD_LOOP before a loop without a reduction: in the host's double build made
 * with -DDSPKIT_HOST_SIMD -fopenmp-simd (hil/dspkit/build.py), "omp simd", with exp
 * declared as glibc's vector math library (libmvec: within 4 ulp of libm's exp, which
 * glibc's headers declare so only under -ffast-math; nothing else of -ffast-math is used,
 * so every other operation rounds as Python's float64 does); nothing in the firmware. */
#if defined(DSPKIT_REAL_DOUBLE) && defined(DSPKIT_HOST_SIMD)
#include <math.h>
__attribute__((__simd__("notinbranch"))) extern double exp(double);
#define DSPKIT_SIMD_LOOP _Pragma("omp simd")
#else
#define DSPKIT_SIMD_LOOP
#endif

/* lo of a float32 pair hi + lo (dspkit_reference_t): the generated remainder in the
 * firmware build, 0 in the double build (hi is the float64 value itself there). */
#ifdef DSPKIT_REAL_DOUBLE
#define DSPKIT_F32_LO(x) 0.0
#else
#define DSPKIT_F32_LO(x) DSPKIT_R(x)
#endif

#endif /* DSPKIT_REAL_H */
