/*
 * dspkit_units.c - the physical edge of the wire: raw counts <-> SI units, dspkit_real_t.
 *
 * The scales, offsets and limits are the DBC's (generated into dspkit_proto.h). Copies
 * what protocol.decode does to a raw value (phys = raw*scale + offset) and what
 * hil.loop.wire.command_frame + protocol.encode do to a torque (saturate to the wire
 * range, counted; raw = round-half-even((phys - offset)/scale), as Python's round).
 */
#include <math.h>

#include "dspkit.h"

dspkit_meas_t dspkit_meas_from_raw(const dspkit_meas_raw_t *raw)
{
    dspkit_meas_t m;
    m.tick = raw->tick;
    m.q_az_rad = (dspkit_real_t)raw->q_az_raw * DSPKIT_PLANT_ANGLES_Q_AZ_RAD_SCALE
                 + DSPKIT_PLANT_ANGLES_Q_AZ_RAD_OFFSET;
    m.q_el_rad = (dspkit_real_t)raw->q_el_raw * DSPKIT_PLANT_ANGLES_Q_EL_RAD_SCALE
                 + DSPKIT_PLANT_ANGLES_Q_EL_RAD_OFFSET;
    m.omega_az_rad_s = (dspkit_real_t)raw->omega_az_raw * DSPKIT_PLANT_RATES_OMEGA_AZ_RAD_S_SCALE
                       + DSPKIT_PLANT_RATES_OMEGA_AZ_RAD_S_OFFSET;
    m.omega_el_rad_s = (dspkit_real_t)raw->omega_el_raw * DSPKIT_PLANT_RATES_OMEGA_EL_RAD_S_SCALE
                       + DSPKIT_PLANT_RATES_OMEGA_EL_RAD_S_OFFSET;
    return m;
}

/* protocol.saturate_torque on one axis: clip to [lo, hi]; *clipped |= 1 when it did. */
static dspkit_real_t saturate(dspkit_real_t v, dspkit_real_t lo, dspkit_real_t hi, uint8_t *clipped)
{
    dspkit_real_t c = v < lo ? lo : (v > hi ? hi : v);
    if (c != v) {
        *clipped = 1u;
    }
    return c;
}

int dspkit_torque_to_raw(dspkit_torque_t tau, int16_t *az_raw, int16_t *el_raw,
                         uint8_t *clipped)
{
    dspkit_real_t az;
    dspkit_real_t el;
    if (!isfinite(tau.tau_az_nm) || !isfinite(tau.tau_el_nm)) {
        return -1;      /* DspSide: a non-finite torque is a controller failure */
    }
    *clipped = 0u;
    az = saturate(tau.tau_az_nm, DSPKIT_DSP_TORQUE_CMD_TAU_AZ_NM_MIN,
                  DSPKIT_DSP_TORQUE_CMD_TAU_AZ_NM_MAX, clipped);
    el = saturate(tau.tau_el_nm, DSPKIT_DSP_TORQUE_CMD_TAU_EL_NM_MIN,
                  DSPKIT_DSP_TORQUE_CMD_TAU_EL_NM_MAX, clipped);
    /* lrintf rounds half to even in the default rounding mode, as Python's round */
    *az_raw = (int16_t)DSPKIT_LRINT((az - DSPKIT_DSP_TORQUE_CMD_TAU_AZ_NM_OFFSET)
                              / DSPKIT_DSP_TORQUE_CMD_TAU_AZ_NM_SCALE);
    *el_raw = (int16_t)DSPKIT_LRINT((el - DSPKIT_DSP_TORQUE_CMD_TAU_EL_NM_OFFSET)
                              / DSPKIT_DSP_TORQUE_CMD_TAU_EL_NM_SCALE);
    return 0;
}
