# broken on purpose: a negative proportional gain
preset: broken-negative-gain
controllers:
  pid:
    Kp: [-200000, 150000]
    Ki: [50000, 40000]
    Kd: [60000, 40000]
