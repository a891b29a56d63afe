/*
 * ctrl_smc_rbf.c - SMC with the redesigned RBF network (smc_rbf, the project's default),
 * dspkit_real_t, on the sliding-mode part of ctrl_smc.c.
 *
 * Copies hil/controllers/smc_rbf.py (SmcRbfController._rates, _compensate; AxisNetwork
 * learn, output, hold; scaled_rate) with its departures from the paper, each marked there
 * and here: per axis one network on the relative joint rate estimated from the encoder
 * (not [e1, e2, q1, q2]), with a bias node; the input scaled to x = v/(|v| + v0); Eq. 10
 * as a normalised gradient (dP/dt = gain s); no update in a tick whose torque is clipped
 * (anti-windup); |w_j| <= P_max and |P_hat| <= P_max (projection). Per axis i and tick k:
 *
 *   v_k   = (T_v v_{k-1} + q_k - q_{k-1}) / (T_v + dt)          v_0 = 0
 *   x_k   = v_k / (|v_k| + v0)
 *   sig_0 = 1, sig_j = exp(k_exp (x_k - c_j)^2), S_k = sum sig_j^2
 *   P_raw = sum w_j sig_j,  P_hat = clip(P_raw, +-P_max)           Eq. 9, projected
 *   w_j  <- clip(w_j + dt_{k+1} gain s_k sig_j,k / S_k, +-P_max)   at tick k+1, unless frozen
 */
#include <math.h>
#include <string.h>

#include "dspkit_ctrl.h"

/* The law's state, c->st.smc_rbf. `hil dsp-kit` lifts this block into generated/dspkit_laws.h
 * (hil/dspkit/laws_c.py), where dspkit_controller_t's state union holds it; this file sees
 * that copy through dspkit_ctrl.h, so the block is compiled once, from there. */
#ifndef DSPKIT_LAWS_H
/* smc_rbf.py AxisNetwork: one axis' network (node 0 the bias) and its rate estimate. */
typedef struct {
    dspkit_real_t w[DSPKIT_RBF_MAX_NODES + 1u]; /* weights, N*m */
    dspkit_real_t sig[DSPKIT_RBF_MAX_NODES + 1u]; /* sigma of the last tick, sig[0] = 1 */
    dspkit_real_t p_raw_nm;     /* sum w sig of the last tick, before the projection */
    dspkit_real_t s;            /* s of the last tick, rad/s */
    dspkit_real_t norm2;        /* S = sum sig^2 of the last tick */
    dspkit_real_t v_hat_rad_s;  /* the relative-rate estimate */
    dspkit_real_t q_prev_rad;   /* the encoder angle of the last tick */
    uint8_t frozen;             /* the next update is skipped */
} dspkit_rbf_axis_t;

typedef struct {
    dspkit_rbf_axis_t axis[2];
    uint8_t has_q_prev;
} dspkit_smc_rbf_state_t;

#endif /* DSPKIT_LAWS_H */

static dspkit_real_t clip(dspkit_real_t v, dspkit_real_t lim)
{
    return v > lim ? lim : (v < -lim ? -lim : v);
}

void dspkit_smc_rbf_reset(dspkit_controller_t *c)
{
    int i;
    memset(&c->st.smc_rbf, 0, sizeof c->st.smc_rbf);
    for (i = 0; i < 2; i++) {   /* AxisNetwork.reset */
        c->st.smc_rbf.axis[i].sig[0] = DSPKIT_R(1.0);
        c->st.smc_rbf.axis[i].norm2 = DSPKIT_R(1.0);
        c->st.smc_rbf.axis[i].frozen = 1u;  /* nothing to learn from before the first tick */
    }
}

/* AxisNetwork.learn: the update with the previous tick's sigma, s (unless frozen). */
static void learn(dspkit_rbf_axis_t *ax, uint8_t n, dspkit_real_t gain, dspkit_real_t lim,
                  dspkit_real_t dt)
{
    dspkit_real_t a;
    uint8_t j;
    if (ax->frozen || dt <= DSPKIT_R(0.0)) {
        return;
    }
    a = dt * gain * ax->s / ax->norm2;     /* normalised gradient: dP/dt = gain s */
    for (j = 0; j <= n; j++) {
        ax->w[j] = clip(ax->w[j] + a * ax->sig[j], lim);    /* projection onto the box */
    }
}

/* AxisNetwork.output: sigma(x) and the projected output P_hat; remembers sigma. */
static dspkit_real_t output(dspkit_rbf_axis_t *ax, const dspkit_smc_rbf_gains_t *g, dspkit_real_t x,
                    dspkit_real_t lim)
{
    dspkit_real_t p = ax->w[0]; /* the bias node, sig[0] = 1 */
    dspkit_real_t n2 = DSPKIT_R(1.0);
    const int n = (int)g->n_centres;
    int j;
    DSPKIT_SIMD_LOOP
    for (j = 1; j <= n; j++) {  /* the nodes' exps (vectorised in the host build) */
        dspkit_real_t d = x - g->centres[j - 1];
        ax->sig[j] = DSPKIT_EXP(g->k_exp * d * d);
    }
    for (j = 1; j <= n; j++) {  /* the sums in node order, as Python adds them */
        dspkit_real_t sj = ax->sig[j];
        p += ax->w[j] * sj;
        n2 += sj * sj;
    }
    ax->norm2 = n2;
    ax->p_raw_nm = p;
    return clip(p, lim);
}

/* AxisNetwork.hold: whether the next update runs (anti-windup, output projection). */
static void hold(dspkit_rbf_axis_t *ax, dspkit_real_t s, int torque_clipped, dspkit_real_t lim)
{
    dspkit_real_t p = ax->p_raw_nm;
    ax->s = s;
    ax->frozen = (uint8_t)(torque_clipped || (p >= lim && s > DSPKIT_R(0.0))
                           || (p <= -lim && s < DSPKIT_R(0.0)));
}

/* SmcRbfController._compute: the sliding-mode part plus _compensate. */
dspkit_torque_t dspkit_smc_rbf_step(dspkit_controller_t *c, const dspkit_meas_t *m,
                                    dspkit_real_t dt_s)
{
    const dspkit_smc_rbf_gains_t *g = &c->cfg.gains.smc_rbf;
    dspkit_smc_rbf_state_t *st = &c->st.smc_rbf;
    dspkit_smc_part_t part;
    const dspkit_real_t q[2] = {m->q_az_rad, m->q_el_rad};
    dspkit_real_t p[2];
    int i;
    dspkit_smc_part(c, &g->smc, m, &part);
    for (i = 0; i < 2; i++) {
        dspkit_rbf_axis_t *ax = &st->axis[i];
        dspkit_real_t lim = g->p_max_nm[i];
        dspkit_real_t tau_lim = g->smc.tau_max_nm[i];
        dspkit_real_t v;
        dspkit_real_t t;
        if (st->has_q_prev) {   /* _rates: first-order filter of the encoder difference */
            dspkit_real_t tv = g->rate_filter_s;
            ax->v_hat_rad_s = (tv * ax->v_hat_rad_s + (q[i] - ax->q_prev_rad)) / (tv + dt_s);
        }
        ax->q_prev_rad = q[i];
        v = ax->v_hat_rad_s;
        learn(ax, g->n_centres, g->gain[i], lim, dt_s);
        p[i] = output(ax, g, v / (DSPKIT_FABS(v) + g->rate_scale_rad_s), lim);   /* scaled_rate */
        t = part.u_nm[i] + p[i];
        hold(ax, part.s_rad_s[i], t > tau_lim || t < -tau_lim, lim);  /* anti-windup */
    }
    st->has_q_prev = 1u;
    return dspkit_smc_finish(c, &g->smc, &part, p[0], p[1]);
}
