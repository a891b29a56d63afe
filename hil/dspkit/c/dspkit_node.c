/*
 * dspkit_node.c - the DSP node's wire logic: receive dispatch, alive counters, tick
 * unwrapping, measurement pairing, command and status framing, the re-enable handshake.
 * Integer only. Each rule cites protocol/README.md and the Python it copies
 * (protocol/receiver.py Receiver.accept / unwrap, hil/loop/dsp_side.py DspSide).
 */
#include <string.h>

#include "dspkit.h"

static int reject(dspkit_node_t *n, int reason)
{
    n->rejected[reason]++;
    return -reason;
}

/* Receiver.unwrap: the full tick whose low `bits` bits are `low`, nearest the reference
 * (ties forward), never below 0; the first frame (no reference) gives its low bits. */
static uint32_t unwrap(const dspkit_node_t *n, uint32_t low, uint8_t bits)
{
    uint32_t modulus = 1ul << bits;
    uint32_t half = modulus >> 1;
    int32_t delta;
    if (!n->has_tick_ref) {
        return low;
    }
    delta = (int32_t)((low - n->tick_ref + half) & (modulus - 1u)) - (int32_t)half;
    if (delta < 0 && (uint32_t)(-delta) > n->tick_ref) {
        return n->tick_ref - (uint32_t)(-delta) + modulus;
    }
    return delta < 0 ? n->tick_ref - (uint32_t)(-delta) : n->tick_ref + (uint32_t)delta;
}

/* E2E P02 sequence check (Receiver.accept): first frame accepted; delta 0 = repeat,
 * delta > max_delta_counter = jump; the frame's counter becomes the reference either way
 * (resync on the next in-sequence frame). */
static int counter_check(dspkit_node_t *n, int idx, uint8_t counter)
{
    uint8_t seen = n->counter_seen[idx];
    uint8_t delta = (uint8_t)((counter - n->last_counter[idx]) & 0x0Fu);
    n->counter_seen[idx] = 1u;
    n->last_counter[idx] = counter;
    if (!seen) {
        return 0;
    }
    if (delta == 0u) {
        return DSPKIT_REJ_COUNTER_REPEAT;
    }
    if (delta > n->cfg.max_delta_counter) {
        return DSPKIT_REJ_COUNTER_JUMP;
    }
    return 0;
}

/* DspSide keeps halves by tick (a later one of the same tick replaces it); bounded here. */
static void store_half(dspkit_half_t *slots, uint32_t tick, int32_t a, int32_t b)
{
    unsigned i;
    unsigned pick = DSPKIT_PAIR_SLOTS;
    for (i = 0; i < DSPKIT_PAIR_SLOTS; i++) {
        if (slots[i].used && slots[i].tick == tick) {
            pick = i;
            break;
        }
        if (!slots[i].used && pick == DSPKIT_PAIR_SLOTS) {
            pick = i;
        }
    }
    if (pick == DSPKIT_PAIR_SLOTS) {    /* full: drop the oldest (it never paired) */
        pick = 0;
        for (i = 1; i < DSPKIT_PAIR_SLOTS; i++) {
            if (slots[i].tick < slots[pick].tick) {
                pick = i;
            }
        }
    }
    slots[pick].tick = tick;
    slots[pick].a_raw = a;
    slots[pick].b_raw = b;
    slots[pick].used = 1u;
}

static const dspkit_half_t *find_half(const dspkit_half_t *slots, uint32_t tick)
{
    unsigned i;
    for (i = 0; i < DSPKIT_PAIR_SLOTS; i++) {
        if (slots[i].used && slots[i].tick == tick) {
            return &slots[i];
        }
    }
    return 0;
}

static void purge_upto(dspkit_half_t *slots, uint32_t tick)
{
    unsigned i;
    for (i = 0; i < DSPKIT_PAIR_SLOTS; i++) {
        if (slots[i].tick <= tick) {
            slots[i].used = 0u;
        }
    }
}

/* DspSide._pair: both halves of `tick` in -> forget every half up to it (they will never
 * be completed); answer only ticks after the last answered one (README rule 1). */
static int pair(dspkit_node_t *n, uint32_t tick)
{
    const dspkit_half_t *a = find_half(n->angles, tick);
    const dspkit_half_t *r = find_half(n->rates, tick);
    if (a == 0 || r == 0) {
        return DSPKIT_RX_OK;
    }
    n->pending.tick = tick;
    n->pending.q_az_raw = a->a_raw;
    n->pending.q_el_raw = a->b_raw;
    n->pending.omega_az_raw = r->a_raw;
    n->pending.omega_el_raw = r->b_raw;
    purge_upto(n->angles, tick);
    purge_upto(n->rates, tick);
    if (n->has_last_tick && tick <= n->last_tick) {
        return DSPKIT_RX_OK;
    }
    n->last_tick = tick;
    n->has_last_tick = 1u;
    n->pending_ready = 1u;
    return DSPKIT_RX_PAIR;
}

/* DspSide._on_plant_status: the plant's end of run, and the re-enable handshake (README
 * rule 4: the plant never leaves SAFE_STOP by itself; only when configured to, reset the
 * controller, send one REENABLE_REQUEST, then ENABLE). */
static void on_plant_status(dspkit_node_t *n, uint8_t state, uint32_t tick)
{
    if (n->plant_state_known && n->plant_state != DSPKIT_STATE_IDLE
        && state == DSPKIT_STATE_IDLE) {
        n->plant_finished = 1u;
    }
    n->plant_state = state;
    n->plant_state_known = 1u;
    if (state != DSPKIT_STATE_SAFE_STOP) {
        n->safe_since_valid = 0u;
        return;
    }
    if (!n->safe_since_valid) {
        n->safe_since_tick = tick;
        n->safe_since_valid = 1u;
    }
    if (n->cfg.reenable_after_ticks != DSPKIT_NEVER && n->reenable_step == 0u
        && (int32_t)(tick - n->safe_since_tick) >= (int32_t)n->cfg.reenable_after_ticks) {
        n->reenable_step = 1u;
        n->reset_pending = 1u;
    }
}

int dspkit_on_frame(dspkit_ctx_t *ctx, const dspkit_frame_t *rx)
{
    dspkit_node_t *n = &ctx->node;
    dspkit_unpacked_t m;
    uint32_t low;
    uint32_t tick;
    uint8_t counter;
    int idx;
    int r;
    if (rx->flags & (DSPKIT_FLAG_EXTENDED | DSPKIT_FLAG_REMOTE | DSPKIT_FLAG_ERROR
                     | DSPKIT_FLAG_FD)) {
        return reject(n, DSPKIT_REJ_REMOTE_OR_ERROR_FRAME);
    }
    idx = dspkit_message_index(rx->id);
    if (idx < 0) {
        return reject(n, DSPKIT_REJ_UNKNOWN_ID);
    }
    if (rx->dlc != dspkit_messages[idx].length) {
        return reject(n, DSPKIT_REJ_WRONG_DLC);
    }
    r = dspkit_check(idx, rx->data, &m, &low, &counter);   /* CRC, DBC ranges */
    if (r != 0) {
        return reject(n, r);
    }
    /* a frame that passed its CRC carries a trustworthy tick, even out of sequence:
     * unwrap it and move the reference, so a resync follows it */
    tick = unwrap(n, low, dspkit_messages[idx].tick_bits);
    n->tick_ref = tick;
    n->has_tick_ref = 1u;
    r = counter_check(n, idx, counter);
    if (r != 0) {
        return reject(n, r);
    }
    switch (idx) {
    case DSPKIT_MSG_PLANT_ANGLES:
        store_half(n->angles, tick, m.plant_angles.q_az_rad, m.plant_angles.q_el_rad);
        return pair(n, tick);
    case DSPKIT_MSG_PLANT_RATES:
        store_half(n->rates, tick, m.plant_rates.omega_az_rad_s, m.plant_rates.omega_el_rad_s);
        return pair(n, tick);
    case DSPKIT_MSG_PLANT_STATUS:
        on_plant_status(n, m.plant_status.state, tick);
        return DSPKIT_RX_OK;
    default:    /* a DSP frame on the DSP's own input: a second DSP on the bus? */
        return reject(n, DSPKIT_REJ_WRONG_SENDER);
    }
}

static void frame_of(int idx, dspkit_unpacked_t *m, dspkit_frame_t *tx)
{
    tx->id = dspkit_messages[idx].frame_id;
    tx->flags = 0u;
    tx->dlc = dspkit_messages[idx].length;
    dspkit_encode(idx, m, tx->data);    /* pack, then the E2E P02 CRC */
}

/* DSP_Status: state, flags, the tick of the last valid measurement; counter +1 per frame. */
void dspkit_node_status(dspkit_node_t *n, uint32_t tick, dspkit_frame_t *tx)
{
    dspkit_unpacked_t m;
    memset(&m, 0, sizeof m);
    m.dsp_status.counter = n->status_counter;
    m.dsp_status.state = n->state;
    m.dsp_status.fault_flags = n->fault_flags;
    m.dsp_status.tick = (uint16_t)(tick & 0xFFFFu);
    frame_of(DSPKIT_MSG_DSP_STATUS, &m, tx);
    n->status_counter = (uint8_t)((n->status_counter + 1u) & 0x0Fu);
}

/* README rule 1: one DSP_TorqueCmd per pair, tick_echo = its tick (low 16 bits), the
 * command's own counter +1 mod 16; the status due with this tick goes right after it. */
int dspkit_node_command(dspkit_node_t *n, int16_t tau_az_raw, int16_t tau_el_raw,
                        uint8_t clipped, dspkit_frame_t tx[2])
{
    dspkit_unpacked_t m;
    uint8_t mode = DSPKIT_MODE_ENABLE;
    uint32_t tick = n->pending.tick;
    n->state = DSPKIT_STATE_RUNNING;
    if (n->reenable_step == 1u) {
        /* the plant applies zero torque while requested; the fields carry the
         * controller's demand all the same, as DspSide sends them */
        mode = DSPKIT_MODE_REENABLE_REQUEST;
        n->reenable_step = 2u;
    } else if (n->reenable_step == 2u) {
        n->reenable_step = 0u;
    }
    memset(&m, 0, sizeof m);
    m.dsp_torque_cmd.counter = n->cmd_counter;
    m.dsp_torque_cmd.mode = mode;
    m.dsp_torque_cmd.tau_az_nm = tau_az_raw;
    m.dsp_torque_cmd.tau_el_nm = tau_el_raw;
    m.dsp_torque_cmd.tick_echo = (uint16_t)(tick & 0xFFFFu);
    frame_of(DSPKIT_MSG_DSP_TORQUE_CMD, &m, &tx[0]);
    n->cmd_counter = (uint8_t)((n->cmd_counter + 1u) & 0x0Fu);
    n->answered++;
    n->clipped += clipped;
    if (tick % n->cfg.status_every_ticks == 0u) {
        dspkit_node_status(n, tick, &tx[1]);
        return 2;
    }
    return 1;
}

/* The controller failed: FAULT for good (no more commands), the status says so at once. */
int dspkit_node_fault(dspkit_node_t *n, uint16_t flags, dspkit_frame_t *tx)
{
    n->state = DSPKIT_STATE_FAULT;
    n->fault_flags |= flags;
    dspkit_node_status(n, n->pending.tick, tx);
    return 1;
}

int dspkit_heartbeat(dspkit_ctx_t *ctx, uint32_t now_ms, dspkit_frame_t *tx)
{
    dspkit_node_t *n = &ctx->node;
    if (n->heartbeat_started && (int32_t)(now_ms - n->next_heartbeat_ms) < 0) {
        return 0;
    }
    n->heartbeat_started = 1u;
    n->next_heartbeat_ms = now_ms + n->cfg.status_period_ms;
    dspkit_node_status(n, n->has_last_tick ? n->last_tick : 0u, tx);
    return 1;
}
