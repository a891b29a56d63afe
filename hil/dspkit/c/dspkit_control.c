/*
 * dspkit_control.c - the control step: the pending measurement pair through the
 * controller hook and back onto the wire (DspSide._answer). Also dspkit_init.
 */
#include <string.h>

#include "dspkit.h"

void dspkit_init(dspkit_ctx_t *ctx, const dspkit_config_t *cfg)
{
    memset(ctx, 0, sizeof *ctx);
    ctx->node.cfg = cfg->node;
    if (ctx->node.cfg.status_every_ticks == 0u) {
        ctx->node.cfg.status_every_ticks = 1u;
    }
    ctx->node.state = DSPKIT_STATE_IDLE;
    ctx->ctrl.cfg = cfg->ctrl;
    controller_reset(&ctx->ctrl);
}

int dspkit_control_step(dspkit_ctx_t *ctx, dspkit_frame_t tx[2])
{
    dspkit_node_t *n = &ctx->node;
    dspkit_meas_t meas;
    dspkit_torque_t tau;
    int16_t az;
    int16_t el;
    uint8_t clipped;
    if (!n->pending_ready) {
        return 0;
    }
    n->pending_ready = 0u;
    if (n->state == DSPKIT_STATE_FAULT) {
        return 0;       /* quiet after a fault: the plant's watchdog takes over */
    }
    if (n->reset_pending) {     /* the re-enable handshake resets the controller first */
        n->reset_pending = 0u;
        controller_reset(&ctx->ctrl);
    }
    meas = dspkit_meas_from_raw(&n->pending);
    tau = controller_step(&ctx->ctrl, &meas);
    if (dspkit_torque_to_raw(tau, &az, &el, &clipped) != 0) {
        return dspkit_node_fault(n, DSPKIT_FAULT_CONTROLLER_DEAD, &tx[0]);
    }
    return dspkit_node_command(n, az, el, clipped, tx);
}
