# The bench: the DSP on a real CAN interface at 1 Mbit/s (classic CAN).
# SocketCAN takes its bitrate from the link; set it before running (root):
#   ip link set can0 type can bitrate 1000000 restart-ms 100; ip link set up can0
# For an adapter python-can configures itself (pcan, kvaser, ...), put the bitrate
# under options, e.g.  interface: pcan / channel: PCAN_USBBUS1 / options: {bitrate: 1000000}
interface: socketcan
channel: can0
bitrate: 1000000
