# python-can's in-process virtual bus: plant and software DSP in one process (hil loop).
# No kernel CAN, no hardware. The embedded default of `hil loop`.
interface: virtual
channel: stabilizer-hil
# both ends live in one process: the software DSP answers in the plant loop's own thread
# (no thread switch, no GIL hand-over between the two ends)
host_dsp: inline
