# broken on purpose (a bus profile): bitrate must be a positive integer in bit/s
interface: virtual
channel: broken
bitrate: one-megabit
