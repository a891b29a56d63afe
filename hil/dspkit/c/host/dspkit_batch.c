/*
 * dspkit_batch.c - n controller contexts of the kit stepped in one call (see dspkit_host.h,
 * dspkit_batch_control). Host code: the batched engine (hil/engine/kit_law.py) runs N
 * closed loops at once, each with its own dspkit_controller_t, through the same
 * controller_step the DSP runs and hil sim --dsp-impl c calls one tick at a time.
 */
#include <math.h>

#include "dspkit_host.h"

void dspkit_batch_control(dspkit_controller_t *ctx, uint32_t n, uint32_t tick,
                          const dspkit_real_t *meas, dspkit_real_t *tau, uint8_t *failed)
{
    const dspkit_real_t *q_az = meas;
    const dspkit_real_t *q_el = meas + n;
    const dspkit_real_t *w_az = meas + 2u * n;
    const dspkit_real_t *w_el = meas + 3u * n;
    dspkit_real_t *tau_az = tau;
    dspkit_real_t *tau_el = tau + n;
    uint32_t i;
    for (i = 0; i < n; i++) {
        dspkit_meas_t m;
        dspkit_torque_t t;
        if (failed[i]) {    /* as the scalar loop: the law is not called again */
            tau_az[i] = DSPKIT_R(0.0);
            tau_el[i] = DSPKIT_R(0.0);
            continue;
        }
        m.tick = tick;
        m.q_az_rad = q_az[i];
        m.q_el_rad = q_el[i];
        m.omega_az_rad_s = w_az[i];
        m.omega_el_rad_s = w_el[i];
        t = controller_step(&ctx[i], &m);
        if (!(isfinite(t.tau_az_nm) && isfinite(t.tau_el_nm))) {
            failed[i] = 1u;  /* for good: the safe state (zero torque) to the end */
            t.tau_az_nm = DSPKIT_R(0.0);
            t.tau_el_nm = DSPKIT_R(0.0);
        }
        tau_az[i] = t.tau_az_nm;
        tau_el[i] = t.tau_el_nm;
    }
}
