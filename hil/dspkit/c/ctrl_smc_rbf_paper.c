/*
 * ctrl_smc_rbf_paper.c - the paper's RBF compensation (Eqs. 9, 10, 14, 15, smc_rbf_paper),
 * dspkit_real_t, on the sliding-mode part of ctrl_smc.c.
 *
 * Copies hil/controllers/smc_rbf_paper.py (PaperSmcRbfController._compensate, _adapt,
 * rbf_layer) with its departures from the paper, each marked there and here: Eq. 15 with
 * exp(-...) (the paper prints exp(+...)); Eq. 10 as W_dot = sigma s^T Gamma^-1 (Gamma on
 * the right); centres c_j = j*[1,1,1,1]; the network input [e1, e2, q1, q2] from the
 * inertial estimate and the encoders; W_hat integrated by explicit Euler with the previous
 * tick's sigma and s.
 */
#include <math.h>
#include <string.h>

#include "dspkit_ctrl.h"

/* The law's state, c->st.smc_rbf_paper. `hil dsp-kit` lifts this block into generated/dspkit_laws.h
 * (hil/dspkit/laws_c.py), where dspkit_controller_t's state union holds it; this file sees
 * that copy through dspkit_ctrl.h, so the block is compiled once, from there. */
#ifndef DSPKIT_LAWS_H
typedef struct {
    dspkit_real_t w1[DSPKIT_RBF_MAX_NODES]; /* column 1 of W_hat (az output) */
    dspkit_real_t w2[DSPKIT_RBF_MAX_NODES]; /* column 2 (el output) */
    dspkit_real_t sig_prev[DSPKIT_RBF_MAX_NODES];
    dspkit_real_t s_prev[2];
    uint8_t has_prev;
} dspkit_smc_rbf_paper_state_t;
#endif /* DSPKIT_LAWS_H */

void dspkit_smc_rbf_paper_reset(dspkit_controller_t *c)
{
    memset(&c->st.smc_rbf_paper, 0, sizeof c->st.smc_rbf_paper);
}

/* _adapt: explicit Euler step of Eq. 10 (+ leakage) with the previous tick's sigma, s. */
static void adapt(const dspkit_smc_rbf_paper_gains_t *g, dspkit_smc_rbf_paper_state_t *st,
                  dspkit_real_t dt)
{
    dspkit_real_t s1 = st->s_prev[0];
    dspkit_real_t s2 = st->s_prev[1];
    dspkit_real_t a1;
    dspkit_real_t a2;
    uint8_t j;
    if (!st->has_prev || dt == DSPKIT_R(0.0)) {
        return;
    }
    a1 = dt * s1 * g->inv_Gamma[0];    /* sigma s^T Gamma^-1: Gamma on the right */
    a2 = dt * s2 * g->inv_Gamma[1];
    if (g->kappa != DSPKIT_R(0.0)) {
        /* sigma-mod: -kappa W; e-mod: -kappa ||s|| W. Python writes W = (1 - dt k) W + a sig;
         * float32 departure: the leak is added as its own small increment -(dt k) W, because
         * 1 - dt k rounded to float32 is a different leak (bench: dt k = 4.3e-5, rounded
         * 1 - f = 4.3035e-5, kappa 4.9e-4 too large: 1 N*m of el torque after 8 s). */
        dspkit_real_t k = g->weight_bound == DSPKIT_WB_SIGMA ? g->kappa
                                                             : g->kappa * DSPKIT_HYPOT(s1, s2);
        dspkit_real_t leak = dt * k;
        for (j = 0; j < g->n_nodes; j++) {
            st->w1[j] += a1 * st->sig_prev[j] - leak * st->w1[j];
            st->w2[j] += a2 * st->sig_prev[j] - leak * st->w2[j];
        }
    } else {
        for (j = 0; j < g->n_nodes; j++) {
            st->w1[j] += a1 * st->sig_prev[j];
            st->w2[j] += a2 * st->sig_prev[j];
        }
    }
    if (g->w_norm_max < INFINITY) {
        dspkit_real_t n1 = DSPKIT_R(0.0);
        dspkit_real_t n2 = DSPKIT_R(0.0);
        dspkit_real_t nrm;
        for (j = 0; j < g->n_nodes; j++) {
            n1 += st->w1[j] * st->w1[j];
            n2 += st->w2[j] * st->w2[j];
        }
        nrm = DSPKIT_SQRT(n1 + n2);
        if (nrm > g->w_norm_max) {
            dspkit_real_t f = g->w_norm_max / nrm;
            for (j = 0; j < g->n_nodes; j++) {
                st->w1[j] *= f;
                st->w2[j] *= f;
            }
        }
    }
}

/* PaperSmcRbfController._compute: the sliding-mode part plus _compensate. */
dspkit_torque_t dspkit_smc_rbf_paper_step(dspkit_controller_t *c, const dspkit_meas_t *m,
                                          dspkit_real_t dt_s)
{
    const dspkit_smc_rbf_paper_gains_t *g = &c->cfg.gains.smc_rbf_paper;
    dspkit_smc_rbf_paper_state_t *st = &c->st.smc_rbf_paper;
    dspkit_smc_part_t part;
    dspkit_real_t x[4];
    dspkit_real_t p1 = DSPKIT_R(0.0);
    dspkit_real_t p2 = DSPKIT_R(0.0);
    uint8_t j;
    dspkit_smc_part(c, &g->smc, m, &part);
    x[0] = part.e_rad[0];
    x[1] = part.e_rad[1];
    x[2] = m->q_az_rad;
    x[3] = m->q_el_rad;
    adapt(g, st, dt_s);
    for (j = 0; j < g->n_nodes; j++) {
        /* Eq. 15, sign fixed: sigma_j = exp(-||x - c_j 1||^2 / (2 b^2)) */
        dspkit_real_t d2 = DSPKIT_R(0.0);
        dspkit_real_t sj;
        int i;
        for (i = 0; i < 4; i++) {
            dspkit_real_t d = x[i] - g->centres[j];
            d2 += d * d;
        }
        sj = DSPKIT_EXP(g->rbf_k * d2);
        p1 += st->w1[j] * sj;                  /* P_hat = W_hat^T sigma(x), Eq. 9 */
        p2 += st->w2[j] * sj;
        st->sig_prev[j] = sj;
    }
    st->s_prev[0] = part.s_rad_s[0];
    st->s_prev[1] = part.s_rad_s[1];
    st->has_prev = 1u;
    return dspkit_smc_finish(c, &g->smc, &part, p1, p2);
}
