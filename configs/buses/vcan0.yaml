# Linux virtual CAN (kernel SocketCAN). Bring it up once (root):
#   modprobe vcan; ip link add dev vcan0 type vcan; ip link set up vcan0
interface: socketcan
channel: vcan0
