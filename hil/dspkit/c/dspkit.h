/*
 * dspkit.h - the DSP's side of the stabilizer CAN wire, portable C99.
 *
 * Hand-written once; implements protocol/README.md "How the bench DSP must answer" exactly
 * as the Python software DSP does (hil/loop/dsp_side.py DspSide, protocol.Receiver):
 *   - receive: frame type, known ID, DLC, E2E Profile 2 CRC, DBC ranges, alive counter
 *     (repeat / jump, AUTOSAR resync), tick unwrapping, and the same rejection reasons;
 *   - for each tick whose PLANT_Angles and PLANT_Rates both arrived valid: one
 *     DSP_TorqueCmd echoing the tick, counter +1 per command;
 *   - DSP_Status every status_every_ticks (plant time) and every status_period_ms of wall
 *     time from dspkit_heartbeat(); IDLE, RUNNING, FAULT (then quiet: no more commands);
 *   - the re-enable handshake after the plant's SAFE_STOP: controller reset, one
 *     REENABLE_REQUEST, then ENABLE (only when reenable_after_ticks is not DSPKIT_NEVER).
 *
 * No malloc, no globals: all state is the dspkit_ctx_t the caller owns and passes in.
 * The wire code (dspkit_node.c, generated dspkit_proto.c, stabilizer.c) is integer only;
 * floating point lives in dspkit_units.c, dspkit_control.c and the controllers.
 *
 * Calls (docs/dsp-kit.md has stack and time per call):
 *   CAN RX interrupt:  r = dspkit_on_frame(ctx, &frame);  r == DSPKIT_RX_PAIR: a pair is in
 *   control ISR:       n = dspkit_control_step(ctx, tx);  send tx[0..n-1] in order
 *   1 ms timer / idle: if (dspkit_heartbeat(ctx, now_ms, &tx1)) send tx1
 */
#ifndef DSPKIT_H
#define DSPKIT_H

#include <stdint.h>

#include "dspkit_ctrl.h"
#include "dspkit_proto.h"

/* dspkit_frame_t.flags: anything but a classic 11-bit data frame is rejected. */
#define DSPKIT_FLAG_EXTENDED 0x01u
#define DSPKIT_FLAG_REMOTE 0x02u
#define DSPKIT_FLAG_ERROR 0x04u
#define DSPKIT_FLAG_FD 0x08u

/* dspkit_on_frame() results; a rejection is -DSPKIT_REJ_*. */
#define DSPKIT_RX_OK 0
#define DSPKIT_RX_PAIR 1

/* Unpaired measurement halves kept (per message); the oldest is dropped beyond that. */
#define DSPKIT_PAIR_SLOTS 8u
#define DSPKIT_NEVER 0xFFFFFFFFul

/* A CAN frame as the kit sees it (fill from the CAN controller's mailbox). */
typedef struct {
    uint32_t id;        /* 11-bit identifier */
    uint8_t flags;      /* DSPKIT_FLAG_* */
    uint8_t dlc;        /* data length, 0..8 */
    uint8_t data[8];    /* one octet per element, also where char is 16 bits */
} dspkit_frame_t;

typedef struct {
    uint32_t status_every_ticks;    /* DSP_Status when tick % this == 0 (>= 1) */
    uint32_t status_period_ms;      /* wall-clock heartbeat period */
    uint32_t reenable_after_ticks;  /* SAFE_STOP this long -> re-enable; DSPKIT_NEVER */
    uint8_t max_delta_counter;      /* E2E P02 MaxDeltaCounter, 1..14 */
} dspkit_node_config_t;

typedef struct {
    dspkit_node_config_t node;
    dspkit_ctrl_config_t ctrl;
} dspkit_config_t;

/* One measurement half waiting for its partner (raw counts). */
typedef struct {
    uint32_t tick;
    int32_t a_raw;
    int32_t b_raw;
    uint8_t used;
} dspkit_half_t;

/* A complete pair of one tick, raw counts as the frames carry them. */
typedef struct {
    uint32_t tick;
    int32_t q_az_raw;
    int32_t q_el_raw;
    int32_t omega_az_raw;
    int32_t omega_el_raw;
} dspkit_meas_raw_t;

typedef struct {
    dspkit_node_config_t cfg;
    /* receiver (protocol.Receiver): one tick reference for all messages, counters per ID */
    uint32_t tick_ref;
    uint8_t has_tick_ref;
    uint8_t counter_seen[DSPKIT_N_MESSAGES];
    uint8_t last_counter[DSPKIT_N_MESSAGES];
    /* pairing (DspSide._pair) */
    dspkit_half_t angles[DSPKIT_PAIR_SLOTS];
    dspkit_half_t rates[DSPKIT_PAIR_SLOTS];
    uint32_t last_tick;
    uint8_t has_last_tick;
    uint8_t pending_ready;
    dspkit_meas_raw_t pending;
    /* sending */
    uint8_t cmd_counter;
    uint8_t status_counter;
    uint8_t state;              /* DSPKIT_STATE_* */
    uint16_t fault_flags;       /* DSPKIT_FAULT_* */
    /* the plant's state and the re-enable handshake (DspSide._on_plant_status) */
    uint8_t plant_state;
    uint8_t plant_state_known;
    uint8_t plant_finished;     /* the plant went from running back to IDLE: run over */
    uint8_t safe_since_valid;
    uint32_t safe_since_tick;
    uint8_t reenable_step;      /* 1: REENABLE_REQUEST next, 2: then ENABLE */
    uint8_t reset_pending;      /* reset the controller before its next step */
    /* wall-clock heartbeat */
    uint8_t heartbeat_started;
    uint32_t next_heartbeat_ms;
    /* counts */
    uint32_t answered;
    uint32_t clipped;
    uint32_t rejected[DSPKIT_N_REASONS];
} dspkit_node_t;

/* The one context: wire state and controller state. */
typedef struct {
    dspkit_node_t node;
    dspkit_controller_t ctrl;
} dspkit_ctx_t;

void dspkit_init(dspkit_ctx_t *ctx, const dspkit_config_t *cfg);

/* CAN RX: one received frame. DSPKIT_RX_PAIR when it completed a measurement pair (call
 * dspkit_control_step), DSPKIT_RX_OK when accepted, -DSPKIT_REJ_* when rejected (counted
 * in node.rejected). Integer only, no controller work: fit for an interrupt. */
int dspkit_on_frame(dspkit_ctx_t *ctx, const dspkit_frame_t *rx);

/* Control step: the controller on the pending pair, the answering DSP_TorqueCmd in tx[0]
 * and, when due, DSP_Status in tx[1]. Returns the number of frames to send (0..2). */
int dspkit_control_step(dspkit_ctx_t *ctx, dspkit_frame_t tx[2]);

/* Wall-clock heartbeat: 1 and a DSP_Status in *tx when status_period_ms has passed since
 * the last one (the first call always sends). now_ms: any free-running ms counter. */
int dspkit_heartbeat(dspkit_ctx_t *ctx, uint32_t now_ms, dspkit_frame_t *tx);

/* Integer halves of the control step (dspkit_node.c). */
int dspkit_node_command(dspkit_node_t *n, int16_t tau_az_raw, int16_t tau_el_raw,
                        uint8_t clipped, dspkit_frame_t tx[2]);
int dspkit_node_fault(dspkit_node_t *n, uint16_t flags, dspkit_frame_t *tx);
void dspkit_node_status(dspkit_node_t *n, uint32_t tick, dspkit_frame_t *tx);

/* The physical edge (dspkit_units.c): raw counts <-> SI units, dspkit_real_t. */
dspkit_meas_t dspkit_meas_from_raw(const dspkit_meas_raw_t *raw);
/* 0 and the saturated raw counts, or -1 for a non-finite torque. */
int dspkit_torque_to_raw(dspkit_torque_t tau, int16_t *az_raw, int16_t *el_raw,
                         uint8_t *clipped);

#endif /* DSPKIT_H */
