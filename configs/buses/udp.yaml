# python-can's udp_multicast bus on the loopback: plant and software DSP in separate
# processes on a machine without vcan (`hil dsp --bus udp` and `hil run --bus udp`).
# Needs msgpack (a dependency of this project). fd: false keeps classic CAN frames.
interface: udp_multicast
channel: 239.74.163.2
options:
  port: 43113
  hop_limit: 1
  fd: false
# udp_multicast delivers a node's own frames back to it; drop them before the codec
echoes_own: true
