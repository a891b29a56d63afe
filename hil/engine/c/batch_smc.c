/* The sliding-mode law of N runs in C: the compiled copy of the batched twins'
 * BatchSlidingMode._compute after the estimator (hil/campaign/sweep/batched_smc.py: Eq. 2,
 * Eq. 3, the switching function, the nominal M(q), Eq. 14's u and β), of the redesigned
 * network's compensation (batched_smc_rbf.py: the relative-rate filter,
 * BatchAxisNetwork.learn / output / hold) and of the paper's (batched_smc_rbf_paper.py:
 * BatchPaperSmcRbf._adapt, batch_rbf_layer, Eq. 9), for smc, smc_rbf and smc_rbf_paper.
 *
 * The same operations in the same order as those numpy copies (and so as the scalar
 * controllers, hil/controllers/smc.py and smc_rbf.py); built with plant/batch/c/lanes.h,
 * one run per lane, so a run's numbers do not depend on its batch. Held equal to the scalar
 * controllers within 1e-9 by tests/campaign/test_batched_controllers.py (kernel "c").
 * Anything changed in those laws must be changed here.
 */
#include <math.h>
#include <stddef.h>

#include "lanes.h"

/* the law's numbers, one set per batch (hil/campaign/sweep/batched_native.py fills them) */
enum {
    G_L1, G_L2, G_G1, G_G2, G_N1, G_N2, G_P1, G_P2, G_R1, G_R2, /* Λ, γ, ν, φ, β */
    G_M11_0, G_B, G_C, G_ROTOR_AZ, G_M22,                       /* the DSP's M(q) */
    G_TV, G_V0, G_TLIM1, G_TLIM2,                               /* rate filter, limits */
    G_KEXP1, G_GAIN1, G_PMAX1, G_KEXP2, G_GAIN2, G_PMAX2,       /* the two networks */
    N_GAINS
};
enum { SW_SGN, SW_SAT, SW_TANH };

/* one axis' network state (BatchAxisNetwork's arrays, updated in place) */
typedef struct {
    long nodes;            /* Gaussian nodes (row 0 of w and sig is the bias node) */
    const double *centres; /* nodes */
    double *w, *sig;       /* (nodes + 1) × n */
    double *p_raw, *s, *norm2;
    unsigned char *frozen;
    long long *updates, *frozen_ticks;
} net_t;

/* the paper's network (BatchPaperSmcRbf's arrays, updated in place) */
typedef struct {
    long nodes;
    const double *ca, *cb; /* per node: (−2k)·c_j and (4k)·c_j², k = −1/(2b²) */
    double k;              /* −1/(2b²) */
    double ig1, ig2;       /* 1/Γ */
    double kappa;          /* leakage gain (0: none) */
    int e_mod;             /* leakage κ‖s‖ (e-mod) instead of κ (σ-mod) */
    double wmax;           /* ‖Ŵ‖ bound (inf: none) */
    int have_prev;         /* σ, s of a previous tick exist */
    double *w1, *w2, *sig; /* nodes × n: Ŵ's two columns, σ of the last tick */
    double *s1p, *s2p;     /* s of the last tick */
} paper_t;

/* the per-tick inputs that are one float for the batch */
typedef struct {
    double dt, qd1, qd2, dqd1, dqd2;
    int first; /* no previous encoder reading yet (the rate filter starts at 0) */
} tick_t;

int batch_smc_lanes(void) { return LANES; }

static inline real sw(int kind, real s, double phi)
{
    if (kind == SW_SGN) return sel(s > 0.0, splat(1.0), sel(s < 0.0, splat(-1.0), s));
    if (kind == SW_SAT) {
        real x = s / phi; /* np.minimum(np.maximum(x, -1), 1): NaN stays NaN */
        return sel(x < -1.0, splat(-1.0), sel(x > 1.0, splat(1.0), x));
    }
    return r_tanh(s / phi);
}

/* np.clip(x, -lim, lim): NaN stays NaN */
static inline real clip(real x, double lim)
{
    return sel(x < -lim, splat(-lim), sel(x > lim, splat(lim), x));
}

static inline mask ld_mask(const unsigned char *row, long i0, long n)
{
    mask m = {0};
#if LANES == 1
    (void)n;
    m = row[i0] != 0;
#else
    for (int j = 0; j < LANES; j++) m[j] = row[i0 + j < n ? i0 + j : n - 1] ? -1 : 0;
#endif
    return m;
}

/* BatchAxisNetwork.learn, .output and .hold for lanes i0..: returns P̂ (projected) */
static inline real network(net_t *net, const double *G, int axis, double dt, real x, real s,
                           real u, long i0, long n)
{
    const double gain = G[axis ? G_GAIN2 : G_GAIN1];
    const double kexp = G[axis ? G_KEXP2 : G_KEXP1];
    const double pmax = G[axis ? G_PMAX2 : G_PMAX1];
    const double tlim = G[axis ? G_TLIM2 : G_TLIM1];
    const long rows = net->nodes + 1;
    /* learn: with the previous tick's σ and s, in the runs not frozen then */
    if (dt > 0.0) {
        mask frozen = ld_mask(net->frozen, i0, n);
        real a = dt * gain * ld(net->s, i0, n) / ld(net->norm2, i0, n);
        for (long j = 0; j < rows; j++) {
            double *wr = net->w + j * n;
            real w = ld(wr, i0, n);
            real learnt = clip(w + a * ld(net->sig + j * n, i0, n), pmax);
            st(wr, i0, n, sel(frozen, w, learnt));
        }
        for (int j = 0; j < LANES && i0 + j < n; j++) net->updates[i0 + j] += !ON(frozen, j);
    }
    /* output: σ(x), P̂ = w0 + Σ w_j σ_j and 1 + Σ σ_j², row after row */
    real p = ld(net->w, i0, n); /* w0 · 1 */
    real norm2 = splat(1.0);
    for (long j = 1; j < rows; j++) {
        real d = x - net->centres[j - 1];
        real sg = r_exp(d * d * kexp);
        st(net->sig + j * n, i0, n, sg);
        p = p + ld(net->w + j * n, i0, n) * sg;
        norm2 = norm2 + sg * sg;
    }
    st(net->p_raw, i0, n, p);
    st(net->norm2, i0, n, norm2);
    real out = clip(p, pmax);
    /* hold: anti-windup (the limit will clip u + P̂) and the output projection */
    real t = u + out;
    mask frozen = (t > tlim) | (t < -tlim) | ((p >= pmax) & (s > 0.0)) |
                  ((p <= -pmax) & (s < 0.0));
    st(net->s, i0, n, s);
    for (int j = 0; j < LANES && i0 + j < n; j++) {
        net->frozen[i0 + j] = (unsigned char)ON(frozen, j);
        net->frozen_ticks[i0 + j] += ON(frozen, j);
    }
    return out;
}

/* the paper's hypot(s1, s2) (e-mod), lane by lane on libm's */
static inline real hypot_lanes(real a, real b)
{
#if LANES == 1
    return hypot(a, b);
#else
    real v;
    for (int j = 0; j < LANES; j++) v[j] = hypot(a[j], b[j]);
    return v;
#endif
}

/* BatchPaperSmcRbf._adapt, then σ(x) and P̂ = Ŵᵀσ (Eq. 9), for lanes i0.. */
static inline void paper_network(paper_t *pn, double dt, real e1, real e2, real q1, real q2,
                                 real s1, real s2, long i0, long n, real *p1, real *p2)
{
    const long nodes = pn->nodes;
    if (pn->have_prev && dt != 0.0) { /* Euler step of Eq. 10 (+ leakage), last tick's σ, s */
        real s1p = ld(pn->s1p, i0, n), s2p = ld(pn->s2p, i0, n);
        real a1 = dt * s1p * pn->ig1;
        real a2 = dt * s2p * pn->ig2;
        real f = splat(1.0);
        if (pn->kappa != 0.0)
            f = pn->e_mod ? 1.0 - dt * (pn->kappa * hypot_lanes(s1p, s2p))
                          : splat(1.0 - dt * pn->kappa);
        real sum1 = splat(0.0), sum2 = splat(0.0);
        for (long j = 0; j < nodes; j++) {
            real sg = ld(pn->sig + j * n, i0, n);
            real w1 = ld(pn->w1 + j * n, i0, n), w2 = ld(pn->w2 + j * n, i0, n);
            if (pn->kappa != 0.0) {
                w1 = w1 * f;
                w2 = w2 * f;
            }
            w1 = w1 + sg * a1;
            w2 = w2 + sg * a2;
            st(pn->w1 + j * n, i0, n, w1);
            st(pn->w2 + j * n, i0, n, w2);
            sum1 = sum1 + w1 * w1;
            sum2 = sum2 + w2 * w2;
        }
        if (pn->wmax < INFINITY) { /* ‖Ŵ‖ clipped to wmax */
            real nrm = r_sqrt(sum1 + sum2);
            mask over = nrm > pn->wmax;
            real g = sel(over, pn->wmax / sel(over, nrm, splat(1.0)), splat(1.0));
            for (long j = 0; j < nodes; j++) {
                real w1 = ld(pn->w1 + j * n, i0, n), w2 = ld(pn->w2 + j * n, i0, n);
                st(pn->w1 + j * n, i0, n, sel(over, w1 * g, w1));
                st(pn->w2 + j * n, i0, n, sel(over, w2 * g, w2));
            }
        }
    }
    /* batch_rbf_layer: k·‖x − c·1‖² expanded, then exp; P̂ row after row */
    real sx = e1 + e2;
    real sxx = e1 * e1;
    sxx = sxx + e2 * e2;
    sx = sx + q1;
    sxx = sxx + q1 * q1;
    sx = sx + q2;
    sxx = sxx + q2 * q2;
    sxx = sxx * pn->k;
    real o1 = splat(0.0), o2 = splat(0.0);
    for (long j = 0; j < nodes; j++) {
        real sg = r_exp(pn->ca[j] * sx + sxx + pn->cb[j]);
        st(pn->sig + j * n, i0, n, sg);
        real t1 = ld(pn->w1 + j * n, i0, n) * sg, t2 = ld(pn->w2 + j * n, i0, n) * sg;
        o1 = j ? o1 + t1 : t1;
        o2 = j ? o2 + t2 : t2;
    }
    st(pn->s1p, i0, n, s1);
    st(pn->s2p, i0, n, s2);
    *p1 = o1;
    *p2 = o2;
}

/*
 * One tick of the law for n runs, after InertialEstimator.update.
 *   G     N_GAINS numbers; kind  SW_*; robust  β ≠ 0; use_net  0 plain SMC, 1 smc_rbf,
 *         2 smc_rbf_paper
 *   tk    dt and the reference sample of this tick
 *   q1, q2        encoder angles; th1, th2, om1, om2  the estimator's θ̂ and ω (n each)
 *   v1, v2        the relative-rate filter's state (in: last tick's, out: this tick's)
 *   qp1, qp2      the last encoder angles (out: these)
 *   nets          the two networks (smc_rbf only); paper  the paper's (smc_rbf_paper only)
 * Writes s1, s2 (Eq. 3), p1, p2 (P̂, 0 without the network) and tau1, tau2 (the torque
 * demands before BatchController.update's limit), n each.
 */
void batch_smc_tick(long n, const double *G, int kind, int robust, int use_net,
                    const tick_t *tk, const double *q1, const double *q2, const double *th1,
                    const double *th2, const double *om1, const double *om2, double *v1,
                    double *v2, double *qp1, double *qp2, net_t *nets, paper_t *paper,
                    double *s1o,
                    double *s2o, double *p1o, double *p2o, double *tau1o, double *tau2o)
{
    const double tv = G[G_TV];
    const double den = tv + tk->dt;
    for (long i0 = 0; i0 < n; i0 += LANES) {
        real e1 = tk->qd1 - ld(th1, i0, n); /* Eq. 2 on the inertial estimate */
        real e2 = tk->qd2 - ld(th2, i0, n);
        real s1 = (tk->dqd1 - ld(om1, i0, n)) + G[G_L1] * e1; /* Eq. 3 */
        real s2 = (tk->dqd2 - ld(om2, i0, n)) + G[G_L2] * e2;
        real sw1 = sw(kind, s1, G[G_P1]);
        real sw2 = sw(kind, s2, G[G_P2]);
        real a2q = ld(q2, i0, n);
        real c2 = r_cos(a2q);
        real m11 = G[G_M11_0] + G[G_B] * c2 + G[G_C] * c2 * c2; /* DspModel.mass_floats */
        m11 = m11 + G[G_ROTOR_AZ];
        real a1 = G[G_N1] * sw1 + G[G_G1] * s1; /* Eq. 14 */
        real a2 = G[G_N2] * sw2 + G[G_G2] * s2;
        real tau1 = m11 * a1;
        real tau2 = G[G_M22] * a2;
        if (robust) {
            tau1 = tau1 + G[G_R1] * sw1;
            tau2 = tau2 + G[G_R2] * sw2;
        }
        real p1 = splat(0.0), p2 = splat(0.0);
        if (use_net == 2) {
            paper_network(paper, tk->dt, e1, e2, ld(q1, i0, n), a2q, s1, s2, i0, n, &p1, &p2);
            tau1 = tau1 + p1;
            tau2 = tau2 + p2;
        } else if (use_net == 1) {
            real aq1 = ld(q1, i0, n);
            real r1 = splat(0.0), r2 = splat(0.0);
            if (!tk->first) { /* the relative-rate filter */
                r1 = (tv * ld(v1, i0, n) + (aq1 - ld(qp1, i0, n))) / den;
                r2 = (tv * ld(v2, i0, n) + (a2q - ld(qp2, i0, n))) / den;
            }
            st(v1, i0, n, r1);
            st(v2, i0, n, r2);
            st(qp1, i0, n, aq1);
            st(qp2, i0, n, a2q);
            real x1 = r1 / (r_fabs(r1) + G[G_V0]); /* scaled_rate */
            real x2 = r2 / (r_fabs(r2) + G[G_V0]);
            p1 = network(&nets[0], G, 0, tk->dt, x1, s1, tau1, i0, n);
            p2 = network(&nets[1], G, 1, tk->dt, x2, s2, tau2, i0, n);
            tau1 = tau1 + p1;
            tau2 = tau2 + p2;
        }
        st(s1o, i0, n, s1);
        st(s2o, i0, n, s2);
        st(p1o, i0, n, p1);
        st(p2o, i0, n, p2);
        st(tau1o, i0, n, tau1);
        st(tau2o, i0, n, tau2);
    }
}
