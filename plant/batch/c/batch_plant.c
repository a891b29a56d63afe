/* One tick of N plants in C: the compiled copy of plant.Plant.step, for BatchPlant's
 * "c" kernel (plant/batch/native.py loads it through ctypes).
 *
 * Copies, operation for operation and in Python's evaluation order (left to right, no
 * fused multiply-add: built with -ffp-contract=off), so that the LANES 1 build is the
 * scalar plant to the last bit (it calls the C library's sin/cos/exp/tanh/sqrt, the ones
 * Python's math module calls) and the LANES 4 build (four plants per vector, libmvec) is
 * within a few ulp per call (lanes.h):
 *   - plant.actuators: az_demand, el_demand (limit), lag_stages, dead_zone, torque_arm;
 *   - plant.dynamics: stribeck, derivative, rk4_step, end_stop, applied_torques;
 *   - plant.sensors.quantise, and the noise-free part of Plant.measure's gyro rates;
 *   - plant.plant.Plant.step: their order, the saturation and end-stop counters.
 * Held equal to N scalar plants by tests/plant/test_plant_batch_native.py; anything
 * changed in those functions must be changed here.
 *
 * Every plant is independent (no sum over the batch), so a plant's numbers do not depend
 * on the batch it is in. Layout: per-plant numbers are rows of n doubles (row f of K is
 * coefficient f of plant.dynamics.Coefficients for every plant).
 */
#include <stddef.h>

#include "lanes.h"

/* plant.dynamics.Coefficients, in its field order */
typedef struct {
    real m11_0, b, c, g, grav_mass, eq_spring;
    real fv1, fc1, fsc1, ivs1, ive1;
    real fv2, fc2, fsc2, ivs2, ive2;
    real td1, td2, jr1, k1, k2, jm2, la, lb, phi0, sphi0, cphi0, ks, alpha, cs;
} coef_t;
#define N_COEF 30

/* the actuator and travel numbers of BatchPlant, rows of A */
enum { A_TMAX1, A_TMAX2, A_FMAX2, A_D1H, A_D1F, A_D2H, A_D2F, A_EL_MIN, A_EL_MAX, A_LSB1,
       A_LSB2, N_ACT };

/* hull channels (HullMotion order) */
enum { H_PSI, H_PSI_D, H_PSI_DD, H_TH, H_TH_D, H_TH_DD, H_AZ };

typedef struct { real psi_d, psi_dd, cth, sth, th_dd, a_z; } hull_t;

/* plant.actuators.dead_zone */
static inline real dead_zone(real delta, real alpha)
{
    real hi = delta - alpha;
    real lo = delta + alpha;
    return 0.5 * (hi + r_fabs(hi)) + 0.5 * (lo - r_fabs(lo));
}

/* plant.dynamics.stribeck */
static inline real stribeck(real v, real fv, real fc, real fsc, real ivs, real ive)
{
    real x = v * ivs;
    return fv * v + (fc + fsc * r_exp(-x * x)) * r_tanh(v * ive);
}

/* plant.actuators.torque_arm: r(q2), m */
static inline real torque_arm(real q2, real a, real b, real phi0)
{
    real phi = phi0 + q2;
    real ab = a * b;
    real cp = r_cos(phi);
    real length = r_sqrt(a * a + b * b - 2.0 * ab * cp);
    return ab * r_sin(phi) / length;
}

/* plant.dynamics.derivative: accelerations (a1, a2, am) */
static inline void derivative(const coef_t *k, int backlash, int linkage, real q2, real w1,
                              real w2, real wm, real qm_minus_q1, real tm1, real tm2,
                              const hull_t *H, real *a1, real *a2, real *am)
{
    real sin2 = r_sin(q2);
    real cos2 = r_cos(q2);
    real m11 = k->m11_0 + cos2 * (k->b + k->c * cos2); /* mass_entries_cos */
    real m22 = k->c;
    real dm = sin2 * (k->b + 2.0 * k->c * cos2); /* mass_slope */
    real p1 = w1 + H->psi_d;
    real cor1 = -dm * p1 * w2;
    real cor2 = 0.5 * dm * p1 * p1;
    real cos_inertial = cos2 * H->cth - sin2 * H->sth;
    real grav2 = k->grav_mass * (k->g + H->a_z) * cos_inertial - k->eq_spring * cos2;
    real fr1 = stribeck(w1, k->fv1, k->fc1, k->fsc1, k->ivs1, k->ive1);
    real fr2 = stribeck(w2, k->fv2, k->fc2, k->fsc2, k->ivs2, k->ive2);
    real tau2, jr2, half_djr2;
    if (linkage) { /* torque_arm_sc */
        real sp = k->sphi0 * cos2 + k->cphi0 * sin2;
        real cp = k->cphi0 * cos2 - k->sphi0 * sin2;
        real ab = k->la * k->lb;
        real length = r_sqrt(k->la * k->la + k->lb * k->lb - 2.0 * ab * cp);
        real r = ab * sp / length;
        real dr = (ab * cp - r * r) / length;
        tau2 = k->k2 * r * tm2;
        jr2 = k->jm2 * r * r;
        half_djr2 = k->jm2 * r * dr;
    } else {
        tau2 = k->k2 * tm2;
        jr2 = k->jm2;
        half_djr2 = splat(0.0);
    }
    *a2 = (tau2 - m22 * H->th_dd - cor2 - half_djr2 * w2 * w2 - grav2 - fr2 - k->td2)
          / (m22 + jr2);
    if (backlash) {
        real dz = dead_zone(qm_minus_q1, k->alpha);
        real shaft = k->ks * dz + k->cs * (wm - w1) * sel(dz != 0.0, splat(1.0), splat(0.0));
        *a1 = (shaft - m11 * H->psi_dd - cor1 - fr1 - k->td1) / m11;
        *am = (k->k1 * tm1 - shaft) / k->jr1;
    } else {
        *a1 = (k->k1 * tm1 - m11 * H->psi_dd - cor1 - fr1 - k->td1) / (m11 + k->jr1);
        *am = 0.0 * *a1;
    }
}

/* plant.actuators.limit: clamp to ±bound; the mask of where it clamped */
static inline mask limit(real *value, real bound)
{
    mask hi = *value > bound;
    mask lo = *value < -bound;
    *value = sel(hi, bound, sel(lo, -bound, *value));
    return hi | lo;
}

/* plant.sensors.quantise: round(x/LSB)·LSB (half counts up); LSB <= 0 is ideal */
static inline real quantise(real x, real lsb)
{
    return sel(lsb > 0.0, r_floor(x / lsb + 0.5) * lsb, x);
}

/* channel c of the hull inputs H of lanes i0.. (hp 0: one hull, the same in every lane) */
static inline real hull_ch(const double *H, int c, long hc, long hp, long i0, long n)
{
    return hp ? ld(H + (ptrdiff_t)c * hc, i0, n) : splat(H[(ptrdiff_t)c * hc]);
}

static inline void hull_at(hull_t *out, const double *H, long hc, long hp, long i0, long n)
{
    real th = hull_ch(H, H_TH, hc, hp, i0, n);
    out->psi_d = hull_ch(H, H_PSI_D, hc, hp, i0, n);
    out->psi_dd = hull_ch(H, H_PSI_DD, hc, hp, i0, n);
    out->cth = r_cos(th);
    out->sth = r_sin(th);
    out->th_dd = hull_ch(H, H_TH_DD, hc, hp, i0, n);
    out->a_z = hull_ch(H, H_AZ, hc, hp, i0, n);
}

/* 1 for the LANES 1 build, 4 for the vector one (plant/batch/native.py checks it) */
int batch_plant_lanes(void) { return LANES; }

/*
 * One tick of n plants (Plant.step for each).
 *   K      N_COEF × n coefficients;  A  N_ACT × n actuator numbers
 *   Y0     the state, rows q1, q2, [qm], w1, w2, [wm] (m = 3 with backlash, else 2) × n
 *   tm1_0, tm2_0  lagged motor torques at the tick's start (n each)
 *   cmd    2 × n joint torque commands (az, el), N·m
 *   H0, Hh, Hf  hull inputs at t, t + h/2, t + h: channel c of plant i at
 *          H[c·hc + i·hp] (hc = n, hp = 1 for one hull per plant; hc = 1, hp = 0 shared)
 *   stop0  whether each plant was at an end stop after the last tick (0/1)
 * Writes Y1 (rows × n, the new state), out (8 × n: tm1, tm2 at t + h; the applied joint
 * torques τ1, τ2 at the new state; the measurement of the new state without gyro noise:
 * encoders q1, q2 quantised, gyros q̇1 + ψ̇, q̇2 + θ̇), flags (3 × n: saturated az,
 * saturated el, at an end stop) and adds to the counters sat_az, sat_el, stop_hits.
 */
void batch_plant_step(long n, int backlash, int linkage, double h, const double *K,
                      const double *A, const double *Y0, const double *tm1_0,
                      const double *tm2_0, const double *cmd, const double *H0,
                      const double *Hh, const double *Hf, long hc, long hp,
                      const unsigned char *stop0, double *Y1, double *out,
                      unsigned char *flags, long long *sat_az, long long *sat_el,
                      long long *stop_hits)
{
    const int m = backlash ? 3 : 2;
    const double hh = 0.5 * h;
    const double h6 = h / 6.0;
    for (long i0 = 0; i0 < n; i0 += LANES) {
        coef_t k;
        real *kf = (real *)&k;
        for (int f = 0; f < N_COEF; f++) kf[f] = ld(K + (ptrdiff_t)f * n, i0, n);
#define ACT(row) ld(A + (ptrdiff_t)(row) * n, i0, n)
#define ROW(base, r) ((base) + (ptrdiff_t)(r) * n)
        real q1 = ld(ROW(Y0, 0), i0, n), q2 = ld(ROW(Y0, 1), i0, n);
        real w1 = ld(ROW(Y0, m), i0, n), w2 = ld(ROW(Y0, m + 1), i0, n);
        real qm = backlash ? ld(ROW(Y0, 2), i0, n) : q1;
        real wm = backlash ? ld(ROW(Y0, 5), i0, n) : w1;

        /* az_demand, el_demand (the arm at the tick's start, as Plant.step) */
        real u1 = ld(cmd, i0, n) / k.k1;
        mask sat1 = limit(&u1, ACT(A_TMAX1));
        real u2;
        mask sat2;
        if (linkage) {
            real force = ld(ROW(cmd, 1), i0, n) / torque_arm(q2, k.la, k.lb, k.phi0);
            mask sat_f = limit(&force, ACT(A_FMAX2));
            u2 = force / k.k2;
            sat2 = limit(&u2, ACT(A_TMAX2)) | sat_f;
        } else {
            u2 = ld(ROW(cmd, 1), i0, n) / k.k2;
            sat2 = limit(&u2, ACT(A_TMAX2));
        }

        /* lag_stages */
        real tm1 = ld(tm1_0, i0, n), tm2 = ld(tm2_0, i0, n);
        real e1 = tm1 - u1, e2 = tm2 - u2;
        real d1f = ACT(A_D1F), d2f = ACT(A_D2F);
        real t1_0 = sel(d1f > 0.0, tm1, u1);
        real t1_h = u1 + e1 * ACT(A_D1H), t1_f = u1 + e1 * d1f;
        real t2_0 = sel(d2f > 0.0, tm2, u2);
        real t2_h = u2 + e2 * ACT(A_D2H), t2_f = u2 + e2 * d2f;

        hull_t P0, Ph, Pf;
        hull_at(&P0, H0, hc, hp, i0, n);
        hull_at(&Ph, Hh, hc, hp, i0, n);
        hull_at(&Pf, Hf, hc, hp, i0, n);

        /* rk4_step */
        real a1, a2, am, b1, b2, bm, c1, c2, cm, d1, d2, dm;
        derivative(&k, backlash, linkage, q2, w1, w2, wm, qm - q1, t1_0, t2_0, &P0,
                   &a1, &a2, &am);
        real v1b = w1 + hh * a1, v2b = w2 + hh * a2, vmb = wm + hh * am;
        derivative(&k, backlash, linkage, q2 + hh * w2, v1b, v2b, vmb,
                   qm - q1 + hh * (wm - w1), t1_h, t2_h, &Ph, &b1, &b2, &bm);
        real v1c = w1 + hh * b1, v2c = w2 + hh * b2, vmc = wm + hh * bm;
        derivative(&k, backlash, linkage, q2 + hh * v2b, v1c, v2c, vmc,
                   qm - q1 + hh * (vmb - v1b), t1_h, t2_h, &Ph, &c1, &c2, &cm);
        real v1d = w1 + h * c1, v2d = w2 + h * c2, vmd = wm + h * cm;
        derivative(&k, backlash, linkage, q2 + h * v2c, v1d, v2d, vmd,
                   qm - q1 + h * (vmc - v1c), t1_f, t2_f, &Pf, &d1, &d2, &dm);
        real q1n = q1 + h6 * (w1 + 2.0 * (v1b + v1c) + v1d);
        real q2n = q2 + h6 * (w2 + 2.0 * (v2b + v2c) + v2d);
        real w1n = w1 + h6 * (a1 + 2.0 * (b1 + c1) + d1);
        real w2n = w2 + h6 * (a2 + 2.0 * (b2 + c2) + d2);
        real qmn = q1n, wmn = w1n; /* rigid drive: the motor side is the turret */
        if (backlash) {
            qmn = qm + h6 * (wm + 2.0 * (vmb + vmc) + vmd);
            wmn = wm + h6 * (am + 2.0 * (bm + cm) + dm);
        }

        /* end_stop */
        real el_max = ACT(A_EL_MAX), el_min = ACT(A_EL_MIN);
        mask hi = q2n > el_max;
        mask lo = q2n < el_min;
        mask outward = (hi & (w2n > 0.0)) | (lo & (w2n < 0.0));
        q2n = sel(hi, el_max, sel(lo, el_min, q2n));
        w2n = sel(outward, splat(0.0), w2n);
        mask stop = hi | lo;

        /* applied_torques at the new state */
        real tau1, tau2;
        if (backlash) {
            real dz = dead_zone(qmn - q1n, k.alpha);
            tau1 = k.ks * dz + k.cs * (wmn - w1n) * sel(dz != 0.0, splat(1.0), splat(0.0));
        } else {
            tau1 = k.k1 * t1_f;
        }
        if (linkage)
            tau2 = k.k2 * torque_arm(q2n, k.la, k.lb, k.phi0) * t2_f;
        else
            tau2 = k.k2 * t2_f;

        st(ROW(Y1, 0), i0, n, q1n);
        st(ROW(Y1, 1), i0, n, q2n);
        st(ROW(Y1, m), i0, n, w1n);
        st(ROW(Y1, m + 1), i0, n, w2n);
        if (backlash) {
            st(ROW(Y1, 2), i0, n, qmn);
            st(ROW(Y1, 5), i0, n, wmn);
        }
        st(ROW(out, 0), i0, n, t1_f);
        st(ROW(out, 1), i0, n, t2_f);
        st(ROW(out, 2), i0, n, tau1);
        st(ROW(out, 3), i0, n, tau2);
        st(ROW(out, 4), i0, n, quantise(q1n, ACT(A_LSB1)));
        st(ROW(out, 5), i0, n, quantise(q2n, ACT(A_LSB2)));
        st(ROW(out, 6), i0, n, w1n + Pf.psi_d);
        st(ROW(out, 7), i0, n, w2n + hull_ch(Hf, H_TH_D, hc, hp, i0, n));
        for (int j = 0; j < LANES && i0 + j < n; j++) {
            long i = i0 + j;
            flags[i] = (unsigned char)ON(sat1, j);
            flags[n + i] = (unsigned char)ON(sat2, j);
            flags[2 * n + i] = (unsigned char)ON(stop, j);
            sat_az[i] += ON(sat1, j);
            sat_el[i] += ON(sat2, j);
            if (ON(stop, j) && !stop0[i]) stop_hits[i] += 1;
        }
#undef ACT
#undef ROW
    }
}

/* HullMotionBatch.at between two samples a and b (m values each): (b − a)·f + a, as numpy
 * computes it there (no lanes: element by element, the same in any build) */
void hull_lerp(long m, const double *a, const double *b, double f, double *out)
{
    for (long i = 0; i < m; i++) out[i] = (b[i] - a[i]) * f + a[i];
}
