/*
 * dspkit_sim.c - hil sim's closed loop, K ticks per call (see dspkit_host.h,
 * dspkit_sim_block). Host code, the double build only (hil/dspkit/sim_block.py).
 *
 * Copies hil.loop.closed_loop.ClosedLoop.tick without the wire rounding: measure (the
 * plant kernel's noise-free measurement of the state plus the gyro noise Python drew),
 * the controller (controller_step, the kit's law), the signals row of
 * hil.record.rows.signal_row, then one plant step through plant/batch/c/batch_plant.c's
 * one-lane build (bit-identical to plant.Plant.step), called through a pointer so the two
 * libraries stay separate builds. tests/dspkit/test_dspkit_sim_block.py holds the rows
 * equal to the tick-by-tick loop with the same C law.
 */
#include <math.h>
#include <string.h>

#include "dspkit_host.h"

/* the reference of tick k as hil's reference.sample gives it (hi + lo: lo is 0 here) */
static void ref_at(const dspkit_reference_t *r, uint32_t k, double out[2])
{
    int after = k >= r->step_tick;
    const dspkit_real_t *hi = after ? r->qd_after_rad : r->qd_before_rad;
    const dspkit_real_t *lo = after ? r->qd_after_lo_rad : r->qd_before_lo_rad;
    out[0] = (double)hi[0] + (double)lo[0];
    out[1] = (double)hi[1] + (double)lo[1];
}

long dspkit_sim_block(dspkit_host_t *h, const dspkit_sim_plant_t *p, uint32_t k0, long n_ticks,
                      double *S, double *S_next, unsigned char *F, unsigned char *F_next,
                      const double *H, const double *noise, long long counters[3],
                      double *rows)
{
    const long r = p->rows;
    long j;
    for (j = 0; j < n_ticks; j++) {
        uint32_t k = k0 + (uint32_t)j;
        const double *H0 = H + 14 * j;          /* the hull at t_k (the last step's Hf) */
        const double *Hh = H0 + 7;              /* at t_k + h/2 */
        const double *Hf = H0 + 14;             /* at t_k + h */
        double *row = rows + (long)DSPKIT_SIM_COLUMNS * j;
        double ref[2];
        double cmd[2];
        double *tmp;
        unsigned char *ftmp;
        dspkit_meas_t m;
        dspkit_torque_t t;
        m.tick = k;
        m.q_az_rad = S[r + 4];
        m.q_el_rad = S[r + 5];
        m.omega_az_rad_s = S[r + 6] + noise[2 * j];
        m.omega_el_rad_s = S[r + 7] + noise[2 * j + 1];
        t = controller_step(&h->kit.ctrl, &m);
        cmd[0] = t.tau_az_nm;
        cmd[1] = t.tau_el_nm;
        ref_at(&h->kit.ctrl.cfg.ref, k, ref);
        row[0] = (double)k * p->h;              /* signal_row, COLUMNS order */
        row[1] = (double)k;
        row[2] = ref[0];
        row[3] = ref[1];
        row[4] = S[0];
        row[5] = S[1];
        row[6] = S[0] + H0[0];
        row[7] = S[1] + H0[3];
        row[8] = ref[0] - row[6];
        row[9] = ref[1] - row[7];
        row[10] = m.q_az_rad;
        row[11] = m.q_el_rad;
        row[12] = m.omega_az_rad_s;
        row[13] = m.omega_el_rad_s;
        row[14] = cmd[0];
        row[15] = cmd[1];
        row[16] = S[r + 2];
        row[17] = S[r + 3];
        row[18] = 0.0;                          /* cmd_age_ticks */
        row[19] = 0.0;                          /* safe_state */
        row[20] = 0.0;                          /* tick_late_us */
        row[21] = NAN;                          /* rtt_us */
        row[22] = H0[0];
        row[23] = H0[3];
        p->step(1, p->backlash, p->linkage, p->h, p->K, p->A, S, S + r, S + r + 1, cmd, H0,
                Hh, Hf, 1, 0, F + 2, S_next, S_next + r, F_next, &counters[0], &counters[1],
                &counters[2]);
        tmp = S;
        S = S_next;
        S_next = tmp;
        ftmp = F;
        F = F_next;
        F_next = ftmp;
    }
    return n_ticks;
}
