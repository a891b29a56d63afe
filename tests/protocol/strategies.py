"""Hypothesis strategies for valid frames, with the DBC's range edges weighted in."""

from __future__ import annotations

import math

from hypothesis import strategies as st

import protocol


def physical(message: str, signal: str) -> st.SearchStrategy[float]:
    """Floats cantools and the codec both accept: within [min, max], edges included."""
    sig = protocol.layouts()[message].signal(signal)
    return st.one_of(
        st.floats(sig.minimum, sig.maximum, allow_nan=False),
        st.integers(sig.raw_min, sig.raw_max).map(lambda raw: raw * sig.scale + sig.offset),
        st.sampled_from([sig.minimum, sig.maximum, 0.0, -0.0]),
    )


ticks = st.one_of(st.integers(0, 2**40), st.sampled_from([0, 15, 16, 255, 256, 4095, 65535]))
counters = st.integers(0, 15)

angles = st.builds(
    protocol.MeasurementAngles,
    tick=ticks,
    q_az_rad=physical("PLANT_Angles", "q_az_rad"),
    q_el_rad=physical("PLANT_Angles", "q_el_rad"),
)
rates = st.builds(
    protocol.MeasurementRates,
    tick=ticks,
    omega_az_rad_s=physical("PLANT_Rates", "omega_az_rad_s"),
    omega_el_rad_s=physical("PLANT_Rates", "omega_el_rad_s"),
)
commands = st.builds(
    protocol.TorqueCommand,
    tick_echo=ticks,
    mode=st.sampled_from(list(protocol.Mode)),
    tau_az_nm=physical("DSP_TorqueCmd", "tau_az_nm"),
    tau_el_nm=physical("DSP_TorqueCmd", "tau_el_nm"),
    counter=counters,
)
statuses = st.builds(
    protocol.Status,
    node=st.sampled_from(list(protocol.Node)),
    state=st.sampled_from(list(protocol.State)),
    fault_flags=st.integers(0, 0xFFFF).map(protocol.FaultFlags),
    tick=ticks,
    counter=counters,
)
frames = st.one_of(angles, rates, commands, statuses)
#: Angles anywhere in [-pi, pi) (the circular range, beyond the DBC maximum too).
circular_angles = st.floats(-math.pi, math.pi, exclude_max=True, allow_nan=False)
