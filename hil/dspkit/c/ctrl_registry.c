/*
 * ctrl_registry.c - the controller hook the kit calls, and the table of reference
 * controllers. A new variant is one more file (its step and reset) plus one row here,
 * one DSPKIT_CTRL_* value and, if it keeps new state, one union member in dspkit_ctrl.h.
 * Names are hil.controllers.CONTROLLER_NAMES (a test checks each one here is there).
 */
#include <string.h>

#include "dspkit_ctrl.h"

typedef struct {
    const char *name;
    void (*reset)(dspkit_controller_t *c);
    dspkit_torque_t (*step)(dspkit_controller_t *c, const dspkit_meas_t *m, dspkit_real_t dt_s);
} dspkit_ctrl_ops_t;

static const dspkit_ctrl_ops_t CONTROLLERS[DSPKIT_N_CONTROLLERS] = {
    {"pid", dspkit_pid_reset, dspkit_pid_step},
    {"smc", dspkit_smc_reset, dspkit_smc_step},                     /* no network */
    {"smc_rbf_paper", dspkit_smc_rbf_paper_reset, dspkit_smc_rbf_paper_step},  /* the paper's */
    {"smc_rbf", dspkit_smc_rbf_reset, dspkit_smc_rbf_step},         /* the redesigned one */
};

dspkit_torque_t controller_step(dspkit_controller_t *ctx, const dspkit_meas_t *meas)
{
    /* every controller's rates are the gyro less the drift calibration's bias (the DSP
     * model's gyro_bias_rad_s; hil/controllers/base.py InertialEstimator) */
    dspkit_meas_t m = *meas;
    dspkit_real_t dt;
    m.omega_az_rad_s -= ctx->cfg.gyro_bias_rad_s[0];
    m.omega_el_rad_s -= ctx->cfg.gyro_bias_rad_s[1];
    dt = dspkit_estimator_update(&ctx->est, ctx->cfg.dt_s, &m);
    return CONTROLLERS[ctx->cfg.kind].step(ctx, &m, dt);
}

void controller_reset(dspkit_controller_t *ctx)
{
    memset(&ctx->est, 0, sizeof ctx->est);
    ctx->saturation_count = 0u;
    CONTROLLERS[ctx->cfg.kind].reset(ctx);
}

int dspkit_controller_kind(const char *name)
{
    int k;
    for (k = 0; k < (int)DSPKIT_N_CONTROLLERS; k++) {
        if (strcmp(name, CONTROLLERS[k].name) == 0) {
            return k;
        }
    }
    return -1;
}

const char *dspkit_controller_name(int kind)
{
    return (kind >= 0 && kind < (int)DSPKIT_N_CONTROLLERS) ? CONTROLLERS[kind].name : "?";
}
