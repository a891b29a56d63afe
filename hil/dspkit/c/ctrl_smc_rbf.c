/*
 * ctrl_smc_rbf.c - sliding-mode control with RBF compensation (Eq. 14), and plain SMC
 * (use_rbf = 0: W_hat stays 0), float32.
 *
 * Copies hil/controllers/smc_rbf.py (SmcRbfController.update, _adapt, rbf_layer, switch)
 * with its departures from the paper, each marked there and here:
 *   Eq. 15 with exp(-...) (the paper prints exp(+...)); Eq. 10 as W_dot = sigma s^T Gamma^-1
 *   (Gamma on the right); the second "gamma = 10" read as nu; centres c_j = j*[1,1,1,1];
 *   beta of Eq. 13 with the sign that reduces |s|; e from the inertial estimate, the rate
 *   feedback from the gyro, M(q) and the network input from the encoders; W_hat integrated
 *   by explicit Euler with the previous tick's sigma and s.
 */
#include <math.h>
#include <string.h>

#include "dspkit_ctrl.h"

void dspkit_smc_rbf_reset(dspkit_controller_t *c)
{
    memset(&c->st.smc, 0, sizeof c->st.smc);
}

/* switch(): sgn (Eq. 7), sat(s/phi) or tanh(s/phi). */
static float sw_fn(uint8_t kind, float s, float phi)
{
    float r;
    if (kind == DSPKIT_SW_SGN) {
        return (float)((s > 0.0f) - (s < 0.0f));
    }
    r = s / phi;
    if (kind == DSPKIT_SW_TANH) {
        return tanhf(r);
    }
    return r > 1.0f ? 1.0f : (r < -1.0f ? -1.0f : r);
}

/* _adapt: explicit Euler step of Eq. 10 (+ leakage) with the previous tick's sigma, s. */
static void adapt(const dspkit_smc_gains_t *g, dspkit_smc_state_t *st, float dt)
{
    float s1 = st->s_prev[0];
    float s2 = st->s_prev[1];
    float a1;
    float a2;
    uint8_t j;
    if (!st->has_prev || dt == 0.0f) {
        return;
    }
    a1 = dt * s1 * g->inv_Gamma[0];    /* sigma s^T Gamma^-1: Gamma on the right */
    a2 = dt * s2 * g->inv_Gamma[1];
    if (g->kappa != 0.0f) {
        /* sigma-mod: -kappa W; e-mod: -kappa ||s|| W. Python writes W = (1 - dt k) W + a sig;
         * float32 departure: the leak is added as its own small increment -(dt k) W, because
         * 1 - dt k rounded to float32 is a different leak (bench: dt k = 4.3e-5, rounded
         * 1 - f = 4.3035e-5, kappa 4.9e-4 too large: 1 N*m of el torque after 8 s). */
        float k = g->weight_bound == DSPKIT_WB_SIGMA ? g->kappa : g->kappa * hypotf(s1, s2);
        float leak = dt * k;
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
        float n1 = 0.0f;
        float n2 = 0.0f;
        float nrm;
        for (j = 0; j < g->n_nodes; j++) {
            n1 += st->w1[j] * st->w1[j];
            n2 += st->w2[j] * st->w2[j];
        }
        nrm = sqrtf(n1 + n2);
        if (nrm > g->w_norm_max) {
            float f = g->w_norm_max / nrm;
            for (j = 0; j < g->n_nodes; j++) {
                st->w1[j] *= f;
                st->w2[j] *= f;
            }
        }
    }
}

/* SmcRbfController.update (after the estimator, which controller_step has advanced). */
dspkit_torque_t dspkit_smc_rbf_step(dspkit_controller_t *c, const dspkit_meas_t *m, float dt_s)
{
    const dspkit_smc_gains_t *g = &c->cfg.gains.smc;
    const dspkit_nominal_t *mod = &c->cfg.model;
    dspkit_smc_state_t *st = &c->st.smc;
    dspkit_torque_t tau;
    float qd[2];
    float e1, e2, s1, s2, sw1, sw2, c2, m11, a1, a2;
    dspkit_reference_qd(&c->cfg.ref, m->tick, qd);
    e1 = qd[0] - c->est.theta_rad[0];          /* Eq. 2 on the inertial estimate */
    e2 = qd[1] - c->est.theta_rad[1];
    s1 = -m->omega_az_rad_s + g->Lambda[0] * e1;  /* Eq. 3, dqd = 0, rate = gyro */
    s2 = -m->omega_el_rad_s + g->Lambda[1] * e2;
    sw1 = sw_fn(g->switching, s1, g->phi[0]);
    sw2 = sw_fn(g->switching, s2, g->phi[1]);
    c2 = cosf(m->q_el_rad);
    m11 = mod->m11_a + mod->m11_b * c2 + mod->m11_c * c2 * c2;   /* M12 = M21 = 0 */
    a1 = g->nu[0] * sw1 + g->gamma[0] * s1;    /* Eq. 14: nu sw(s) + gamma s */
    a2 = g->nu[1] * sw2 + g->gamma[1] * s2;
    tau.tau_az_nm = m11 * a1;
    tau.tau_el_nm = mod->m22 * a2;
    if (g->robust[0] > 0.0f || g->robust[1] > 0.0f) {
        /* Eq. 13's beta with the sign that reduces |s| (printed -...) */
        tau.tau_az_nm += g->robust[0] * sw1;
        tau.tau_el_nm += g->robust[1] * sw2;
    }
    if (g->use_rbf) {
        const float x[4] = {e1, e2, m->q_az_rad, m->q_el_rad};
        float p1 = 0.0f;
        float p2 = 0.0f;
        uint8_t j;
        adapt(g, st, dt_s);
        for (j = 0; j < g->n_nodes; j++) {
            /* Eq. 15, sign fixed: sigma_j = exp(-||x - c_j 1||^2 / (2 b^2)) */
            float d2 = 0.0f;
            float sj;
            int i;
            for (i = 0; i < 4; i++) {
                float d = x[i] - g->centres[j];
                d2 += d * d;
            }
            sj = expf(g->rbf_k * d2);
            p1 += st->w1[j] * sj;                  /* P_hat = W_hat^T sigma(x), Eq. 9 */
            p2 += st->w2[j] * sj;
            st->sig_prev[j] = sj;
        }
        tau.tau_az_nm += p1;
        tau.tau_el_nm += p2;
        st->s_prev[0] = s1;
        st->s_prev[1] = s2;
        st->has_prev = 1u;
    }
    if (dspkit_clip_pair(&tau.tau_az_nm, &tau.tau_el_nm, g->tau_max_nm)) {
        c->saturation_count++;
    }
    return tau;
}
